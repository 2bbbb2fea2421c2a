// SPDX-License-Identifier: MIT
// prodeb — 3×3 convolution (stride 1, zero padding 1) by Winograd F(m, 3) down the columns
// and direct 1×3 taps along the rows: "F(m×1, 3×3)".
//
// Why one-dimensional: the planar halo layout (tensor.hpp) vectorises along rows. A 2-D
// Winograd tile needs its columns gathered (a transpose per tile); a transform down the
// columns combines whole rows, so every step stays a contiguous vector operation, and the
// row direction keeps the register-blocked direct kernel with 3 taps instead of 9. Per m
// output rows and (input, output) channel pair: 3·(m+2) multiply-adds instead of 9·m —
// 1.5× fewer for m = 2, 2× for m = 4, 2.25× for m = 6.
//
// One task = one tile row (m output rows) × one column chunk, in three steps:
//   1. V_ξ[c] = Σ_r Bᵀ[ξ][r] · in[c][m·t − 1 + r]      (the chunk's columns and one vector
//                                                        either side; rows past the bottom
//                                                        halo row read it again, so a band
//                                                        of a taller view — TensorView::rows —
//                                                        reads nothing outside its halo)
//   2. M_ξ[o] = Σ_c Σ_kx U_ξ[o][c][kx] · V_ξ[c][x+kx−1]  (taps_block with KY = 1; U_ξ =
//                                                        Σ_ky G[ξ][ky]·w[o][c][ky][·], packed
//                                                        once by pack_conv3x3_winograd)
//   3. out[o][m·t + j] = Act(Σ_ξ Aᵀ[j][ξ]·M_ξ[o] + b[o])  (+ out when accumulating); only rows
//                                                        inside the image are stored
// Scratch (V and M of one task) comes from the caller, one slice per part of the parallel
// loop. Chunks and tasks do not depend on the thread count, so neither do the results.
// Error: bounded by the transforms' growth; measured against a double-precision reference in
// benchmarks/bench_conv_algorithms.cpp and bounded in tests/test_winograd.cpp.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/kernels/planes.hpp"
#include "prodeb/nn/kernels/winograd_matrices.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

/// Elements of the packed, transformed weights: (m+2) transforms × output blocks × in_c × 3 × OB.
template <class T, int M>
constexpr std::size_t packed_conv3x3_winograd_size(std::size_t out_c, std::size_t in_c, bool transpose_flip) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    return std::size_t(M + 2) * ((O + OB - 1) / OB) * I * 3 * OB;
}

/// Tap (ky, kx) from input channel i to output channel o of the convolution a pack is made for:
/// w itself (OIHW, in_c inputs), or with `transpose_flip` its adjoint (channels swapped, taps
/// rotated by 180°). In double, as the Winograd packs compute.
template <class T>
constexpr double packed_weight(const T* w, std::size_t in_c, bool transpose_flip, std::size_t o, std::size_t i, std::size_t ky,
                               std::size_t kx) {
    return transpose_flip ? double(w[((i * in_c + o) * 3 + (2 - ky)) * 3 + (2 - kx)]) : double(w[((o * in_c + i) * 3 + ky) * 3 + kx]);
}

/// Transforms and packs weights w[o][i][ky][kx] (OIHW) as U_ξ = G·w along ky, in the order the
/// row kernel reads them: packed[ξ][block][i][kx][OB] (computed in double, zero-filled past the
/// last output channel). `transpose_flip` packs the adjoint convolution (input gradient).
template <class T, int M>
void pack_conv3x3_winograd(const T* w, std::size_t out_c, std::size_t in_c, bool transpose_flip, T* p) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    constexpr auto& WF = winograd_f3<M>;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    const std::size_t blocks = (O + OB - 1) / OB;
    auto weight = [&](std::size_t o, std::size_t i, std::size_t ky, std::size_t kx) { return packed_weight(w, in_c, transpose_flip, o, i, ky, kx); };
    for (std::size_t xi = 0; xi < std::size_t(M + 2); ++xi)
        for (std::size_t b = 0; b < blocks; ++b)
            for (std::size_t i = 0; i < I; ++i)
                for (std::size_t kx = 0; kx < 3; ++kx)
                    for (std::size_t ob = 0; ob < OB; ++ob) {
                        const std::size_t o = b * OB + ob;
                        double u = 0;
                        if (o < O)
                            for (std::size_t ky = 0; ky < 3; ++ky) u += WF.G[xi][ky] * weight(o, i, ky, kx);
                        p[(((xi * blocks + b) * I + i) * 3 + kx) * OB + ob] = T(u);
                    }
}

/// How a call is split: tasks (tile row × column chunk), parts (one per thread) and the
/// scratch each part needs. The chunk width keeps one task's V rows near 256 KiB.
template <class T, int M>
struct WinogradPlan {
    static constexpr std::size_t n = M + 2;
    static constexpr std::size_t W = simd::width<T>;
    std::size_t in_c = 0, vectors = 0, chunk_vectors = 0, chunks = 0, tile_rows = 0, tasks = 0, parts = 0;
    std::size_t v_size = 0, m_size = 0;

