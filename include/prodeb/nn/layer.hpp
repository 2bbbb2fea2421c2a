// prodeb — the layer contract every network building block follows.
//
// A layer is a type. Its channel counts are compile-time constants; sizes are runtime.
//
//   forward(x, y)                    inference: y = f(x); keeps nothing.
//   forward_train(x, y, cache)       training: the same y, plus whatever backward needs that is
//                                    neither x nor y (composite layers keep their inner
//                                    activations in `cache`).
//   backward(x, y, dy, dx, cache)    dx = (∂y/∂x)ᵀ dy; parameter gradients are *accumulated*.
//                                    x is valid only if backward_needs_input, y only if
//                                    backward_needs_output (otherwise they may be empty views),
//                                    so a composite keeps exactly what its children need.
//                                    An empty dx means "input gradient not wanted".
//   for_each_parameter(f)            f(ParameterRef<T>) for every parameter tensor (for
//                                    optimisers, initialisation and serialisation).
//   zero_grad()                      clears the accumulated parameter gradients.
//   out_extent(e)                    the output size for input size e (constexpr: a composed
//                                    network's shapes are known at compile time).
//   input_multiple                   input height and width must be multiples of this.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

#include <concepts>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>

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
} && requires(L& l, const L& cl, typename L::Cache& cache,
              ConstView<L::in_channels, typename L::scalar> x, TensorView<L::out_channels, typename L::scalar> y,
              ConstView<L::out_channels, typename L::scalar> cy, TensorView<L::in_channels, typename L::scalar> dx,
              ParameterFn<typename L::scalar> f) {
    cl.forward(x, y);
    l.forward_train(x, y, cache);
    l.backward(x, cy, cy, dx, cache);
    l.for_each_parameter(f);
    l.zero_grad();
};

/// A channel-generic layer (ReLU, MaxPool2, ...) is a template that becomes a Layer once
/// its input channel count and scalar type are known: `L::bind<C, T>`.
template <class L>
concept ChannelGeneric = requires { typename L::template bind<1, float>; };

namespace detail {
template <std::size_t Expected, std::size_t Got>
struct channel_check {
    static_assert(Expected == Got,
                  "prodeb: channel mismatch in a composed network: a layer's in_channels (Got) differs from the "
                  "previous layer's out_channels (Expected); see the template arguments of channel_check");
    static constexpr bool ok = Expected == Got;
};
template <class A, class B>
struct scalar_check {
    static_assert(std::is_same_v<A, B>, "prodeb: all layers of a composed network must use the same scalar type");
    static constexpr bool ok = std::is_same_v<A, B>;
};
}  // namespace detail

/// The concrete layer that L becomes when fed Cin channels of T.
template <class L, std::size_t Cin, class T>
struct bind_layer {
    static_assert(Layer<L>, "prodeb: not a layer (it does not satisfy prodeb::nn::Layer)");
    static_assert(detail::channel_check<Cin, L::in_channels>::ok);
    static_assert(detail::scalar_check<T, typename L::scalar>::ok);
    using type = L;
};
template <ChannelGeneric L, std::size_t Cin, class T>
struct bind_layer<L, Cin, T> {
    using type = typename L::template bind<Cin, T>;
};
template <class L, std::size_t Cin, class T>
using bind_layer_t = typename bind_layer<L, Cin, T>::type;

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

constexpr std::size_t gcd_size(std::size_t a, std::size_t b) { return b == 0 ? a : gcd_size(b, a % b); }
constexpr std::size_t lcm_size(std::size_t a, std::size_t b) { return a / gcd_size(a, b) * b; }

}  // namespace nn
PRODEB_END_NAMESPACE
