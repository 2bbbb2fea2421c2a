// SPDX-License-Identifier: MIT
// prodeb — the layer contract every network building block follows.
//
// A layer is a type. Its channel counts are compile-time constants; sizes are runtime. A
// layer object holds parameters only: every feature map a pass needs comes from the caller's
// per-thread nn::Context, so one layer (one loaded model) serves many threads.
//
//   forward(x, y, ctx) const          inference: y = f(x); keeps nothing; safe to call from
//                                     several threads at once (one Context each).
//   forward_train(x, y, cache, ctx)   training: the same y, plus whatever backward needs that
//                                     is neither x nor y, kept in `cache` (composites keep
//                                     their inner activations there).
//   backward(x, y, dy, dx, cache, ctx, mode)
//                                     dx = (∂y/∂x)ᵀ dy (GradMode::overwrite) or
//                                     dx += (∂y/∂x)ᵀ dy (GradMode::accumulate: fan-out and
//                                     skips add into one buffer without a temporary);
//                                     parameter gradients are always *accumulated*.
//                                     x is valid only if backward_needs_input, y only if
//                                     backward_needs_output (otherwise they may be empty
//                                     views), so a composite keeps exactly what its children
//                                     need. dy is the caller's scratch: backward may overwrite
//                                     it. An empty dx means "input gradient not wanted".
//   for_each_parameter(f)             f(ParameterRef<T>) for every parameter tensor (optimisers,
//                                     initialisation, serialisation). Handing out mutable
//                                     values marks the layer's derived state (packed weights)
//                                     stale until prepare().
//   zero_grad()                       clears the accumulated parameter gradients.
//   prepare()                         rebuilds derived state (packed weights) from the
//                                     parameters; call it after changing them. A stale layer
//                                     still computes correct results (it packs per call).
//   out_extent(e)                     the output size for input size e (constexpr: a composed
//                                     network's shapes are known at compile time).
//   input_multiple                    input height and width must be multiples of this.
//
// Adding a layer: one header, deriving from nn::LeafLayer (leaf_layer.hpp), which writes the
// boilerplate (Cache, forward_train, zero_grad, prepare, parameter visiting) once. Nothing
// else has to be edited: composites (Sequential, Concat, the stream combinators) take any
// type that satisfies the concept, and nn::check_gradients runs any of them.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/tensor.hpp"

#include <concepts>
#include <numeric>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// One parameter tensor of a layer: values, their accumulated gradient, and a shape for
/// serialisation (up to 4 dimensions, unused ones are 1).
template <class T>
struct ParameterRef {
    std::string name;
    std::span<T> values;
    std::span<T> grads;
    std::size_t shape[4] = {1, 1, 1, 1};
    /// Fan-in for He initialisation (inputs feeding one output).
    std::size_t fan_in = 1;
    bool is_bias = false;
};

/// Layers with nothing to keep beyond x and y use this cache.
struct NoCache {};

/// Whether backward overwrites the input gradient or adds into it.
enum class GradMode { overwrite, accumulate };

template <class T>
using ParameterFn = void (*)(ParameterRef<T>);

template <class L>
concept Layer = requires {
    typename L::scalar;
    typename L::Cache;
    requires std::floating_point<typename L::scalar>;
    { L::in_channels } -> std::convertible_to<std::size_t>;
    { L::out_channels } -> std::convertible_to<std::size_t>;
    { L::backward_needs_input } -> std::convertible_to<bool>;
    { L::backward_needs_output } -> std::convertible_to<bool>;
    { L::input_multiple } -> std::convertible_to<std::size_t>;
    { L::out_extent(Extent{}) } -> std::same_as<Extent>;
} && requires(L& l, const L& cl, typename L::Cache& cache, Context<typename L::scalar>& ctx,
              ConstView<L::in_channels, typename L::scalar> x, TensorView<L::out_channels, typename L::scalar> y,
              ConstView<L::out_channels, typename L::scalar> cy, TensorView<L::out_channels, typename L::scalar> dy,
              TensorView<L::in_channels, typename L::scalar> dx, ParameterFn<typename L::scalar> f) {
    cl.forward(x, y, ctx);
    l.forward_train(x, y, cache, ctx);
    l.backward(x, cy, dy, dx, cache, ctx, GradMode::overwrite);
    l.for_each_parameter(f);
    l.zero_grad();
    l.prepare();
};

/// A channel-generic layer (ReLU, MaxPool2, ...) is a template that becomes a Layer once
/// its input channel count and scalar type are known: `L::bind<C, T>`.
template <class L>
concept ChannelGeneric = requires { typename L::template bind<1, float>; };

/// How a channel mismatch names the layer it found it in (the tag's type appears in the
/// compiler's message): the two-stream layers by their parameter names (m<5> is m5), a
/// Sequential's layers by their position (layer<0> is the first, as in its parameter names
/// "0.weight"), Concat's two branches as concat_a and concat_b.
namespace names {
template <std::size_t K>
struct m {};
template <std::size_t K>
struct s {};
struct p_head {};
struct t_head {};
template <std::size_t I>
struct layer {};
struct concat_a {};
struct concat_b {};
struct unnamed {};
}  // namespace names

