// SPDX-License-Identifier: MIT
// prodeb — stand-alone activation layers (ReLU, Sigmoid) and Identity, channel-generic.
// Conv3x3 and UpConv2 fuse bias + activation; these exist for compositions that need an
// activation on its own and for the skip branch of Concat.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/activation_gradient.hpp"
#include "prodeb/nn/leaf_layer.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/tensor.hpp"
#include "prodeb/thread_pool.hpp"

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t C, class Act, class T = float>
class ActivationOf : public LeafLayer<ActivationOf<C, Act, T>, T> {
public:
    static constexpr std::size_t in_channels = C;
    static constexpr std::size_t out_channels = C;
    static constexpr bool backward_needs_input = false;
    static constexpr bool backward_needs_output = Act::needs_output;
    static constexpr std::size_t input_multiple = 1;
    static constexpr Extent out_extent(Extent e) { return e; }

    void forward(ConstView<C, T> x, TensorView<C, T> y, Context<T>&) const {
        require_extent(y, x.extent(), "activation output");
        constexpr std::size_t W = simd::width<T>;
        const std::size_t H = x.height(), Wd = x.width(), vec_end = Wd / W * W;
        parallel_for(C * H, [&](std::size_t b, std::size_t e) {
            for (std::size_t t = b; t < e; ++t) {
                const T* in = x.row(t / H, static_cast<std::ptrdiff_t>(t % H));
                T* out = y.row(t / H, static_cast<std::ptrdiff_t>(t % H));
                std::size_t i = 0;
                for (; i < vec_end; i += W) simd::store(out + i, Act::apply(simd::load(in + i)));
                for (; i < Wd; ++i) out[i] = Act::apply_scalar(in[i]);
            }
        });
    }
    void backward(ConstView<C, T>, ConstView<C, T> y, TensorView<C, T> dy, TensorView<C, T> dx, NoCache&, Context<T>&, GradMode mode) {
        if (dx.empty()) return;
        activation_gradient<Act, C, T>(y, dy, dx, mode == GradMode::accumulate);
    }
};

template <std::size_t C, class T = float>
using ReLUOf = ActivationOf<C, act::ReLU, T>;
template <std::size_t C, class T = float>
using SigmoidOf = ActivationOf<C, act::Sigmoid, T>;
template <std::size_t C, class T = float>
using IdentityOf = ActivationOf<C, act::Identity, T>;

struct ReLU {
    template <std::size_t C, class T>
    using bind = ReLUOf<C, T>;
};
struct Sigmoid {
    template <std::size_t C, class T>
    using bind = SigmoidOf<C, T>;
};
/// Passes its input through (the skip branch of a U-Net level: Concat<Down, Identity>).
struct Identity {
    template <std::size_t C, class T>
    using bind = IdentityOf<C, T>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
