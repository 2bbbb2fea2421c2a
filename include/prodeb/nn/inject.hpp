// SPDX-License-Identifier: MIT
// prodeb — feature injection on two streams: Inject<LM, LS> maps [m | s] to
//   m' = LM(cat(m, s)),   s' = LS(s)
// (ProDebNet's main generator sees the sub generator's input at every layer). LM is fed
// M + S channels, LS is fed S; concrete layers are checked against those counts at compile
// time, channel-generic ones adapt. Heads<LP> and Heads<LP, LT> are the same operation for
// the output layers (parameters "p_head" and "t_head"; without LT the sub stream ends).
//
// Copy-free when the producer placed m and s adjacently (chains and skips do); otherwise the
// input is joined into a borrowed map. In backward LM writes (or adds, per mode) the gradient
// of cat(m, s) and LS adds its gradient of s on top: no temporary, no extra pass.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/streams.hpp"

#include <numeric>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace nn {

namespace detail {
// Appended rather than "m" + to_string(k): GCC 12 reports a false -Wrestrict for the latter.
inline std::string numbered(char prefix, std::size_t k) {
    std::string s(1, prefix);
    s += std::to_string(k);
    return s;
}
struct NumberedNames {
    static std::string main(std::size_t k) { return numbered('m', k); }
    static std::string sub(std::size_t k) { return numbered('s', k); }
    static constexpr std::size_t counts = 1;
};
struct HeadNames {
    static std::string main(std::size_t) { return "p_head"; }
    static std::string sub(std::size_t) { return "t_head"; }
    static constexpr std::size_t counts = 0;
};
/// The sub stream of a head without LT: it ends (0 output channels).
struct EndStream {};
}  // namespace detail

/// LM on cat(m, s) and LS on s (LS = void: the sub stream ends).
template <class LM, class LS, std::size_t M, std::size_t S, class Names>
class InjectOf {
    static constexpr bool has_sub = !std::is_void_v<LS>;
    struct NoSub {
        static constexpr std::size_t out_channels = 0, input_multiple = 1, band_quantum = 1;
        static constexpr bool backward_needs_input = false, backward_needs_output = false;
        static constexpr Extent out_extent(Extent e) { return e; }
        using Cache = NoCache;
    };
    using Sub = std::conditional_t<has_sub, LS, NoSub>;

public:
    using scalar = typename LM::scalar;
    using T = scalar;
    static constexpr std::size_t in_main = M, in_sub = S;
    static constexpr std::size_t out_main = LM::out_channels, out_sub = Sub::out_channels;
    static constexpr std::size_t injections = Names::counts;
    static constexpr bool backward_needs_input = LM::backward_needs_input || Sub::backward_needs_input;
    static constexpr bool backward_needs_output = LM::backward_needs_output || Sub::backward_needs_output;
    static constexpr std::size_t input_multiple = std::lcm(LM::input_multiple, Sub::input_multiple);
    static constexpr Extent out_extent(Extent e) {
        if (!(LM::out_extent(e) == Sub::out_extent(e))) throw std::invalid_argument("prodeb: Inject: the two layers change the size differently");
        return LM::out_extent(e);
    }
    struct Cache {
        typename LM::Cache m;
        typename Sub::Cache s;
        Tensor<M + S, T> joined;  // only when the input was not adjacent
    };

    /// Row bands (nn/bands.hpp): both layers on the same rows.
    static constexpr bool row_banded = RowBanded<LM> && (!has_sub || RowBanded<Sub>);
    static constexpr std::size_t band_quantum = std::lcm(std::size_t(LM::band_quantum), std::size_t(Sub::band_quantum));
    static constexpr std::size_t band_needed(std::size_t to, Extent in) {
        if constexpr (has_sub) return std::max(leaf_band_needed<LM>(to, in), leaf_band_needed<LS>(to, in));
        else return leaf_band_needed<LM>(to, in);
    }
    static constexpr std::size_t band_write_end(std::size_t to, Extent) { return to; }
    struct BandState {
        Tensor<M + S, T> joined;  // only when the input is not adjacent: its rows copied so far
        std::size_t copied = 0;
        void rewind() { copied = 0; }
    };
    static std::size_t band_lowest_needed(std::size_t from, const BandState&) { return LM::band_input(from, from).begin; }
    static std::size_t band_output_lowest_needed(std::size_t, const BandState&) { return std::size_t(-1); }
    static std::size_t band_written(std::size_t done, const BandState&) { return done; }
    template <bool Compute>
    void advance(ConstStreams<M, S, T> x, Extent, Streams<out_main, out_sub, T> y, std::size_t from, std::size_t to, BandState& st,
                 Context<T>& ctx) const {
        if constexpr (!Compute) return;
        ConstView<M + S, T> in;
        if (auto j = x.joined()) {
            in = *j;
        } else {
            if (!(st.joined.extent() == x.extent())) {
                st.joined.resize(x.extent());
                st.copied = 0;
            }
            const std::size_t need = band_needed(to, x.extent());
            if (need > st.copied) {
                const auto o = Streams<M, S, T>::split(st.joined.view());
                copy<M, T>(x.main.rows(st.copied, need - st.copied), o.main.rows(st.copied, need - st.copied));
                copy<S, T>(x.sub.rows(st.copied, need - st.copied), o.sub.rows(st.copied, need - st.copied));
                st.copied = need;
            }
            in = st.joined.cview();
        }
        leaf_advance(lm_, in, y.main, from, to, ctx);
        if constexpr (has_sub) leaf_advance(ls_, x.sub, y.sub, from, to, ctx);
    }

