// SPDX-License-Identifier: MIT
// prodeb — MaxPool2: 2×2 max pooling, stride 2 (channel-generic).
//
// Backward recomputes the arg-max from the input (first maximum in the order (0,0), (0,1),
// (1,0), (1,1)), so only x is kept for training — not the output nor an index map.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/leaf_layer.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <cstring>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t C, class T = float>
class MaxPool2Of : public LeafLayer<MaxPool2Of<C, T>, T> {
public:
    static constexpr std::size_t in_channels = C;
    static constexpr std::size_t out_channels = C;
    static constexpr bool backward_needs_input = true;
    static constexpr bool backward_needs_output = false;
    static constexpr std::size_t input_multiple = 2;
    /// Row bands (nn/bands.hpp): each output row from its two input rows.
    static constexpr std::size_t band_quantum = 1, band_halo = 0;
    static constexpr RowRange band_input(std::size_t from, std::size_t to) { return {2 * from, 2 * to}; }
    static constexpr Extent out_extent(Extent e) {
        if (e.h % 2 != 0 || e.w % 2 != 0) throw std::invalid_argument("prodeb: MaxPool2 needs even height and width");
        return {e.h / 2, e.w / 2};
    }

    void forward(ConstView<C, T> x, TensorView<C, T> y, Context<T>&) const {
        require_input_multiple<MaxPool2Of>(x.extent(), "MaxPool2");
        require_extent(y, out_extent(x.extent()), "MaxPool2 output");
        const std::size_t H = y.height(), W = y.width();
        parallel_for(C * H, [&](std::size_t b, std::size_t e) {
            for (std::size_t t = b; t < e; ++t) {
                const std::size_t c = t / H, r = t % H;
                const T* a = x.row(c, static_cast<std::ptrdiff_t>(2 * r));
                const T* d = x.row(c, static_cast<std::ptrdiff_t>(2 * r + 1));
                T* o = y.row(c, static_cast<std::ptrdiff_t>(r));
                std::size_t i = 0;
                // Where the pairs are deinterleaved by permutes, a vector of outputs per step with the
                // loop's comparisons lane by lane (the same first maximum, NaN and signed zero included).
                if constexpr (simd::fast_deinterleave2<T>) {
                    constexpr std::size_t V = simd::width<T>;
                    for (; i + V <= W; i += V) {
                        simd::vec<T> m, a1, d0, d1;
                        simd::load_deinterleaved2(a + 2 * i, m, a1);
                        simd::load_deinterleaved2(d + 2 * i, d0, d1);
                        m = simd::take_if_greater(simd::take_if_greater(simd::take_if_greater(m, a1), d0), d1);
                        simd::store(o + i, m);
                    }
                }
                for (; i < W; ++i) {
                    T m = a[2 * i];
                    if (m < a[2 * i + 1]) m = a[2 * i + 1];
                    if (m < d[2 * i]) m = d[2 * i];
                    if (m < d[2 * i + 1]) m = d[2 * i + 1];
                    o[i] = m;
                }
            }
        });
    }
    /// Routes each dy to the first maximum of its 2×2 window (overwriting or adding into dx).
    void backward(ConstView<C, T> x, ConstView<C, T>, TensorView<C, T> dy, TensorView<C, T> dx, NoCache&, Context<T>&, GradMode mode) {
        if (dx.empty()) return;
        const bool add = mode == GradMode::accumulate;
        require_extent(dx, x.extent(), "MaxPool2 input gradient");
        const std::size_t H = dy.height(), W = dy.width();
        parallel_for(C * H, [&](std::size_t b, std::size_t e) {
            for (std::size_t t = b; t < e; ++t) {
                const std::size_t c = t / H, r = t % H;
                const T* a = x.row(c, static_cast<std::ptrdiff_t>(2 * r));
                const T* d = x.row(c, static_cast<std::ptrdiff_t>(2 * r + 1));
                const T* g = dy.row(c, static_cast<std::ptrdiff_t>(r));
                T* ga = dx.row(c, static_cast<std::ptrdiff_t>(2 * r));
                T* gd = dx.row(c, static_cast<std::ptrdiff_t>(2 * r + 1));
                if (!add) {
                    std::memset(ga, 0, 2 * W * sizeof(T));
                    std::memset(gd, 0, 2 * W * sizeof(T));
                }
                for (std::size_t i = 0; i < W; ++i) {
                    T m = a[2 * i];
                    T* slot = &ga[2 * i];
                    if (m < a[2 * i + 1]) { m = a[2 * i + 1]; slot = &ga[2 * i + 1]; }
                    if (m < d[2 * i]) { m = d[2 * i]; slot = &gd[2 * i]; }
                    if (m < d[2 * i + 1]) { slot = &gd[2 * i + 1]; }
                    *slot += g[i];
                }
            }
        });
    }
};

/// Channel-generic MaxPool2 for composition: `Sequential<..., MaxPool2, ...>`.
struct MaxPool2 {
    template <std::size_t C, class T>
    using bind = MaxPool2Of<C, T>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
