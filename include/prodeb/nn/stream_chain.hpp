// SPDX-License-Identifier: MIT
// prodeb — Chain<L...>: stream layers applied in order (the two-stream Sequential).
//
// Between layers I and I+1 the two streams live in one map [main | sub] (so an Inject that
// follows reads cat(main, sub) without a copy). Inference borrows that map from the Context
// while layer I+1 runs and gives it back right after; a training forward keeps it in the
// Cache only when layer I needs its output or layer I+1 its input for backward. Backward
// follows from the type: layer N-1, ..., 0, each given what it declared it needs, the
// gradient between layers borrowed from the Context for as long as it is alive.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/chain_engine.hpp"
#include "prodeb/nn/streams.hpp"

#include <array>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn {

namespace detail {
template <std::size_t M, std::size_t S, class T, std::size_t First, class... Ls>
struct bind_stream_chain {
    using type = std::tuple<>;
};
template <std::size_t M, std::size_t S, class T, std::size_t First, class L, class... Rest>
struct bind_stream_chain<M, S, T, First, L, Rest...> {
    using first = bind_streams_t<L, M, S, T, First>;
    using type = decltype(std::tuple_cat(
        std::declval<std::tuple<first>>(),
        std::declval<typename bind_stream_chain<first::out_main, first::out_sub, T, First + first::injections, Rest...>::type>()));
};
template <class Tuple, std::size_t... I>
constexpr std::size_t sum_injections(std::index_sequence<I...>) {
    return (std::size_t{0} + ... + std::tuple_element_t<I, Tuple>::injections);
}
template <class Tuple, std::size_t... I>
auto stream_chain_band_states(std::index_sequence<I...>) -> std::tuple<typename std::tuple_element_t<I, Tuple>::BandState...>;
template <class Tuple, std::size_t... I>
constexpr bool chain_row_banded(std::index_sequence<I...>) {
    return (true && ... && std::tuple_element_t<I, Tuple>::row_banded);
}
/// What passes between the layers of a Chain: one map [main | sub], seen as two streams.
struct StreamChainPolicy {
    template <class L>
    static constexpr std::size_t map_channels = L::out_main + L::out_sub;
    template <class L>
    static constexpr std::size_t in_map_channels = L::in_main + L::in_sub;
    template <class L, class U>
    static Streams<L::out_main, L::out_sub, U> out(const TensorView<L::out_main + L::out_sub, U>& v) {
        return Streams<L::out_main, L::out_sub, U>::split(v);
    }
    template <class L, class U>
    static Streams<L::in_main, L::in_sub, U> in(const TensorView<L::in_main + L::in_sub, U>& v) {
        return Streams<L::in_main, L::in_sub, U>::split(v);
    }
    template <class L, class X, class Y, class Lease>
    static void forward(const L& l, X x, Y y, auto& ctx, Lease&& held) {
        l.forward(x, y, ctx, std::move(held));
    }
};
}  // namespace detail

/// Ls... fed (M, S) channels of T, after First injections of the network (stream layer contract, streams.hpp).
template <std::size_t M, std::size_t S, class T, std::size_t First, class... Ls>
class ChainOf {
    static_assert(sizeof...(Ls) > 0, "prodeb: Chain needs at least one layer");

public:
    using layers_type = typename detail::bind_stream_chain<M, S, T, First, Ls...>::type;
    static constexpr std::size_t N = sizeof...(Ls);
    template <std::size_t I>
    using layer_type = std::tuple_element_t<I, layers_type>;
    using scalar = T;
    using Lease = typename Context<T>::Lease;
    static constexpr std::size_t in_main = M, in_sub = S;
    static constexpr std::size_t out_main = layer_type<N - 1>::out_main, out_sub = layer_type<N - 1>::out_sub;
    static constexpr std::size_t injections = detail::sum_injections<layers_type>(std::make_index_sequence<N>{});
    static constexpr bool backward_needs_input = layer_type<0>::backward_needs_input;
    static constexpr bool backward_needs_output = layer_type<N - 1>::backward_needs_output;
    using engine = detail::ChainEngine<detail::StreamChainPolicy, layers_type, T>;
    template <std::size_t I>
    static constexpr Extent extent_after(Extent e) {
        return engine::template extent_after<I>(e);
    }
    static constexpr Extent out_extent(Extent e) { return extent_after<N>(e); }
    static constexpr std::size_t input_multiple = detail::chain_input_multiple<layers_type>(std::make_index_sequence<N>{});
    template <std::size_t I>
    static constexpr bool keeps_activation = engine::template keeps_activation<I>;

