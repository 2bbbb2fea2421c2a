// prodeb — Sequential<L...>: a network as a type, layers applied in order.
//
// Channel counts are checked at compile time (a mismatch is a static_assert naming both
// counts); channel-generic layers (ReLU, MaxPool2, Identity, Concat, nested Sequential) take
// the channel count of whatever precedes them. The backward pass follows from the type:
// backward of layer N-1, ..., 0, each given exactly the tensors it declared it needs.
//
// Memory: inference ping-pongs between two reusable buffers owned by the network and keeps
// nothing. A training forward keeps activation i only if layer i needs its output or layer
// i+1 needs its input for backward; everything else lives in the same two scratch buffers.
// A Sequential object is not safe for concurrent calls (its buffers are reused).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/workspace.hpp"
#include "prodeb/tensor.hpp"

#include <array>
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

/// Smallest m such that an input extent multiple of m is valid for every layer (tracks the
/// rational scale p/q of each layer's input relative to the network input).
template <class Tuple, std::size_t... I>
constexpr std::size_t sequence_input_multiple(std::index_sequence<I...>) {
    std::size_t m = 1, p = 1, q = 1;
    auto step = [&]<class L>() {
        const std::size_t mq = L::input_multiple * q;
        m = lcm_size(m, mq / gcd_size(mq, p));
        const std::size_t probe = L::input_multiple * 64;
        const Extent out = L::out_extent(Extent{probe, probe});
        p *= out.h;
        q *= probe;
        const std::size_t g = gcd_size(p, q);
        p /= g;
        q /= g;
    };
    (step.template operator()<std::tuple_element_t<I, Tuple>>(), ...);
    return m;
}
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
    static constexpr std::size_t input_multiple = detail::sequence_input_multiple<layers_type>(std::make_index_sequence<N>{});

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
        Workspace<T> scratch[2];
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

    void forward(ConstView<Cin, T> x, TensorView<out_channels, T> y) const {
        require_input_multiple<SequentialOf>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "Sequential output");
        forward_from<0>(x, y);
    }
    void forward_train(ConstView<Cin, T> x, TensorView<out_channels, T> y, Cache& c) {
        require_input_multiple<SequentialOf>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "Sequential output");
        train_from<0>(x, y, c);
    }
    void backward(ConstView<Cin, T> x, ConstView<out_channels, T> y, ConstView<out_channels, T> dy, TensorView<Cin, T> dx,
                  Cache& c) {
        backward_from<N - 1>(x, y, dy, dx, c);
    }
    template <class F>
    void for_each_parameter(F&& f) {
        each_param<0>(f);
    }
    void zero_grad() {
        std::apply([](auto&... l) { (l.zero_grad(), ...); }, layers_);
    }

private:
    template <std::size_t I, class In>
    void forward_from(In x, TensorView<out_channels, T> y) const {
        if constexpr (I == N - 1) {
            std::get<I>(layers_).forward(x, y);
        } else {
            constexpr std::size_t C = layer_type<I>::out_channels;
            auto buf = ws_[I % 2].template view<C>(layer_type<I>::out_extent(x.extent()));
            std::get<I>(layers_).forward(x, buf);
            forward_from<I + 1>(ConstView<C, T>(buf), y);
        }
    }
    template <std::size_t I, class In>
    void train_from(In x, TensorView<out_channels, T> y, Cache& c) {
        if constexpr (I == N - 1) {
            std::get<I>(layers_).forward_train(x, y, std::get<I>(c.children));
        } else {
            constexpr std::size_t C = layer_type<I>::out_channels;
            const Extent e = layer_type<I>::out_extent(x.extent());
            TensorView<C, T> buf;
            if constexpr (keeps_activation<I>) {
                auto& t = std::get<I>(c.acts);
                if (!(t.extent() == e)) t.resize(e);
                buf = t.view();
            } else {
                buf = c.scratch[I % 2].template view<C>(e);
            }
            std::get<I>(layers_).forward_train(x, buf, std::get<I>(c.children));
            train_from<I + 1>(ConstView<C, T>(buf), y, c);
        }
    }
    /// Input of layer I as kept by the training forward (empty if not kept).
    template <std::size_t I>
    ConstView<layer_type<I>::in_channels, T> kept_input(ConstView<Cin, T> x, Cache& c) const {
        if constexpr (I == 0) return x;
        else if constexpr (keeps_activation<I - 1>) return std::get<I - 1>(c.acts).view();
        else return {};
    }
    template <std::size_t I>
    void backward_from(ConstView<Cin, T> x, ConstView<out_channels, T> y, ConstView<layer_type<I>::out_channels, T> dy,
                       TensorView<Cin, T> dx, Cache& c) {
        constexpr std::size_t CinI = layer_type<I>::in_channels;
        ConstView<layer_type<I>::out_channels, T> yI;
        if constexpr (I == N - 1) yI = y;
        else if constexpr (keeps_activation<I>) yI = std::get<I>(c.acts).view();
        const auto xI = kept_input<I>(x, c);
        if constexpr (I == 0) {
            std::get<0>(layers_).backward(xI, yI, dy, dx, std::get<0>(c.children));
        } else {
            // The input extent of layer I is the extent of activation I-1.
            const Extent e = extent_after<I>(x.extent());
            auto g = grad_ws_[I % 2].template view<CinI>(e);
            std::get<I>(layers_).backward(xI, yI, dy, g, std::get<I>(c.children));
            backward_from<I - 1>(x, y, ConstView<CinI, T>(g), dx, c);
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
    mutable Workspace<T> ws_[2];
    Workspace<T> grad_ws_[2];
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
