// prodeb — Conv3x3<In, Out, Act>: 3×3 convolution, stride 1, zero padding 1, bias, with a
// fused activation (act::Identity, act::ReLU, act::Sigmoid).
//
// The kernels read weights packed in register blocks (kernels/conv3x3.hpp). prepare() packs
// them once (forward and, for the input gradient, transposed); any mutable access to the
// parameters marks the packs stale, and a stale layer packs into its Context per call, so
// results are always those of the current weights and the const forward never writes to the
// layer (one layer serves many threads).
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/activation_gradient.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/leaf_layer.hpp"

#include <array>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t In, std::size_t Out, class Act = act::Identity, class T = float>
class Conv3x3 : public LeafLayer<Conv3x3<In, Out, Act, T>, T> {
public:
    static_assert(In > 0 && Out > 0, "prodeb: Conv3x3 needs at least one input and one output channel");
    using activation = Act;
    static constexpr std::size_t in_channels = In;
    static constexpr std::size_t out_channels = Out;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = Act::needs_output;
    static constexpr std::size_t input_multiple = 1;
    static constexpr Extent out_extent(Extent e) { return e; }
    static constexpr std::size_t weight_count = Out * In * 9;
    static constexpr std::size_t packed_size = kernels::packed_conv3x3_size<T>(Out, In, false);
    static constexpr std::size_t packed_transposed_size = kernels::packed_conv3x3_size<T>(Out, In, true);

    Conv3x3() : w_(weight_count), b_(Out), gw_(weight_count), gb_(Out) {}

    /// Weights in PyTorch's OIHW order: w[((o·In + i)·3 + ky)·3 + kx].
    std::span<T> weights() { mark_stale(); return {w_.data(), weight_count}; }
    std::span<T> bias() { return {b_.data(), Out}; }
    std::span<const T> weights() const { return {w_.data(), weight_count}; }
    std::span<const T> bias() const { return {b_.data(), Out}; }
    std::span<T> weight_grad() { return {gw_.data(), weight_count}; }
    std::span<T> bias_grad() { return {gb_.data(), Out}; }

    std::array<ParameterRef<T>, 2> parameter_table() {
        return {ParameterRef<T>{"weight", {w_.data(), weight_count}, weight_grad(), {Out, In, 3, 3}, In * 9, false},
                ParameterRef<T>{"bias", bias(), bias_grad(), {Out, 1, 1, 1}, In * 9, true}};
    }
    void mark_stale() { fresh_ = false; }
    /// Packs the weights for the kernels (after the parameters changed).
    void prepare() {
        packed_.reserve(packed_size);
        packed_t_.reserve(packed_transposed_size);
        kernels::pack_conv3x3(w_.data(), Out, In, false, packed_.data());
        kernels::pack_conv3x3(w_.data(), Out, In, true, packed_t_.data());
        fresh_ = true;
    }
    bool prepared() const { return fresh_; }

    void forward(ConstView<In, T> x, TensorView<Out, T> y, Context<T>& ctx) const {
        require_extent(y, x.extent(), "Conv3x3 output");
        typename Context<T>::Lease tmp;
        const T* packed = packed_.data();
        if (!fresh_) {
            tmp = ctx.acquire(packed_size);
            kernels::pack_conv3x3(w_.data(), Out, In, false, tmp.data());
            packed = tmp.data();
        }
        kernels::conv3x3_forward<T, Act>(kernels::Planes<const T>::of(x), kernels::Planes<T>::of(y), packed, b_.data());
    }

    void backward(ConstView<In, T> x, ConstView<Out, T> y, TensorView<Out, T> dy, TensorView<In, T> dx, NoCache&, Context<T>& ctx,
                  GradMode mode) {
        require_extent(dy, x.extent(), "Conv3x3 output gradient");
        // dz = dy ⊙ act'(y), in place (dy is scratch by contract).
        if constexpr (!std::is_same_v<Act, act::Identity>) activation_gradient<Act, Out, T>(y, dy, dy);
        const ConstView<Out, T> dz = dy;
        kernels::conv3x3_weight_grad(kernels::Planes<const T>::of(x), kernels::Planes<const T>::of(dz), gw_.data(), gb_.data());
        if (!dx.empty()) {
            require_extent(dx, x.extent(), "Conv3x3 input gradient");
            typename Context<T>::Lease tmp;
            const T* packed = packed_t_.data();
            if (!fresh_) {
                tmp = ctx.acquire(packed_transposed_size);
                kernels::pack_conv3x3(w_.data(), Out, In, true, tmp.data());
                packed = tmp.data();
            }
            kernels::conv3x3_forward<T, act::Identity>(kernels::Planes<const T>::of(dz), kernels::Planes<T>::of(dx), packed, nullptr,
                                                       mode == GradMode::accumulate);
        }
    }

private:
    AlignedBuffer<T> w_, b_, gw_, gb_;
    AlignedBuffer<T> packed_, packed_t_;  // valid while fresh_
    bool fresh_ = false;
};

}  // namespace nn
PRODEB_END_NAMESPACE