    struct Cache {
        typename engine::Acts acts;
        typename engine::Children children;
    };

    /// Row bands (nn/bands.hpp): each layer runs as far down as the next one's band reads.
    static constexpr bool row_banded = detail::chain_row_banded<layers_type>(std::make_index_sequence<N>{});
    static constexpr std::size_t band_quantum = layer_type<N - 1>::band_quantum;
    /// Output rows layer I computes for chain output rows [·, to) (x: the chain's input extent).
    template <std::size_t I>
    static constexpr std::size_t band_target(std::size_t to, Extent x) {
        if constexpr (I == N - 1) return to;
        else
            return band_align(layer_type<I + 1>::band_needed(band_target<I + 1>(to, x), extent_after<I + 1>(x)), layer_type<I>::band_quantum,
                              extent_after<I + 1>(x).h);
    }
    static constexpr std::size_t band_needed(std::size_t to, Extent in) { return layer_type<0>::band_needed(band_target<0>(to, in), in); }
    static constexpr std::size_t band_write_end(std::size_t to, Extent in) {
        return layer_type<N - 1>::band_write_end(to, extent_after<N - 1>(in));
    }
    /// The maps between layers, as windows of rows (the rows still to be read and those being
    /// written: a band_window each), the layers' states and how far down each layer has computed.
    struct BandState {
        typename engine::Maps maps;
        std::array<BandWindow, N - 1> windows{};
        decltype(detail::stream_chain_band_states<layers_type>(std::make_index_sequence<N>{})) children;
        std::array<std::size_t, N> done{};
        bool bound = false;
        /// Back to the first band, keeping the window heights a dry run measured.
        void rewind() {
            done = {};
            for (BandWindow& w : windows) w.base = 0;
            std::apply([](auto&... c) { (c.rewind(), ...); }, children);
        }
    };
    template <class State>
    static std::size_t band_lowest_needed(std::size_t, const State& st) {
        return layer_type<0>::band_lowest_needed(st.done[0], std::get<0>(st.children));
    }
    template <class State>
    static std::size_t band_written(std::size_t, const State& st) {
        return layer_type<N - 1>::band_written(st.done[N - 1], std::get<N - 1>(st.children));
    }
    template <class State>
    static std::size_t band_output_lowest_needed(std::size_t, const State& st) {
        return layer_type<N - 1>::band_output_lowest_needed(st.done[N - 1], std::get<N - 1>(st.children));
    }
    /// Computes output rows [from, to): from must be where the previous call stopped. Without
    /// Compute, only follows the schedule, measuring the window each map needs.
    template <bool Compute>
    void advance(ConstStreams<M, S, T> x, Extent in, Streams<out_main, out_sub, T> y, std::size_t from, std::size_t to, BandState& st,
                 Context<T>& ctx) const {
        if (from != st.done[N - 1]) throw std::logic_error("prodeb: Chain: bands must follow each other");
        if constexpr (Compute)
            if (!st.bound) {
                bind_band_maps<0>(in, st, ctx);
                st.bound = true;
            }
        advance_layer<0, Compute>(x, in, y, to, st, ctx);
    }
    /// `input` (if given) holds x's memory and is given back once x is dead.
    void forward(ConstStreams<M, S, T> x, Streams<out_main, out_sub, T> y, Context<T>& ctx, Lease&& input = {}) const {
        engine::template forward_from<0>(layers_, x, std::move(input), y, ctx);
    }
    void forward_train(ConstStreams<M, S, T> x, Streams<out_main, out_sub, T> y, Cache& c, Context<T>& ctx) {
        engine::template train_from<0>(layers_, x, Lease{}, y, c, ctx);
    }
    void backward(ConstStreams<M, S, T> x, ConstStreams<out_main, out_sub, T> y, Streams<out_main, out_sub, T> dy, Streams<M, S, T> dx,
                  Cache& c, Context<T>& ctx, GradMode mode) {
        engine::template backward_from<N - 1>(layers_, x, y, dy, Lease{}, dx, c, ctx, mode);
    }
    template <class F>
    void for_each_parameter(F&& f, std::size_t first) {
        each_param<0>(f, first);
    }
    void zero_grad() {
        std::apply([](auto&... l) { (l.zero_grad(), ...); }, layers_);
    }
    void prepare() {
        std::apply([](auto&... l) { (l.prepare(), ...); }, layers_);
    }

private:
    template <std::size_t I>
    using act_streams = typename engine::template Out<I>;