    WinogradPlan(Extent e, std::size_t in_channels, std::size_t threads) : in_c(in_channels) {
        constexpr std::size_t NX = Conv3x3Blocking<T>::NX;
        if (e.h == 0 || e.w == 0 || in_c == 0)
            throw std::invalid_argument("prodeb: conv3x3 (Winograd): empty input (" + to_string(e) + ", " + std::to_string(in_c) + " channels)");
        vectors = (e.w + W - 1) / W;
        const std::size_t budget = (std::size_t(256) << 10) / sizeof(T);
        std::size_t cv = budget / (n * in_c * W);
        cv = cv > 2 ? cv - 2 : 1;
        cv = std::max<std::size_t>(NX, cv / NX * NX);
        chunk_vectors = std::min(cv, vectors);
        chunks = (vectors + chunk_vectors - 1) / chunk_vectors;
        tile_rows = (e.h + M - 1) / M;
        tasks = tile_rows * chunks;
        parts = std::max<std::size_t>(1, std::min(threads, tasks));
        v_size = n * in_c * (chunk_vectors + 2) * W;
        m_size = n * Conv3x3Blocking<T>::OB * chunk_vectors * W;
    }
    std::size_t scratch_per_part() const { return v_size + m_size; }
    std::size_t scratch_size() const { return parts * scratch_per_part(); }
};

namespace detail {

// Σ_r Row[r]·d[r] for a compile-time coefficient row: zero terms are skipped, ±1 are adds.
template <class T, class Coef, std::size_t... R>
PRODEB_ALWAYS_INLINE inline simd::vec<T> combine(simd::vec<T> acc, const simd::vec<T>* d, std::index_sequence<R...>) {
    auto term = [&]<std::size_t r>() PRODEB_ALWAYS_INLINE {
        constexpr double c = Coef::template at<r>();
        if constexpr (c == 1.0) acc = acc + d[r];
        else if constexpr (c == -1.0) acc = acc - d[r];
        else if constexpr (c != 0.0) acc = simd::fma(simd::broadcast(T(c)), d[r], acc);
    };
    (term.template operator()<R>(), ...);
    return acc;
}

template <int M, std::size_t X>
struct BTRow {
    template <std::size_t r>
    static constexpr double at() { return winograd_f3<M>.BT[X][r]; }
};
template <int M, std::size_t J>
struct ATRow {
    template <std::size_t r>
    static constexpr double at() { return winograd_f3<M>.AT[J][r]; }
};

/// Step 1 for one input channel: n transformed rows of `count` vectors from the rows in[r].
template <class T, int M>
inline void winograd_input_rows(const T* const* in, T* out, std::size_t out_stride, std::size_t count) {
    constexpr std::size_t n = M + 2, W = simd::width<T>;
    for (std::size_t v = 0; v < count; ++v) {
        simd::vec<T> d[n];
        PRODEB_UNROLL for (std::size_t r = 0; r < n; ++r) d[r] = simd::load(in[r] + v * W);
        [&]<std::size_t... X>(std::index_sequence<X...>) PRODEB_ALWAYS_INLINE {
            ((simd::store(out + X * out_stride + v * W,
                          combine<T, BTRow<M, X>>(simd::broadcast(T(0)), d, std::make_index_sequence<n>{}))),
             ...);
        }(std::make_index_sequence<n>{});
    }
}

/// Step 3 for one output channel: rows j < rows of out from the n rows of M.
template <class T, int M, class Act, bool Accumulate>
inline void winograd_output_rows(const T* m, std::size_t m_stride, T bias, T* const* out, std::size_t rows, std::size_t count) {
    constexpr std::size_t n = M + 2, W = simd::width<T>;
    const simd::vec<T> b = simd::broadcast(bias);
    for (std::size_t v = 0; v < count; ++v) {
        simd::vec<T> d[n];
        PRODEB_UNROLL for (std::size_t r = 0; r < n; ++r) d[r] = simd::load(m + r * m_stride + v * W);
        [&]<std::size_t... J>(std::index_sequence<J...>) PRODEB_ALWAYS_INLINE {
            auto row = [&]<std::size_t j>() PRODEB_ALWAYS_INLINE {
                if (j >= rows) return;
                simd::vec<T> acc = combine<T, ATRow<M, j>>(b, d, std::make_index_sequence<n>{});
                if constexpr (Accumulate) acc = acc + simd::load(out[j] + v * W);
                simd::store(out[j] + v * W, Act::apply(acc));
            };
            (row.template operator()<J>(), ...);
        }(std::make_index_sequence<std::size_t(M)>{});
    }
}

template <class T, int M, class Act, bool Accumulate>
void conv3x3_winograd_run(Planes<const T> in, Planes<T> out, const T* packed, const T* bias, const WinogradPlan<T, M>& plan,
                          T* scratch) {
    constexpr std::size_t n = M + 2, W = simd::width<T>, OB = Conv3x3Blocking<T>::OB;
    const std::size_t H = in.extent.h, Wd = in.extent.w, in_c = in.channels;
    const std::size_t blocks = (out.channels + OB - 1) / OB;
    const std::size_t vrow = (plan.chunk_vectors + 2) * W;      // one V row: the chunk ± one vector
    const std::size_t mrow = plan.chunk_vectors * W;            // one M row
    parallel_for(plan.parts, [&](std::size_t part_begin, std::size_t part_end) {
        for (std::size_t part = part_begin; part < part_end; ++part) {
            T* V = scratch + part * plan.scratch_per_part();
            T* Mb = V + plan.v_size;
            const std::size_t t_begin = plan.tasks * part / plan.parts, t_end = plan.tasks * (part + 1) / plan.parts;
            for (std::size_t task = t_begin; task < t_end; ++task) {
                const std::size_t tr = task / plan.chunks, chunk = task % plan.chunks;
                const std::size_t v0 = chunk * plan.chunk_vectors;
                const std::size_t count = std::min(plan.chunk_vectors, plan.vectors - v0);
                const std::size_t x0 = v0 * W, y0 = tr * std::size_t(M);
                // 1. transformed input rows, V[ξ][c][·]; column 0 of a V row is column x0 − W.
                for (std::size_t c = 0; c < in_c; ++c) {
                    const T* rows[n];
                    for (std::size_t r = 0; r < n; ++r) {
                        const std::ptrdiff_t yy = static_cast<std::ptrdiff_t>(y0 + r) - 1;
                        rows[r] = in.row(c, std::min(yy, static_cast<std::ptrdiff_t>(H))) + x0 - W;
                    }
                    winograd_input_rows<T, M>(rows, V + c * vrow, in_c * vrow, count + 2);
                }
                // The next tile row's new input rows, while this one computes (same columns).
                if (task + 1 < t_end)
                    prefetch_rows(in, static_cast<std::ptrdiff_t>(y0 + M + 1), static_cast<std::ptrdiff_t>(y0 + 2 * M + 1),
                                  static_cast<std::ptrdiff_t>(x0) - static_cast<std::ptrdiff_t>(W), (count + 2) * W);
                const std::size_t rows_here = std::min<std::size_t>(std::size_t(M), H - y0);
                for (std::size_t b = 0; b < blocks; ++b) {
                    const std::size_t oc0 = b * OB, noc = std::min(OB, out.channels - oc0);
                    // 2. M_ξ for this block of output channels: the 1×3 row kernel.
                    for (std::size_t xi = 0; xi < n; ++xi)
                        taps_dispatch_oc<T, 1, act::Identity, false>(noc, std::make_index_sequence<OB>{}, V + xi * in_c * vrow + W - 1,
                                                                     vrow, 0, in_c, packed + (xi * blocks + b) * in_c * 3 * OB, nullptr,
                                                                     Mb + xi * OB * mrow, mrow, count);
                    // 3. output rows of the tile row.
                    for (std::size_t o = 0; o < noc; ++o) {
                        T* dst[M];
                        for (std::size_t j = 0; j < rows_here; ++j) dst[j] = out.row(oc0 + o, static_cast<std::ptrdiff_t>(y0 + j)) + x0;
                        winograd_output_rows<T, M, Act, Accumulate>(Mb + o * mrow, OB * mrow, bias ? bias[oc0 + o] : T(0), dst, rows_here,
                                                                    count);
                        const std::size_t spill = (v0 + count) * W > Wd ? (v0 + count) * W - Wd : 0;
                        if (spill)
                            for (std::size_t j = 0; j < rows_here; ++j) std::memset(dst[j] + (Wd - x0), 0, spill * sizeof(T));
                    }
                }
            }
        }
    });
}

}  // namespace detail

