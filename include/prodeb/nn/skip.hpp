// SPDX-License-Identifier: MIT
// prodeb — Skip<Keep, Body...>: a U-Net level on two streams. With a = Keep(x) and Body the
// chain of the remaining layers,
//   y = [ Body(a).m, a.m | Body(a).s, a.s ]
// i.e. Body's output concatenated with the kept maps on each stream (ProDebNet:
// m8 = conv(cat(cat(m7, m4), cat(s7, s4))), s8 = conv(cat(s7, s4))). Body must give back
// the size it was given (pool … up-convolution), and Keep must keep the size.
//
// Copy-free both ways: Keep writes `a` straight into the back slices of y, Body reads it
// there and writes the front slices. In backward the gradient of `a` is the back slices of
// dy plus Body's input gradient, which Body adds into those very slices (GradMode::accumulate)
// before Keep's backward reads them.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/stream_chain.hpp"
#include "prodeb/nn/streams.hpp"

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <class K, class B>
class SkipOf {
    static_assert(K::out_main == B::in_main && K::out_sub == B::in_sub, "prodeb: Skip: the body must take what Keep produces");
    static_assert(K::out_extent(Extent{64 * B::input_multiple, 64 * B::input_multiple}) ==
                      Extent{64 * B::input_multiple, 64 * B::input_multiple},
                  "prodeb: Skip: Keep must keep the size");
    static_assert(B::out_extent(Extent{64 * B::input_multiple, 64 * B::input_multiple}) ==
                      Extent{64 * B::input_multiple, 64 * B::input_multiple},
                  "prodeb: Skip: the body must give back the size it is given (pool ... up-convolution)");
    static constexpr std::size_t KM = K::out_main, KS = K::out_sub, BM = B::out_main, BS = B::out_sub;

public:
    using scalar = typename K::scalar;
    using T = scalar;
    static constexpr std::size_t in_main = K::in_main, in_sub = K::in_sub;
    static constexpr std::size_t out_main = BM + KM, out_sub = BS + KS;
    static constexpr std::size_t injections = K::injections + B::injections;
    static constexpr bool backward_needs_input = K::backward_needs_input;
    // a and Body's output live in y.
    static constexpr bool backward_needs_output = K::backward_needs_output || B::backward_needs_input || B::backward_needs_output;
    static constexpr std::size_t input_multiple = std::lcm(K::input_multiple, B::input_multiple);
    static constexpr Extent out_extent(Extent e) { return K::out_extent(e); }
    struct Cache {
        typename K::Cache keep;
        typename B::Cache body;
    };

    /// Row bands (nn/bands.hpp): Keep runs as far down as Body's next band reads (and y shows).
    static constexpr bool row_banded = K::row_banded && B::row_banded;
    static constexpr std::size_t band_quantum = std::lcm(K::band_quantum, B::band_quantum);
    static constexpr std::size_t keep_target(std::size_t to, Extent in) {
        return band_align(std::max(to, B::band_needed(to, in)), K::band_quantum, in.h);
    }
    static constexpr std::size_t band_needed(std::size_t to, Extent in) { return K::band_needed(keep_target(to, in), in); }
    /// Keep writes its rows of y ahead of Body's.
    static constexpr std::size_t band_write_end(std::size_t to, Extent in) { return std::max(to, keep_target(to, in)); }
    struct BandState {
        typename K::BandState keep;
        typename B::BandState body;
        std::size_t kept = 0;  // rows of a computed
        void rewind() {
            keep.rewind();
            body.rewind();
            kept = 0;
        }
    };
    static std::size_t band_lowest_needed(std::size_t, const BandState& st) { return K::band_lowest_needed(st.kept, st.keep); }
    /// Body reads a, which lies in y.
    static std::size_t band_output_lowest_needed(std::size_t, const BandState& st) { return B::band_lowest_needed(0, st.body); }
    static std::size_t band_written(std::size_t done, const BandState& st) { return std::max(done, st.kept); }
    template <bool Compute>
    void advance(ConstStreams<in_main, in_sub, T> x, Extent in, Streams<out_main, out_sub, T> y, std::size_t from, std::size_t to,
                 BandState& st, Context<T>& ctx) const {
        const auto a = kept(y);
        const std::size_t k = keep_target(to, in);
        if (k > st.kept) {
            keep_.template advance<Compute>(x, in, a, st.kept, k, st.keep, ctx);
            st.kept = k;
        }
        body_.template advance<Compute>(ConstStreams<KM, KS, T>(a), in, front(y), from, to, st.body, ctx);
    }

    /// `input` (if given) holds x's memory: it is given back as soon as Keep has run, so x is
    /// not alive while Body runs.
    void forward(ConstStreams<in_main, in_sub, T> x, Streams<out_main, out_sub, T> y, Context<T>& ctx,
                 typename Context<T>::Lease&& input = {}) const {
        typename Context<T>::Lease mine = std::move(input);
        const auto a = kept(y);
        keep_.forward(x, a, ctx);
        mine.reset();
        body_.forward(a, front(y), ctx);
    }
    void forward_train(ConstStreams<in_main, in_sub, T> x, Streams<out_main, out_sub, T> y, Cache& c, Context<T>& ctx) {
        const auto a = kept(y);
        keep_.forward_train(x, a, c.keep, ctx);
        body_.forward_train(a, front(y), c.body, ctx);
    }
    void backward(ConstStreams<in_main, in_sub, T> x, ConstStreams<out_main, out_sub, T> y, Streams<out_main, out_sub, T> dy,
                  Streams<in_main, in_sub, T> dx, Cache& c, Context<T>& ctx, GradMode mode) {
        const auto da = kept(dy);
        body_.backward(kept(y), front(y), front(dy), da, c.body, ctx, GradMode::accumulate);
        keep_.backward(x, kept(y), da, dx, c.keep, ctx, mode);
    }
    template <class F>
    void for_each_parameter(F&& f, std::size_t first) {
        keep_.for_each_parameter(f, first);
        body_.for_each_parameter(f, first + K::injections);
    }
    void zero_grad() {
        keep_.zero_grad();
        body_.zero_grad();
    }
    void prepare() {
        keep_.prepare();
        body_.prepare();
    }

private:
    template <class U>
    static Streams<KM, KS, U> kept(const Streams<out_main, out_sub, U>& y) { return y.template slices<BM, KM, BS, KS>(); }
    template <class U>
    static Streams<BM, BS, U> front(const Streams<out_main, out_sub, U>& y) { return y.template slices<0, BM, 0, BS>(); }

    K keep_;
    B body_;
};

/// Keep's output, kept and concatenated after the output of the chain Body... on each stream.
template <class Keep, class... Body>
struct Skip {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = SkipOf<bind_streams_t<Keep, M, S, T, First>,
                        ChainOf<bind_streams_t<Keep, M, S, T, First>::out_main, bind_streams_t<Keep, M, S, T, First>::out_sub, T,
                                First + bind_streams_t<Keep, M, S, T, First>::injections, Body...>>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
