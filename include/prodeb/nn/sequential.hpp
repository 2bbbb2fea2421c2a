// prodeb — Sequential<L...>: a network as a type, layers applied in order.
//
// Channel counts are checked at compile time (a mismatch is a static_assert naming both
// counts); channel-generic layers (ReLU, MaxPool2, Identity, Concat, nested Sequential) take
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
template <std::size_t Cin, class T, class... Ls>
struct bind_all {
    using type = std::tuple<>;
};
template <std::size_t Cin, class T, class L, class... Rest>
struct bind_all<Cin, T, L, Rest...> {
    using first = bind_layer_t<L, Cin, T>;
    using type = decltype(std::tuple_cat(std::declval<std::tuple<first>>(),
                                         std::declval<typename bind_all<first::out_channels, T, Rest...>::type>()));
};

template <class Tuple, class Seq>
struct activation_tensors;
template <class Tuple, std::size_t... I>
struct activation_tensors<Tuple, std::index_sequence<I...>> {
    using type = std::tuple<Tensor<std::tuple_element_t<I, Tuple>::out_channels, typename std::tuple_element_t<0, Tuple>::scalar>...>;
};
template <class Tuple, class Seq>
struct child_caches;
template <class Tuple, std::size_t... I>
struct child_caches<Tuple, std::index_sequence<I...>> {
    using type = std::tuple<typename std::tuple_element_t<I, Tuple>::Cache...>;
};

}  // namespace detail

template <std::size_t Cin, class T, class... Ls>
class SequentialOf {
    static_assert(sizeof...(Ls) > 0, "prodeb: Sequential needs at least one layer");

public:
    using layers_type = typename detail::bind_all<Cin, T, Ls...>::type;
    static constexpr std::size_t N = sizeof...(Ls);
    template <std::size_t I>
    using layer_type = std::tuple_element_t<I, layers_type>;
    using scalar = T;
    static constexpr std::size_t in_channels = Cin;
    static constexpr std::size_t out_channels = layer_type<N - 1>::out_channels;
    static constexpr bool backward_needs_input = layer_type<0>::backward_needs_input;
    static constexpr bool backward_needs_output = layer_type<N - 1>::backward_needs_output;
    static constexpr std::size_t input_multiple = detail::chain_input_multiple<layers_type>(std::make_index_sequence<N>{});

    static constexpr Extent out_extent(Extent e) { return extent_after<N>(e); }
    /// Extent of the output of layer I-1 (I = 0: the input).
    template <std::size_t I>
    static constexpr Extent extent_after(Extent e) {
        if constexpr (I == 0) return e;
        else return layer_type<I - 1>::out_extent(extent_after<I - 1>(e));
    }
    /// Whether the training forward keeps the output of layer I (I < N-1).
    template <std::size_t I>
    static constexpr bool keeps_activation = layer_type<I>::backward_needs_output || layer_type<I + 1>::backward_needs_input;

    struct Cache {
        typename detail::activation_tensors<layers_type, std::make_index_sequence<N - 1>>::type acts;
        typename detail::child_caches<layers_type, std::make_index_sequence<N>>::type children;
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
        forward_from<0>(x, typename Context<T>::Lease{}, y, ctx);
    }
    void forward_train(ConstView<Cin, T> x, TensorView<out_channels, T> y, Cache& c, Context<T>& ctx) {
        require_input_multiple<SequentialOf>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "Sequential output");
        train_from<0>(x, typename Context<T>::Lease{}, y, c, ctx);
    }
    void backward(ConstView<Cin, T> x, ConstView<out_channels, T> y, TensorView<out_channels, T> dy, TensorView<Cin, T> dx, Cache& c,
                  Context<T>& ctx, GradMode mode) {
        backward_from<N - 1>(x, y, dy, typename Context<T>::Lease{}, dx, c, ctx, mode);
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
    using Lease = typename Context<T>::Lease;
    /// Runs layer I on x (held by `held`, given back once layer I is done) and the rest.
    template <std::size_t I, class In>
    void forward_from(In x, Lease held, TensorView<out_channels, T> y, Context<T>& ctx) const {
        if constexpr (I == N - 1) {
            std::get<I>(layers_).forward(x, y, ctx);
        } else {
            constexpr std::size_t C = layer_type<I>::out_channels;
            auto out = ctx.template map<C>(layer_type<I>::out_extent(x.extent()));
            std::get<I>(layers_).forward(x, out.view, ctx);
            held.reset();
            forward_from<I + 1>(ConstView<C, T>(out.view), std::move(out.lease), y, ctx);
        }
    }
    template <std::size_t I, class In>
    void train_from(In x, Lease held, TensorView<out_channels, T> y, Cache& c, Context<T>& ctx) {
        if constexpr (I == N - 1) {
            std::get<I>(layers_).forward_train(x, y, std::get<I>(c.children), ctx);
        } else {
            constexpr std::size_t C = layer_type<I>::out_channels;
            const Extent e = layer_type<I>::out_extent(x.extent());
            typename Context<T>::template Map<C> out;
            if constexpr (keeps_activation<I>) {
                auto& t = std::get<I>(c.acts);
                if (!(t.extent() == e)) t.resize(e);
                out.view = t.view();
            } else {
                out = ctx.template map<C>(e);
            }
            std::get<I>(layers_).forward_train(x, out.view, std::get<I>(c.children), ctx);
            held.reset();
            train_from<I + 1>(ConstView<C, T>(out.view), std::move(out.lease), y, c, ctx);
        }
    }
    /// Input of layer I as kept by the training forward (empty if not kept).
    template <std::size_t I>
    ConstView<layer_type<I>::in_channels, T> kept_input(ConstView<Cin, T> x, Cache& c) const {
        if constexpr (I == 0) return x;
        else if constexpr (keeps_activation<I - 1>) return std::get<I - 1>(c.acts).view();
        else return {};
    }
    /// Backward of layer I given dy (held by `held`), then of the layers before it.
    template <std::size_t I>
    void backward_from(ConstView<Cin, T> x, ConstView<out_channels, T> y, TensorView<layer_type<I>::out_channels, T> dy, Lease held,
                       TensorView<Cin, T> dx, Cache& c, Context<T>& ctx, GradMode mode) {
        constexpr std::size_t CinI = layer_type<I>::in_channels;
        ConstView<layer_type<I>::out_channels, T> yI;
        if constexpr (I == N - 1) yI = y;
        else if constexpr (keeps_activation<I>) yI = std::get<I>(c.acts).view();
        const auto xI = kept_input<I>(x, c);
        if constexpr (I == 0) {
            std::get<0>(layers_).backward(xI, yI, dy, dx, std::get<0>(c.children), ctx, mode);
        } else {
            // The input extent of layer I is the extent of activation I-1.
            auto g = ctx.template map<CinI>(extent_after<I>(x.extent()));
            std::get<I>(layers_).backward(xI, yI, dy, g.view, std::get<I>(c.children), ctx, GradMode::overwrite);
            held.reset();
            backward_from<I - 1>(x, y, g.view, std::move(g.lease), dx, c, ctx, mode);
        }
    }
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