/// out = Act(conv3x3(in) + bias) (or out += conv3x3(in) + bias with `accumulate`, Act must then be
/// Identity) with F(M×1, 3×3). `packed` comes from pack_conv3x3_winograd<T, M> for
/// (out.channels, in.channels); `scratch` holds plan.scratch_size() elements for
/// plan = WinogradPlan<T, M>(in.extent, in.channels, threads) with the same thread count.
template <class T, int M, class Act = act::Identity>
void conv3x3_winograd_forward(Planes<const T> in, Planes<T> out, const T* packed, const T* bias, const WinogradPlan<T, M>& plan,
                              T* scratch, bool accumulate = false) {
    if (!(in.extent == out.extent)) throw std::invalid_argument("prodeb: conv3x3 (Winograd): input and output extents differ");
    if (plan.in_c != in.channels || plan.vectors != (in.extent.w + plan.W - 1) / plan.W ||
        plan.tile_rows != (in.extent.h + M - 1) / M)
        throw std::invalid_argument("prodeb: conv3x3 (Winograd): the plan was made for another shape");
    if (accumulate) {
        if constexpr (std::is_same_v<Act, act::Identity>) detail::conv3x3_winograd_run<T, M, Act, true>(in, out, packed, bias, plan, scratch);
        else throw std::invalid_argument("prodeb: conv3x3 (Winograd): accumulation needs the identity activation");
    } else {
        detail::conv3x3_winograd_run<T, M, Act, false>(in, out, packed, bias, plan, scratch);
    }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
