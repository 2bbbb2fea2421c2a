// SPDX-License-Identifier: MIT
// prodeb — Conv3x3<In, Out, Act>: 3×3 convolution, stride 1, zero padding 1, bias, with a
// fused activation (act::Identity, act::ReLU, act::Sigmoid).
//
// Three algorithms compute it (nn/conv3x3_algorithm.hpp picks one per layer shape): the direct
// kernel (kernels/conv3x3.hpp), Winograd F(4×1, 3×3) (kernels/conv3x3_winograd.hpp) and F(4×4,
// 3×3) (kernels/conv3x3_winograd2d.hpp). Each reads weights packed for it. prepare() packs the forward weights once for the layer's
// algorithm; the adjoint packs (transposed weights, for the input gradient) are made by the
// first backward after it, so an inference-only model never holds them. Any mutable access to
// the parameters marks the packs stale; a stale pack, or one made for another algorithm, is
// packed into the Context per call, so results are always those of the current weights and the
// const forward never writes to the layer (one layer serves many threads).
// In a Context whose precision is int8 (nn/precision.hpp), a layer with at least 4 input channels
// and a ReLU or no activation runs the int8 kernel (kernels/conv3x3_int8.hpp) when its input is
// non-negative and the CPU has the instructions. Calibrated (the Context's Int8Plan holds the
// layer, nn/int8_calibration.hpp), its activation scales are fixed and its s8 weights packed once;
// otherwise the scales are measured per call and the s8 weights, which fold them in, packed per
// call into the Context (O·I·9 values, small beside the work). Either way its bias is corrected
// for the mean shift the weights' rounding causes.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/activation_gradient.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/conv3x3_algorithm.hpp"
#include "prodeb/nn/int8_calibration.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/kernels/conv3x3_int8.hpp"
#include "prodeb/nn/kernels/conv3x3_winograd.hpp"
#include "prodeb/nn/kernels/conv3x3_winograd2d.hpp"
#include "prodeb/nn/kernels/instances.hpp"
#include "prodeb/nn/leaf_layer.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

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
    /// Row bands (nn/bands.hpp): whole Winograd tiles, the same rows in and out, one row below.
    static constexpr std::size_t band_quantum = 4, band_halo = 1;
    static constexpr RowRange band_input(std::size_t from, std::size_t to) { return {from, to}; }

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
    void mark_stale() { packs_[0].fresh = packs_[1].fresh = false; }
    /// Whether a layer of this shape and activation has an int8 kernel.
    static constexpr bool int8_capable =
        std::is_same_v<T, float> && In >= 4 && (std::is_same_v<Act, act::ReLU> || std::is_same_v<Act, act::Identity>);
    /// Packs the forward weights for the algorithm this layer's shape uses now (call it again after
    /// nn::set_conv3x3_algorithm: until then the forward packs per call).
    void prepare() {
        packs_[0].make(w_.data(), false, conv3x3_algorithm_for<T>(In, Out));
        packs_[1].fresh = false;
    }
    bool prepared() const { return packs_[0].fresh; }

    void forward(ConstView<In, T> x, TensorView<Out, T> y, Context<T>& ctx) const {
        if constexpr (int8_capable)
            if (ctx.precision == Precision::int8 && kernels::int8_supported()) {
                require_extent(y, x.extent(), "Conv3x3 output");
                if (forward_int8(x, y, ctx)) return;
            }
        forward_fp32(x, y, ctx);
    }
    /// Training's forward: always fp32, whatever the context's precision.
    void forward_train(ConstView<In, T> x, TensorView<Out, T> y, NoCache&, Context<T>& ctx) { forward_fp32(x, y, ctx); }

    void backward(ConstView<In, T> x, ConstView<Out, T> y, TensorView<Out, T> dy, TensorView<In, T> dx, NoCache&, Context<T>& ctx,
                  GradMode mode) {
        require_extent(dy, x.extent(), "Conv3x3 output gradient");
        if (!dx.empty()) {
            require_extent(dx, x.extent(), "Conv3x3 input gradient");
            // The adjoint is an Out → In convolution with its own algorithm and pack, made here
            // before anything is accumulated (a failed allocation leaves the gradients as they were).
            const Conv3x3Algorithm a = conv3x3_algorithm_for<T>(Out, In);
            if (packs_[0].fresh && (!packs_[1].fresh || packs_[1].algorithm != a)) packs_[1].make(w_.data(), true, a);
        }
        // dz = dy ⊙ act'(y), in place (dy is scratch by contract).
        if constexpr (!std::is_same_v<Act, act::Identity>) activation_gradient<Act, Out, T>(y, dy, dy);
        const ConstView<Out, T> dz = dy;
        kernels::conv3x3_weight_grad(kernels::Planes<const T>::of(x), kernels::Planes<const T>::of(dz), gw_.data(), gb_.data());
        ctx.gradient_ready(gw_.data());  // before the input gradient: that much more to overlap with
        ctx.gradient_ready(gb_.data());
        if (!dx.empty())
            convolve<act::Identity>(packs_[1], true, kernels::Planes<const T>::of(dz), kernels::Planes<T>::of(dx), nullptr,
                                    mode == GradMode::accumulate, ctx);
    }