    void forward(ConstStreams<M, S, T> x, Streams<out_main, out_sub, T> y, Context<T>& ctx, typename Context<T>::Lease&& = {}) const {
        typename Context<T>::template Map<M + S> tmp;
        lm_.forward(joined_input(x, tmp, ctx), y.main, ctx);
        if constexpr (has_sub) ls_.forward(x.sub, y.sub, ctx);
    }
    void forward_train(ConstStreams<M, S, T> x, Streams<out_main, out_sub, T> y, Cache& c, Context<T>& ctx) {
        ConstView<M + S, T> in;
        if (auto j = x.joined()) {
            in = *j;
        } else {
            if (!(c.joined.extent() == x.extent())) c.joined.resize(x.extent());
            copy_streams(x, c.joined.view());
            in = c.joined.view();
        }
        lm_.forward_train(in, y.main, c.m, ctx);
        if constexpr (has_sub) ls_.forward_train(x.sub, y.sub, c.s, ctx);
    }
    void backward(ConstStreams<M, S, T> x, ConstStreams<out_main, out_sub, T> y, Streams<out_main, out_sub, T> dy,
                  Streams<M, S, T> dx, Cache& c, Context<T>& ctx, GradMode mode) {
        ConstView<M + S, T> in;
        if (!x.empty()) {
            if (auto j = x.joined()) in = *j;
            else in = c.joined.view();
        }
        if (dx.empty()) {
            lm_.backward(in, y.main, dy.main, TensorView<M + S, T>{}, c.m, ctx, mode);
            if constexpr (has_sub) ls_.backward(x.sub, y.sub, dy.sub, TensorView<S, T>{}, c.s, ctx, mode);
            return;
        }
        if (auto j = dx.joined()) {
            lm_.backward(in, y.main, dy.main, *j, c.m, ctx, mode);
        } else {
            auto g = ctx.template map<M + S>(dx.extent());
            lm_.backward(in, y.main, dy.main, g.view, c.m, ctx, GradMode::overwrite);
            const auto gs = Streams<M, S, T>::split(g.view);
            if (mode == GradMode::accumulate) {
                add_to<M, T>(gs.main, dx.main);
                add_to<S, T>(gs.sub, dx.sub);
            } else {
                copy<M, T>(gs.main, dx.main);
                copy<S, T>(gs.sub, dx.sub);
            }
        }
        if constexpr (has_sub) ls_.backward(x.sub, y.sub, dy.sub, dx.sub, c.s, ctx, GradMode::accumulate);
    }
    template <class F>
    void for_each_parameter(F&& f, std::size_t first) {
        visit_named<T>(lm_, Names::main(first + 1), f);
        if constexpr (has_sub) visit_named<T>(ls_, Names::sub(first + 1), f);
    }
    void zero_grad() {
        lm_.zero_grad();
        if constexpr (has_sub) ls_.zero_grad();
    }
    void prepare() {
        lm_.prepare();
        if constexpr (has_sub) ls_.prepare();
    }

private:
    static void copy_streams(ConstStreams<M, S, T> x, TensorView<M + S, T> out) {
        const auto o = Streams<M, S, T>::split(out);
        copy<M, T>(x.main, o.main);
        copy<S, T>(x.sub, o.sub);
    }
    static ConstView<M + S, T> joined_input(ConstStreams<M, S, T> x, typename Context<T>::template Map<M + S>& tmp, Context<T>& ctx) {
        if (auto j = x.joined()) return *j;
        tmp = ctx.template map<M + S>(x.extent());
        copy_streams(x, tmp.view);
        return tmp.view;
    }

    LM lm_;
    [[no_unique_address]] std::conditional_t<has_sub, LS, detail::EndStream> ls_;
};

/// m' = LM(cat(m, s)), s' = LS(s).
template <class LM, class LS>
struct Inject {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = InjectOf<bind_layer_t<LM, M + S, T, names::m<First + 1>>, bind_layer_t<LS, S, T, names::s<First + 1>>, M, S,
                          detail::NumberedNames>;
};

/// The output layers: P = LP(cat(m, s)) and, with LT, T̂ = LT(s) (named p_head, t_head).
template <class LP, class LT = void>
struct Heads {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = InjectOf<bind_layer_t<LP, M + S, T, names::p_head>, bind_layer_t<LT, S, T, names::t_head>, M, S, detail::HeadNames>;
};
template <class LP>
struct Heads<LP, void> {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = InjectOf<bind_layer_t<LP, M + S, T, names::p_head>, void, M, S, detail::HeadNames>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