namespace detail {
/// A static_assert message must be a literal, so the layer and both counts travel as this
/// condition's template arguments, which compilers print beside the message.
template <class Layer, std::size_t Fed, std::size_t Takes>
inline constexpr bool channels_match = Fed == Takes;
/// The assertions live in class templates of their own, instantiated by naming `done`: an
/// assertion failing in bind_layer itself would make clang drop bind_layer and report each use
/// of it, and asserting a `false` result in bind_layer would make GCC report it twice.
template <class Layer, std::size_t Fed, std::size_t Takes>
struct check_channels {
    static_assert(channels_match<Layer, Fed, Takes>,
                  "prodeb: channel mismatch in a composed network: in channels_match<Layer, Fed, Takes>, Layer (m<5> is m5, "
                  "layer<2> a Sequential's third layer) is fed Fed channels by the layer before it but takes Takes");
    static constexpr bool done = true;
};
template <class A, class B>
struct check_scalar {
    static_assert(std::is_same_v<A, B>, "prodeb: all layers of a composed network must use the same scalar type");
    static constexpr bool done = true;
};
/// Smallest m such that an input extent multiple of m is valid for every layer (tracks the
/// rational scale p/q of each layer's input relative to the network input).
template <class Tuple, std::size_t... I>
constexpr std::size_t chain_input_multiple(std::index_sequence<I...>) {
    std::size_t m = 1, p = 1, q = 1;
    auto step = [&]<class L>() {
        const std::size_t mq = L::input_multiple * q;
        m = std::lcm(m, mq / std::gcd(mq, p));
        const std::size_t probe = L::input_multiple * 64;
        const Extent out = L::out_extent(Extent{probe, probe});
        p *= out.h;
        q *= probe;
        const std::size_t g = std::gcd(p, q);
        p /= g;
        q /= g;
    };
    (step.template operator()<std::tuple_element_t<I, Tuple>>(), ...);
    return m;
}
}  // namespace detail

/// A layer template that declares its input channel count before its scalar type is known (Typed).
template <class L>
concept DeclaredInput = ChannelGeneric<L> && !Layer<L> && requires {
    { L::in_channels } -> std::convertible_to<std::size_t>;
};

/// The concrete layer that L becomes when fed Cin channels of T; Where names it in a channel mismatch.
template <class L, std::size_t Cin, class T, class Where = names::unnamed>
struct bind_layer {
    static_assert(Layer<L>, "prodeb: not a layer (it does not satisfy prodeb::nn::Layer)");
    static_assert(detail::check_channels<Where, Cin, L::in_channels>::done);
    static_assert(detail::check_scalar<T, typename L::scalar>::done);
    using type = L;
};
template <ChannelGeneric L, std::size_t Cin, class T, class Where>
struct bind_layer<L, Cin, T, Where> {
    using type = typename L::template bind<Cin, T>;
};
template <DeclaredInput L, std::size_t Cin, class T, class Where>
struct bind_layer<L, Cin, T, Where> {
    static_assert(detail::check_channels<Where, Cin, L::in_channels>::done);
    using type = typename L::template bind<Cin, T>;
};
template <class L, std::size_t Cin, class T, class Where = names::unnamed>
using bind_layer_t = typename bind_layer<L, Cin, T, Where>::type;

/// A layer template whose scalar type is left open until composition:
/// `Typed<Conv3x3, 4, 8, act::ReLU>` becomes Conv3x3<4, 8, act::ReLU, T> when fed 4 channels of
/// T; fed any other count, bind_layer stops the build naming the layer. It then binds the count
/// it was fed, so the layers after it compile and the mismatch is the build's one error.
template <template <std::size_t, std::size_t, class, class> class L, std::size_t In, std::size_t Out, class Act>
struct Typed {
    static constexpr std::size_t in_channels = In;
    // Bound only when used, so naming it (the ChannelGeneric probe) is free.
    template <std::size_t Cin, class T>
    using bind = L<Cin, Out, Act, T>;
};

/// Throws a clear error when x's extent is not a multiple of what layer L needs.
template <class L>
void require_input_multiple(Extent e, const char* layer_name) {
    if (e.h % L::input_multiple != 0 || e.w % L::input_multiple != 0)
        throw std::invalid_argument(std::string("prodeb: ") + layer_name + " needs height and width that are multiples of " +
                                    std::to_string(L::input_multiple) + ", got " + to_string(e) +
                                    " (prodeb::nn::run_padded pads any size >= 4x4)");
}

template <std::size_t C, class T>
void require_extent(const TensorView<C, T>& v, Extent expected, const char* what) {
    if (!(v.extent() == expected))
        throw std::invalid_argument(std::string("prodeb: ") + what + " has extent " + to_string(v.extent()) + ", expected " +
                                    to_string(expected));
}

}  // namespace nn
PRODEB_END_NAMESPACE