private:
    /// Weights packed for one algorithm, forward or adjoint.
    struct Pack {
        AlignedBuffer<T> data;
        Conv3x3Algorithm algorithm = Conv3x3Algorithm::direct;
        bool fresh = false;
        static std::size_t size(Conv3x3Algorithm a, bool adjoint) {
            switch (a) {
                case Conv3x3Algorithm::winograd: return kernels::packed_conv3x3_winograd_size<T, 4>(Out, In, adjoint);
                case Conv3x3Algorithm::winograd_2d: return kernels::packed_conv3x3_winograd2d_size<T>(Out, In, adjoint);
                default: return kernels::packed_conv3x3_size<T>(Out, In, adjoint);
            }
        }
        static void write(const T* w, bool adjoint, Conv3x3Algorithm a, T* p) {
            switch (a) {
                case Conv3x3Algorithm::winograd: kernels::pack_conv3x3_winograd<T, 4>(w, Out, In, adjoint, p); break;
                case Conv3x3Algorithm::winograd_2d: kernels::pack_conv3x3_winograd2d<T>(w, Out, In, adjoint, p); break;
                default: kernels::pack_conv3x3(w, Out, In, adjoint, p);
            }
        }
        void make(const T* w, bool adjoint, Conv3x3Algorithm a) {
            data.reserve(size(a, adjoint));
            write(w, adjoint, a, data.data());
            algorithm = a;
            fresh = true;
        }
    };

    /// out (+)= conv(in) with the pack if it is current for the algorithm in use, else with
    /// weights packed into the Context for this call.
    template <class A>
    void convolve(const Pack& pack, bool adjoint, kernels::Planes<const T> in, kernels::Planes<T> out, const T* bias, bool accumulate,
                  Context<T>& ctx) const {
        const Conv3x3Algorithm a = adjoint ? conv3x3_algorithm_for<T>(Out, In) : conv3x3_algorithm_for<T>(In, Out);
        typename Context<T>::Lease tmp;
        const T* packed = pack.data.data();
        if (!pack.fresh || pack.algorithm != a) {
            tmp = ctx.acquire(Pack::size(a, adjoint));
            Pack::write(w_.data(), adjoint, a, tmp.data());
            packed = tmp.data();
        }
        if (a == Conv3x3Algorithm::winograd) {
            const kernels::WinogradPlan<T, 4> plan(in.extent, in.channels, num_threads());
            typename Context<T>::Lease scratch = ctx.acquire(plan.scratch_size());
            kernels::conv3x3_winograd_forward<T, 4, A>(in, out, packed, bias, plan, scratch.data(), accumulate);
        } else if (a == Conv3x3Algorithm::winograd_2d) {
            const kernels::Winograd2DPlan<T> plan(in.extent, in.channels, num_threads());
            typename Context<T>::Lease scratch = ctx.acquire(plan.scratch_size());
            kernels::conv3x3_winograd2d_forward<T, A>(in, out, packed, bias, plan, scratch.data(), accumulate);
        } else {
            kernels::conv3x3_forward<T, A>(in, out, packed, bias, accumulate);
        }
    }

    void forward_fp32(ConstView<In, T> x, TensorView<Out, T> y, Context<T>& ctx) const {
        require_extent(y, x.extent(), "Conv3x3 output");
        if constexpr (int8_capable)
            if (ctx.int8_recorder) ctx.int8_recorder->observe(w_.data(), kernels::Planes<const T>::of(x));
        convolve<Act>(packs_[0], false, kernels::Planes<const T>::of(x), kernels::Planes<T>::of(y), b_.data(), false, ctx);
    }

    /// The int8 forward (quantising the input band by band into the Context's slots); false, the
    /// output unspecified, when the input has negative or non-finite values.
    bool forward_int8(ConstView<In, T> x, TensorView<Out, T> y, Context<T>& ctx) const {
        kernels::Int8Scratch& s = ctx.int8_scratch;
        const kernels::Planes<const T> in = kernels::Planes<const T>::of(x);
        const kernels::Int8Bands bands(x.extent(), In, num_threads());
        s.quantised.resize(bands.scratch_bytes());
        if (const Int8Layer* l = ctx.int8_plan ? ctx.int8_plan->find(w_.data()) : nullptr) {
            if (l->in != In || l->out != Out) throw std::logic_error("prodeb: Conv3x3: the int8 plan's layer has another shape");
            std::size_t clamped = 0;
            if (!kernels::conv3x3_int8_forward_banded<Act>(in, l->inv_scale.data(), kernels::Planes<T>::of(y), l->words.data(),
                                                           l->w_scale.data(), l->bias.data(), bands, s.quantised.data(), &clamped))
                return false;
            // An input well beyond the calibrated range (content unlike the calibration's) was
            // clamped: this call measures its own scales instead (below), as an uncalibrated layer does.
            if (double(clamped) <= int8_clamp_tolerance * double(In * x.height() * x.width())) return true;
            if (ctx.int8_saturation_fallbacks) ++*ctx.int8_saturation_fallbacks;
        }
        s.ranges.resize(In);
        s.in_scale.resize(In);
        if (!kernels::measure_activations(in, s.ranges.data(), s.in_scale.data())) return false;
        s.inv_scale.resize(In);
        for (std::size_t c = 0; c < In; ++c) s.inv_scale[c] = kernels::inverse_scale(s.in_scale[c]);
        s.w_scale.resize(Out);
        kernels::conv3x3_int8_weight_scales(w_.data(), Out, In, s.in_scale.data(), s.w_scale.data());
        s.words.resize(kernels::packed_conv3x3_int8_size(Out, In));
        s.bias.resize(Out);
        kernels::pack_conv3x3_int8(w_.data(), Out, In, s.in_scale.data(), s.w_scale.data(), s.words.data(), s.ranges.data(), b_.data(),
                                   s.bias.data());
        return kernels::conv3x3_int8_forward_banded<Act>(in, s.inv_scale.data(), kernels::Planes<T>::of(y), s.words.data(), s.w_scale.data(),
                                                         s.bias.data(), bands, s.quantised.data());
    }

    AlignedBuffer<T> w_, b_, gw_, gb_;
    Pack packs_[2];  // [0] forward, [1] adjoint (input gradient)
};

}  // namespace nn
PRODEB_END_NAMESPACE
