// SPDX-License-Identifier: MIT
// prodeb — UpConv2<In, Out, Act>: 2×2 transposed convolution, stride 2, bias, fused activation.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/activation_gradient.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/kernels/instances.hpp"
#include "prodeb/nn/kernels/upconv2.hpp"
#include "prodeb/nn/leaf_layer.hpp"

#include <array>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t In, std::size_t Out, class Act = act::Identity, class T = float>
class UpConv2 : public LeafLayer<UpConv2<In, Out, Act, T>, T> {
public:
    static_assert(In > 0 && Out > 0, "prodeb: UpConv2 needs at least one input and one output channel");
    using activation = Act;
    static constexpr std::size_t in_channels = In;
    static constexpr std::size_t out_channels = Out;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = Act::needs_output;
    static constexpr std::size_t input_multiple = 1;
    static constexpr Extent out_extent(Extent e) { return {2 * e.h, 2 * e.w}; }
    static constexpr std::size_t weight_count = In * Out * 4;
    /// Row bands (nn/bands.hpp): output row pairs from their input row.
    static constexpr std::size_t band_quantum = 2, band_halo = 0;
    static constexpr RowRange band_input(std::size_t from, std::size_t to) { return {from / 2, (to + 1) / 2}; }

    UpConv2() : w_(weight_count), b_(Out), gw_(weight_count), gb_(Out) {}

    /// Weights in PyTorch's ConvTranspose2d order: w[((i·Out + o)·2 + dy)·2 + dx].
    std::span<T> weights() { return {w_.data(), weight_count}; }
    std::span<T> bias() { return {b_.data(), Out}; }
    std::span<const T> weights() const { return {w_.data(), weight_count}; }
    std::span<const T> bias() const { return {b_.data(), Out}; }
    std::span<T> weight_grad() { return {gw_.data(), weight_count}; }
    std::span<T> bias_grad() { return {gb_.data(), Out}; }

    std::array<ParameterRef<T>, 2> parameter_table() {
        // Fan-in of a stride-2 2×2 transposed convolution: each output sees In inputs.
        return {ParameterRef<T>{"weight", weights(), weight_grad(), {In, Out, 2, 2}, In, false},
                ParameterRef<T>{"bias", bias(), bias_grad(), {Out, 1, 1, 1}, In, true}};
    }

    void forward(ConstView<In, T> x, TensorView<Out, T> y, Context<T>&) const {
        require_extent(y, out_extent(x.extent()), "UpConv2 output");
        kernels::upconv2_forward<T, Act>(kernels::Planes<const T>::of(x), kernels::Planes<T>::of(y), w_.data(), b_.data());
    }

    void backward(ConstView<In, T> x, ConstView<Out, T> y, TensorView<Out, T> dy, TensorView<In, T> dx, NoCache&, Context<T>& ctx,
                  GradMode mode) {
        require_extent(dy, out_extent(x.extent()), "UpConv2 output gradient");
        if constexpr (!std::is_same_v<Act, act::Identity>) activation_gradient<Act, Out, T>(y, dy, dy);
        auto phases = ctx.template map<4 * Out>(x.extent());
        kernels::split_phases(kernels::Planes<const T>::of(ConstView<Out, T>(dy)), kernels::Planes<T>::of(phases.view));
        const auto ph = kernels::Planes<const T>::of(ConstView<4 * Out, T>(phases.view));
        kernels::upconv2_weight_grad(kernels::Planes<const T>::of(x), ph, gw_.data(), gb_.data());
        ctx.gradient_ready(gw_.data());
        ctx.gradient_ready(gb_.data());
        if (!dx.empty()) {
            require_extent(dx, x.extent(), "UpConv2 input gradient");
            kernels::upconv2_input_grad(ph, kernels::Planes<T>::of(dx), w_.data(), mode == GradMode::accumulate);
        }
    }

private:
    AlignedBuffer<T> w_, b_, gw_, gb_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
