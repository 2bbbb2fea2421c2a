// prodeb — UpConv2<In, Out, Act>: 2×2 transposed convolution, stride 2, bias, fused activation.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/upconv2.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/workspace.hpp"

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t In, std::size_t Out, class Act = act::Identity, class T = float>
class UpConv2 {
public:
    static_assert(In > 0 && Out > 0, "prodeb: UpConv2 needs at least one input and one output channel");
    using scalar = T;
    using activation = Act;
    using Cache = NoCache;
    static constexpr std::size_t in_channels = In;
    static constexpr std::size_t out_channels = Out;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = Act::needs_output;
    static constexpr std::size_t input_multiple = 1;
    static constexpr Extent out_extent(Extent e) { return {2 * e.h, 2 * e.w}; }
    static constexpr std::size_t weight_count = In * Out * 4;

    UpConv2() : w_(weight_count), b_(Out), gw_(weight_count), gb_(Out) {}

    /// Weights in PyTorch's ConvTranspose2d order: w[((i·Out + o)·2 + dy)·2 + dx].
    std::span<T> weights() { return {w_.data(), weight_count}; }
    std::span<T> bias() { return {b_.data(), Out}; }
    std::span<const T> weights() const { return {w_.data(), weight_count}; }
    std::span<const T> bias() const { return {b_.data(), Out}; }
    std::span<T> weight_grad() { return {gw_.data(), weight_count}; }
    std::span<T> bias_grad() { return {gb_.data(), Out}; }

    void forward(ConstView<In, T> x, TensorView<Out, T> y) const {
        require_extent(y, out_extent(x.extent()), "UpConv2 output");
        kernels::upconv2_forward<T, Act>(kernels::Planes<const T>::of(x), kernels::Planes<T>::of(y), w_.data(), b_.data());
    }
    void forward_train(ConstView<In, T> x, TensorView<Out, T> y, Cache&) { forward(x, y); }

    void backward(ConstView<In, T> x, ConstView<Out, T> y, ConstView<Out, T> dy, TensorView<In, T> dx, Cache&) {
        require_extent(dy, out_extent(x.extent()), "UpConv2 output gradient");
        auto phases = ws_.template view<4 * Out>(x.extent());
        if constexpr (std::is_same_v<Act, act::Identity>) {
            kernels::split_phases(kernels::Planes<const T>::of(dy), kernels::Planes<T>::of(phases));
        } else {
            auto dz = dz_ws_.template view<Out>(dy.extent());
            for (std::size_t c = 0; c < Out; ++c)
                for (std::size_t r = 0; r < dy.height(); ++r) {
                    const T* yr = y.row(c, static_cast<std::ptrdiff_t>(r));
                    const T* gr = dy.row(c, static_cast<std::ptrdiff_t>(r));
                    T* o = dz.row(c, static_cast<std::ptrdiff_t>(r));
                    for (std::size_t i = 0; i < dy.width(); ++i) o[i] = gr[i] * Act::derivative_from_output(yr[i]);
                }
            kernels::split_phases(kernels::Planes<const T>::of(ConstView<Out, T>(dz)), kernels::Planes<T>::of(phases));
        }
        const auto ph = kernels::Planes<const T>::of(ConstView<4 * Out, T>(phases));
        kernels::upconv2_weight_grad(kernels::Planes<const T>::of(x), ph, gw_.data(), gb_.data());
        if (!dx.empty()) {
            require_extent(dx, x.extent(), "UpConv2 input gradient");
            kernels::upconv2_input_grad(ph, kernels::Planes<T>::of(dx), w_.data());
        }
    }

    template <class F>
    void for_each_parameter(F&& f) {
        // Fan-in of a stride-2 2×2 transposed convolution: each output sees In inputs.
        ParameterRef<T> w{"weight", weights(), weight_grad(), {In, Out, 2, 2}, In, false};
        f(w);
        ParameterRef<T> b{"bias", bias(), bias_grad(), {Out, 1, 1, 1}, In, true};
        f(b);
    }
    void zero_grad() {
        std::fill(gw_.data(), gw_.data() + weight_count, T(0));
        std::fill(gb_.data(), gb_.data() + Out, T(0));
    }

private:
    AlignedBuffer<T> w_, b_, gw_, gb_;
    Workspace<T> ws_, dz_ws_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
