// SPDX-License-Identifier: MIT
// prodeb — TwoStream<M, S, T, L...>: a chain of stream layers as one ordinary Layer.
//
// The input's first M channels start the main stream and the last S the sub stream; the
// output is [main | sub] of the last layer. So a dual-generator network is a Layer like any
// other: run_padded, check_gradients and Sequential apply to it.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/inject.hpp"
#include "prodeb/nn/skip.hpp"
#include "prodeb/nn/stream_chain.hpp"
#include "prodeb/nn/stream_pool.hpp"
#include "prodeb/nn/streams.hpp"

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t M, std::size_t S, class T, class... Ls>
class TwoStream {
public:
    using body_type = ChainOf<M, S, T, 0, Ls...>;
    using scalar = T;
    using Cache = typename body_type::Cache;
    static constexpr std::size_t in_main = M, in_sub = S;
    static constexpr std::size_t out_main = body_type::out_main, out_sub = body_type::out_sub;
    static constexpr std::size_t in_channels = M + S;
    static constexpr std::size_t out_channels = out_main + out_sub;
    static constexpr bool backward_needs_input = body_type::backward_needs_input;
    static constexpr bool backward_needs_output = body_type::backward_needs_output;
    static constexpr std::size_t input_multiple = body_type::input_multiple;
    static constexpr Extent out_extent(Extent e) { return body_type::out_extent(e); }

    void forward(ConstView<in_channels, T> x, TensorView<out_channels, T> y, Context<T>& ctx) const {
        check(x, y);
        const auto xs = ConstStreams<M, S, T>::split(x);
        const auto ys = Streams<out_main, out_sub, T>::split(y);
        if constexpr (body_type::row_banded)
            if (ctx.band_rows != 0 && ctx.band_rows < x.extent().h) {
                // A dry run measures the windows the maps need, then the bands run.
                typename body_type::BandState st;
                bands<false>(xs, ys, st, ctx);
                st.rewind();
                bands<true>(xs, ys, st, ctx);
                return;
            }
        body_.forward(xs, ys, ctx);
    }
    void forward_train(ConstView<in_channels, T> x, TensorView<out_channels, T> y, Cache& c, Context<T>& ctx) {
        check(x, y);
        body_.forward_train(ConstStreams<M, S, T>::split(x), Streams<out_main, out_sub, T>::split(y), c, ctx);
    }
    void backward(ConstView<in_channels, T> x, ConstView<out_channels, T> y, TensorView<out_channels, T> dy,
                  TensorView<in_channels, T> dx, Cache& c, Context<T>& ctx, GradMode mode) {
        body_.backward(ConstStreams<M, S, T>::split(x), ConstStreams<out_main, out_sub, T>::split(y),
                       Streams<out_main, out_sub, T>::split(dy), Streams<M, S, T>::split(dx), c, ctx, mode);
    }
    template <class F>
    void for_each_parameter(F&& f) {
        body_.for_each_parameter(f, 0);
    }
    void zero_grad() { body_.zero_grad(); }
    void prepare() { body_.prepare(); }
    body_type& body() { return body_; }

private:
    template <bool Compute>
    void bands(ConstStreams<M, S, T> x, Streams<out_main, out_sub, T> y, typename body_type::BandState& st, Context<T>& ctx) const {
        const std::size_t H = y.extent().h;
        for (std::size_t to = 0; to < H;) {
            const std::size_t next = band_align(to + ctx.band_rows, body_type::band_quantum, H);
            body_.template advance<Compute>(x, x.extent(), y, to, next, st, ctx);
            to = next;
        }
    }
    static void check(const ConstView<in_channels, T>& x, const TensorView<out_channels, T>& y) {
        if (x.extent().h == 0 || x.extent().w == 0) throw std::invalid_argument("prodeb: network input is empty");
        require_input_multiple<TwoStream>(x.extent(), "this network");
        require_extent(y, out_extent(x.extent()), "network output");
    }
    body_type body_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
