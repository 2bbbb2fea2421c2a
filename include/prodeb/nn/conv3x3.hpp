// prodeb — Conv3x3<In, Out, Act>: 3×3 convolution, stride 1, zero padding 1, bias, with a
// fused activation (act::Identity, act::ReLU, act::Sigmoid).
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/workspace.hpp"

#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t In, std::size_t Out, class Act = act::Identity, class T = float>
class Conv3x3 {
public:
    static_assert(In > 0 && Out > 0, "prodeb: Conv3x3 needs at least one input and one output channel");
    using scalar = T;
    using activation = Act;
    using Cache = NoCache;
    static constexpr std::size_t in_channels = In;
    static constexpr std::size_t out_channels = Out;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = Act::needs_output;
    static constexpr std::size_t input_multiple = 1;
    static constexpr Extent out_extent(Extent e) { return e; }
    static constexpr std::size_t weight_count = Out * In * 9;

    Conv3x3() : w_(weight_count), b_(Out), gw_(weight_count), gb_(Out) {}

    /// Weights in PyTorch's OIHW order: w[((o·In + i)·3 + ky)·3 + kx].
    std::span<T> weights() { return {w_.data(), weight_count}; }
    std::span<T> bias() { return {b_.data(), Out}; }
    std::span<const T> weights() const { return {w_.data(), weight_count}; }
    std::span<const T> bias() const { return {b_.data(), Out}; }
    std::span<T> weight_grad() { return {gw_.data(), weight_count}; }
    std::span<T> bias_grad() { return {gb_.data(), Out}; }

    void forward(ConstView<In, T> x, TensorView<Out, T> y) const {
        require_extent(y, x.extent(), "Conv3x3 output");
        // Weights are repacked on every call (cheap next to the convolution) so that updates
        // through weights() or an optimiser never leave a stale copy; the buffer is reused.
        kernels::pack_conv3x3(w_.data(), Out, In, false, packed_);
        kernels::conv3x3_forward<T, Act>(kernels::Planes<const T>::of(x), kernels::Planes<T>::of(y), packed_.data(), b_.data());
    }
    void forward_train(ConstView<In, T> x, TensorView<Out, T> y, Cache&) { forward(x, y); }

    void backward(ConstView<In, T> x, ConstView<Out, T> y, ConstView<Out, T> dy, TensorView<In, T> dx, Cache&) {
        require_extent(dy, x.extent(), "Conv3x3 output gradient");
        ConstView<Out, T> dz = dy;
        if constexpr (!std::is_same_v<Act, act::Identity>) {
            // dz = dy ⊙ act'(y), elementwise over the interior (halo stays 0).
            auto v = dz_ws_.template view<Out>(x.extent());
            for (std::size_t c = 0; c < Out; ++c)
                for (std::size_t r = 0; r < x.height(); ++r) {
                    const T* yr = y.row(c, static_cast<std::ptrdiff_t>(r));
                    const T* gr = dy.row(c, static_cast<std::ptrdiff_t>(r));
                    T* o = v.row(c, static_cast<std::ptrdiff_t>(r));
                    for (std::size_t i = 0; i < x.width(); ++i) o[i] = gr[i] * Act::derivative_from_output(yr[i]);
                }
            dz = v;
        }
        kernels::conv3x3_weight_grad(kernels::Planes<const T>::of(x), kernels::Planes<const T>::of(dz), gw_.data(), gb_.data());
        if (!dx.empty()) {
            require_extent(dx, x.extent(), "Conv3x3 input gradient");
            kernels::pack_conv3x3(w_.data(), Out, In, true, packed_);
            kernels::conv3x3_forward<T, act::Identity>(kernels::Planes<const T>::of(dz), kernels::Planes<T>::of(dx), packed_.data(),
                                                       nullptr);
        }
    }

    template <class F>
    void for_each_parameter(F&& f) {
        ParameterRef<T> w{"weight", weights(), weight_grad(), {Out, In, 3, 3}, In * 9, false};
        f(w);
        ParameterRef<T> b{"bias", bias(), bias_grad(), {Out, 1, 1, 1}, In * 9, true};
        f(b);
    }
    void zero_grad() {
        std::fill(gw_.data(), gw_.data() + weight_count, T(0));
        std::fill(gb_.data(), gb_.data() + Out, T(0));
    }

private:
    AlignedBuffer<T> w_, b_, gw_, gb_;
    mutable AlignedBuffer<T> packed_;  // a layer object is not safe for concurrent calls
    Workspace<T> dz_ws_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
