// SPDX-License-Identifier: MIT
// prodeb — Pool: 2×2 max pooling of both streams, [m | s] -> [pool m | pool s].
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/maxpool2.hpp"
#include "prodeb/nn/streams.hpp"

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t M, std::size_t S, class T>
class PoolOf {
public:
    using scalar = T;
    using Cache = NoCache;
    static constexpr std::size_t in_main = M, in_sub = S, out_main = M, out_sub = S, injections = 0;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = false;
    static constexpr std::size_t input_multiple = 2;
    static constexpr Extent out_extent(Extent e) { return MaxPool2Of<M, T>::out_extent(e); }

    void forward(ConstStreams<M, S, T> x, Streams<M, S, T> y, Context<T>& ctx, typename Context<T>::Lease&& = {}) const {
        pm_.forward(x.main, y.main, ctx);
        ps_.forward(x.sub, y.sub, ctx);
    }
    void forward_train(ConstStreams<M, S, T> x, Streams<M, S, T> y, Cache&, Context<T>& ctx) { forward(x, y, ctx); }

    /// Row bands (nn/bands.hpp).
    static constexpr bool row_banded = true;
    static constexpr std::size_t band_quantum = 1;
    static constexpr std::size_t band_needed(std::size_t to, Extent in) { return leaf_band_needed<MaxPool2Of<M, T>>(to, in); }
    static constexpr std::size_t band_write_end(std::size_t to, Extent) { return to; }
    struct BandState {
        void rewind() {}
    };
    static std::size_t band_lowest_needed(std::size_t from, const BandState&) { return 2 * from; }
    static std::size_t band_output_lowest_needed(std::size_t, const BandState&) { return std::size_t(-1); }
    static std::size_t band_written(std::size_t done, const BandState&) { return done; }
    template <bool Compute>
    void advance(ConstStreams<M, S, T> x, Extent, Streams<M, S, T> y, std::size_t from, std::size_t to, BandState&, Context<T>& ctx) const {
        if constexpr (Compute) {
            leaf_advance(pm_, x.main, y.main, from, to, ctx);
            leaf_advance(ps_, x.sub, y.sub, from, to, ctx);
        }
    }
    void backward(ConstStreams<M, S, T> x, ConstStreams<M, S, T>, Streams<M, S, T> dy, Streams<M, S, T> dx, Cache& c, Context<T>& ctx,
                  GradMode mode) {
        pm_.backward(x.main, {}, dy.main, dx.main, c, ctx, mode);
        ps_.backward(x.sub, {}, dy.sub, dx.sub, c, ctx, mode);
    }
    template <class F>
    void for_each_parameter(F&&, std::size_t) {}
    void zero_grad() {}
    void prepare() {}

private:
    [[no_unique_address]] MaxPool2Of<M, T> pm_;
    [[no_unique_address]] MaxPool2Of<S, T> ps_;
};

/// Both streams pooled: Chain<..., Pool, ...>.
struct Pool {
    template <std::size_t M, std::size_t S, class T, std::size_t First>
    using bind = PoolOf<M, S, T>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
