// SPDX-License-Identifier: MIT
// prodeb — Sequential<L...>: a network as a type, layers applied in order.
//
// Channel counts are checked at compile time (a mismatch is one static_assert naming the
// layer's position and both counts); channel-generic layers (ReLU, MaxPool2, Identity, Concat, nested Sequential) take
// the channel count of whatever precedes them. The backward pass follows from the type:
// backward of layer N-1, ..., 0, each given exactly the tensors it declared it needs.
//
// Memory: inference borrows activation i from the Context while layer i+1 runs and gives it
// back right after, so at most two activations of the chain (plus whatever a nested layer
// borrows) are alive at once. A training forward keeps activation i in the Cache only if
// layer i needs its output or layer i+1 needs its input for backward; the others are
// borrowed like in inference. The network object itself holds parameters only.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/chain_engine.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/tensor.hpp"

#include <array>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn {

namespace detail {
/// Binds the layers from position I on, the first fed Cin channels.
template <std::size_t Cin, class T, std::size_t I, class... Ls>
struct bind_all {
    using type = std::tuple<>;
};
template <std::size_t Cin, class T, std::size_t I, class L, class... Rest>
struct bind_all<Cin, T, I, L, Rest...> {
    using first = bind_layer_t<L, Cin, T, names::layer<I>>;
    using type = decltype(std::tuple_cat(std::declval<std::tuple<first>>(),
                                         std::declval<typename bind_all<first::out_channels, T, I + 1, Rest...>::type>()));
};

/// What passes between the layers of a Sequential: one map of a layer's channels.
struct SequentialPolicy {
    template <class L>
    static constexpr std::size_t map_channels = L::out_channels;
    template <class L>
    static constexpr std::size_t in_map_channels = L::in_channels;
    template <class L, class V>
    static V out(V v) {
        return v;
    }
    template <class L, class V>
    static V in(V v) {
        return v;
    }
    template <class L, class X, class Y, class Lease>
    static void forward(const L& l, X x, Y y, auto& ctx, Lease&&) {
        l.forward(x, y, ctx);
    }
};

}  // namespace detail

template <std::size_t Cin, class T, class... Ls>
class SequentialOf {
    static_assert(sizeof...(Ls) > 0, "prodeb: Sequential needs at least one layer");

public:
    using layers_type = typename detail::bind_all<Cin, T, 0, Ls...>::type;
    static constexpr std::size_t N = sizeof...(Ls);
    template <std::size_t I>
    using layer_type = std::tuple_element_t<I, layers_type>;
    using scalar = T;
    static constexpr std::size_t in_channels = Cin;
    static constexpr std::size_t out_channels = layer_type<N - 1>::out_channels;
    static constexpr bool backward_needs_input = layer_type<0>::backward_needs_input;
    static constexpr bool backward_needs_output = layer_type<N - 1>::backward_needs_output;
    static constexpr std::size_t input_multiple = detail::chain_input_multiple<layers_type>(std::make_index_sequence<N>{});

    using engine = detail::ChainEngine<detail::SequentialPolicy, layers_type, T>;
    template <std::size_t I>
    static constexpr Extent extent_after(Extent e) {
        return engine::template extent_after<I>(e);
    }
    static constexpr Extent out_extent(Extent e) { return extent_after<N>(e); }
    template <std::size_t I>
    static constexpr bool keeps_activation = engine::template keeps_activation<I>;

    struct Cache {
        typename engine::Acts acts;
        typename engine::Children children;
        /// Bytes of kept activations (for the memory report).
        std::size_t kept_elements() const {
            std::size_t n = 0;
            std::apply([&](const auto&... t) { ((n += t.size()), ...); }, acts);
            return n;
        }
    };

    template <std::size_t I>
    layer_type<I>& layer() { return std::get<I>(layers_); }
    template <std::size_t I>
    const layer_type<I>& layer() const { return std::get<I>(layers_); }

    void forward(ConstView<Cin, T> x, TensorView<out_channels, T> y, Context<T>& ctx) const {
        require_input_multiple<SequentialOf>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "Sequential output");
        engine::template forward_from<0>(layers_, x, typename Context<T>::Lease{}, y, ctx);
    }
    void forward_train(ConstView<Cin, T> x, TensorView<out_channels, T> y, Cache& c, Context<T>& ctx) {
        require_input_multiple<SequentialOf>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "Sequential output");
        engine::template train_from<0>(layers_, x, typename Context<T>::Lease{}, y, c, ctx);
    }
    void backward(ConstView<Cin, T> x, ConstView<out_channels, T> y, TensorView<out_channels, T> dy, TensorView<Cin, T> dx, Cache& c,
                  Context<T>& ctx, GradMode mode) {
        engine::template backward_from<N - 1>(layers_, x, y, dy, typename Context<T>::Lease{}, dx, c, ctx, mode);
    }
    template <class F>
    void for_each_parameter(F&& f) {
        each_param<0>(f);
    }
    void zero_grad() {
        std::apply([](auto&... l) { (l.zero_grad(), ...); }, layers_);
    }
    void prepare() {
        std::apply([](auto&... l) { (l.prepare(), ...); }, layers_);
    }

private:
    template <std::size_t I, class F>
    void each_param(F& f) {
        if constexpr (I < N) {
            std::get<I>(layers_).for_each_parameter([&](ParameterRef<T> p) {
                p.name = std::to_string(I) + "." + p.name;
                f(p);
            });
            each_param<I + 1>(f);
        }
    }

    layers_type layers_;
};

/// A network as a type: `Sequential<Conv3x3<1, 8, act::ReLU>, MaxPool2, ...>`. When the first
/// layer is concrete the Sequential is itself a Layer; either way it can be nested.
template <class... Ls>
struct Sequential {
    template <std::size_t C, class T>
    using bind = SequentialOf<C, T, Ls...>;
};
template <class L0, class... Ls>
    requires Layer<L0>
struct Sequential<L0, Ls...> : SequentialOf<L0::in_channels, typename L0::scalar, L0, Ls...> {
    template <std::size_t C, class T>
    using bind = SequentialOf<C, T, L0, Ls...>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