    template <std::size_t I>
    void bind_band_maps(Extent x, BandState& st, Context<T>& ctx) const {
        if constexpr (I < N - 1) {
            constexpr std::size_t C = engine::template C<I>;
            BandWindow& w = st.windows[I];
            const Extent e = extent_after<I + 1>(x);
            w.bind(e.h);
            auto& m = std::get<I>(st.maps);
            const Extent we{w.capacity, e.w};
            // A raw buffer: the window's halo rows hold image rows, so the pool must not take it
            // for a map with a zero halo afterwards.
            m.lease = ctx.acquire(map_elements<C, T>(we));
            m.view = TensorView<C, T>(m.lease.data(), we);
            zero_halo(m.view);
            bind_band_maps<I + 1>(x, st, ctx);
        }
    }
    /// Map I as the image-sized view its window stands for.
    template <std::size_t I>
    auto window_view(const BandState& st, Extent x) const {
        const auto& v = std::get<I>(st.maps).view;
        return TensorView<engine::template C<I>, T>(v.planes(), extent_after<I + 1>(x), v.stride(), v.plane_stride(),
                                                                             st.windows[I].base);
    }
    /// Layer I (input `in`; x: the chain's input extent) and the layers after it, each as far
    /// down as chain output rows [·, to) need.
    template <std::size_t I, bool Compute, class In>
    void advance_layer(In in, Extent x, Streams<out_main, out_sub, T> y, std::size_t to, BandState& st, Context<T>& ctx) const {
        std::size_t& done = st.done[I];
        const std::size_t t = band_target<I>(to, x);
        if constexpr (I == N - 1) {
            if (t > done) std::get<I>(layers_).template advance<Compute>(in, extent_after<I>(x), y, done, t, std::get<I>(st.children), ctx);
            done = std::max(done, t);
        } else {
            if (t > done) {
                // Map I must hold the rows still to be read — by layer I + 1 and by layer I itself
                // (a skip level reads its kept maps) — and those layer I writes now.
                const std::size_t lo =
                    std::min(layer_type<I + 1>::band_lowest_needed(st.done[I + 1], std::get<I + 1>(st.children)),
                             layer_type<I>::band_output_lowest_needed(done, std::get<I>(st.children)));
                const std::size_t write_end = layer_type<I>::band_write_end(t, extent_after<I>(x));
                BandWindow& w = st.windows[I];
                if constexpr (Compute) {
                    if (w.slide(lo, layer_type<I>::band_written(done, std::get<I>(st.children)), write_end))
                        slide_window(std::get<I>(st.maps).view, w);
                    const auto o = act_streams<I>::split(window_view<I>(st, x));
                    std::get<I>(layers_).template advance<true>(in, extent_after<I>(x), o, done, t, std::get<I>(st.children), ctx);
                } else {
                    w.measure(lo, write_end);
                    std::get<I>(layers_).template advance<false>(in, extent_after<I>(x), act_streams<I>{}, done, t, std::get<I>(st.children), ctx);
                }
                done = t;
            }
            const auto o = Compute ? act_streams<I>::split(window_view<I>(st, x)) : act_streams<I>{};
            advance_layer<I + 1, Compute>(ConstStreams<layer_type<I>::out_main, layer_type<I>::out_sub, T>(o), x, y, to, st, ctx);
        }
    }
    /// Moves the rows a window keeps (from its new base − 1 to what was written, `written`) to
    /// its top, and zeroes the row below the image once the window reaches it.
    template <std::size_t C>
    static void slide_window(const TensorView<C, T>& v, const BandWindow& w) {
        constexpr std::size_t pad = Layout<T>::pad;  // row() points past the left pad
        for (std::size_t c = 0; c < C; ++c) {
            if (w.moved_rows)
                std::memmove(v.row(c, -1) - pad, v.row(c, w.moved_from) - pad, w.moved_rows * v.stride() * sizeof(T));
            if (w.base + w.capacity >= w.height)
                std::memset(v.row(c, static_cast<std::ptrdiff_t>(w.height - w.base)) - pad, 0, v.stride() * sizeof(T));
        }
    }
    template <std::size_t I, class F>
    void each_param(F& f, std::size_t first) {
        if constexpr (I < N) {
            std::get<I>(layers_).for_each_parameter(f, first);
            each_param<I + 1>(f, first + layer_type<I>::injections);
        }
    }

    layers_type layers_;
};

/// Stream layers in order, as one stream layer.
template <class... Ls>
struct Chain {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = ChainOf<M, S, T, First, Ls...>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
