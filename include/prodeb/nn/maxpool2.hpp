// SPDX-License-Identifier: MIT
// prodeb — MaxPool2: 2×2 max pooling, stride 2 (channel-generic).
//
// Backward recomputes the arg-max from the input (first maximum in the order (0,0), (0,1),
// (1,0), (1,1)), so only x is kept for training — not the output nor an index map.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/bands.hpp"
#include "prodeb/nn/leaf_layer.hpp"
#include "prodeb/thread_pool.hpp"

#include <cstring>
#include <type_traits>

#if defined(__AVX512F__) && !defined(PRODEB_FORCE_SCALAR)
#include <immintrin.h>
#endif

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
#if defined(__AVX512F__) && !defined(PRODEB_FORCE_SCALAR)
                // 16 outputs per step: even and odd columns gathered by permutes, then the scalar
                // loop's comparisons lane by lane (the same first maximum, NaN and signed zero included).
                if constexpr (std::is_same_v<T, float>) {
                    const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
                    const __m512i odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
                    for (; i + 16 <= W; i += 16) {
                        const __m512 a0 = _mm512_loadu_ps(a + 2 * i), a1 = _mm512_loadu_ps(a + 2 * i + 16);
                        const __m512 d0 = _mm512_loadu_ps(d + 2 * i), d1 = _mm512_loadu_ps(d + 2 * i + 16);
                        __m512 m = _mm512_permutex2var_ps(a0, even, a1);
                        for (const __m512 v : {_mm512_permutex2var_ps(a0, odd, a1), _mm512_permutex2var_ps(d0, even, d1),
                                               _mm512_permutex2var_ps(d0, odd, d1)})
                            m = _mm512_mask_mov_ps(m, _mm512_cmp_ps_mask(m, v, _CMP_LT_OQ), v);  // if (m < v) m = v
                        _mm512_storeu_ps(o + i, m);
                    }
                }
#endif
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
