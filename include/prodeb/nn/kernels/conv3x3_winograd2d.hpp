// SPDX-License-Identifier: MIT
// prodeb — 3×3 convolution (stride 1, zero padding 1) by two-dimensional Winograd F(4×4, 3×3).
//
// Each 4×4 output tile comes from a 6×6 input tile d: Y = Aᵀ [ (G g Gᵀ) ⊙ (Bᵀ d B) ] A with the
// F(4, 3) transforms of winograd_matrices.hpp along both axes: 36 multiply-adds per (input,
// output) channel pair for 16 outputs, against 9·16 direct and 18·4 for F(4×1) — 4× and 2× fewer.
// The price is the transforms: the input one is 2-D (and ×2.25 the input in size), so it pays
// where many output channels share each transformed input (kernels/../conv3x3_algorithm.hpp).
//
// Vectorised over tiles: a vector holds one transformed value of `width` horizontally adjacent
// tiles (a "group": 4·width columns of one tile row). Gathering every 4th column is a 4-way
// deinterleave (simd::load_deinterleaved4: 8 permutes per 4 vectors on AVX-512), and the output
// the inverse interleave. One task = up to `per_task` groups, in three steps:
//   1. V[ξη][c][g] = (Bᵀ d B)[ξ][η] of group g's tiles in channel c: along rows first (from the
//      input rows, every 4th column deinterleaved), then down the columns (through a small
//      L1 stage); rows past the bottom halo row read it again (as in F(4×1)), columns past the readable row
//      come from a zero-padded copy;
//   2. M[ξη][o][g] = Σ_c U[ξη][o][c] · V[ξη][c][g]   (taps_block with a single tap: 36 small
//      matrix products; U = G g Gᵀ packed once by pack_conv3x3_winograd2d);
//   3. out = Act(Aᵀ M A + b) (+ out when accumulating), interleaved back into rows; only rows
//      and columns inside the image are stored.
// Every output element is computed by the same operations whatever the tasks or the thread
// count. Error: bounded by the transforms' growth in both directions (measured against a
// double-precision reference in benchmarks/bench_conv_algorithms.cpp, bounded in
// tests/test_winograd.cpp).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/conv3x3.hpp"
#include "prodeb/nn/kernels/conv3x3_winograd.hpp"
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

/// Elements of the packed, transformed weights: 36 transforms × output blocks × in_c × OB.
template <class T>
constexpr std::size_t packed_conv3x3_winograd2d_size(std::size_t out_c, std::size_t in_c, bool transpose_flip) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    return 36 * ((O + OB - 1) / OB) * I * OB;
}

/// Transforms and packs weights w[o][i][ky][kx] (OIHW) as U = G·w·Gᵀ, in the order the
/// products read them: packed[ξ·6 + η][block][i][OB] (computed in double, zero past the last
/// output channel). `transpose_flip` packs the adjoint convolution (input gradient).
template <class T>
void pack_conv3x3_winograd2d(const T* w, std::size_t out_c, std::size_t in_c, bool transpose_flip, T* p) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    constexpr auto& WF = winograd_f3<4>;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    const std::size_t blocks = (O + OB - 1) / OB;
    auto weight = [&](std::size_t o, std::size_t i, std::size_t ky, std::size_t kx) { return packed_weight(w, in_c, transpose_flip, o, i, ky, kx); };
    for (std::size_t xi = 0; xi < 6; ++xi)
        for (std::size_t eta = 0; eta < 6; ++eta)
            for (std::size_t b = 0; b < blocks; ++b)
                for (std::size_t i = 0; i < I; ++i)
                    for (std::size_t ob = 0; ob < OB; ++ob) {
                        const std::size_t o = b * OB + ob;
                        double u = 0;
                        if (o < O)
                            for (std::size_t ky = 0; ky < 3; ++ky)
                                for (std::size_t kx = 0; kx < 3; ++kx) u += WF.G[xi][ky] * WF.G[eta][kx] * weight(o, i, ky, kx);
                        p[(((xi * 6 + eta) * blocks + b) * I + i) * OB + ob] = T(u);
                    }
}

/// How a call is split: groups (`width` tiles of one tile row), tasks (up to per_task groups:
/// their transformed inputs near 640 KiB, so they stay in L2 while every output block reads
/// them) and parts (one per thread), with the scratch each part needs.
template <class T>
struct Winograd2DPlan {
    static constexpr std::size_t W = simd::width<T>, group_columns = 4 * W;
    std::size_t in_c = 0, tile_rows = 0, group_cols = 0, groups = 0, per_task = 0, tasks = 0, parts = 0;
    std::size_t v_size = 0, m_size = 0, stage_size = 0;

    Winograd2DPlan(Extent e, std::size_t in_channels, std::size_t threads) : in_c(in_channels) {
        constexpr std::size_t NX = Conv3x3Blocking<T>::NX;
        if (e.h == 0 || e.w == 0 || in_c == 0)
            throw std::invalid_argument("prodeb: conv3x3 (Winograd 4x4): empty input (" + to_string(e) + ", " + std::to_string(in_c) +
                                        " channels)");
        tile_rows = (e.h + 3) / 4;
        group_cols = (e.w + group_columns - 1) / group_columns;
        groups = tile_rows * group_cols;
        const std::size_t budget = (std::size_t(640) << 10) / sizeof(T);
        std::size_t g = std::clamp<std::size_t>(budget / (36 * in_c * W), 1, NX);
        per_task = std::min(g, groups);
        tasks = (groups + per_task - 1) / per_task;
        parts = std::max<std::size_t>(1, std::min(threads, tasks));
        v_size = 36 * v_plane();
        m_size = 36 * m_plane();
        // The row-transform stage (36 vectors), six zero-padded input rows (edge groups) and one
        // output row (edges, accumulation).
        stage_size = 36 * W + 6 * edge_row + group_columns;
    }
    /// One zero-padded input row: columns x0 − 1 … x0 + 4·W of a group, rounded up to vectors.
    static constexpr std::size_t edge_row = group_columns + W * ((2 + W - 1) / W);
    /// Elements between two transforms' planes of V and of M: one vector more than their
    /// contents, so that the 36 planes a tile writes do not all fall into one L1 cache set.
    std::size_t v_plane() const { return in_c * per_task * W + W; }
    std::size_t m_plane() const { return Conv3x3Blocking<T>::OB * per_task * W + W; }
    std::size_t scratch_per_part() const { return v_size + m_size + stage_size; }
    std::size_t scratch_size() const { return parts * scratch_per_part(); }
};

namespace detail {

/// t = Bᵀ d for F(4, 3) (the rows of winograd_f3<4>.BT with their common terms shared:
/// 14 operations instead of 20).
template <class T>
PRODEB_ALWAYS_INLINE inline void f43_input_transform(const simd::vec<T>* d, simd::vec<T>* t) {
    using V = simd::vec<T>;
    const V four = simd::broadcast(T(4)), two = simd::broadcast(T(2)), five = simd::broadcast(T(5));
    const V d34 = d[3] + d[4], d12 = d[1] + d[2], d4m3 = d[4] - d[3], d1m2 = d[1] - d[2], d4m2 = d[4] - d[2], d1m3 = d[1] - d[3];
    t[0] = simd::fma(four, d[0], d[4] - five * d[2]);
    t[1] = d34 - four * d12;
    t[2] = simd::fma(four, d1m2, d4m3);
    t[3] = d4m2 - two * d1m3;
    t[4] = simd::fma(two, d1m3, d4m2);
    t[5] = simd::fma(four, d[1], d[5] - five * d[3]);
}

/// y = Aᵀ m + bias for F(4, 3) (winograd_f3<4>.AT with common terms shared).
template <class T>
PRODEB_ALWAYS_INLINE inline void f43_output_transform(const simd::vec<T>* m, simd::vec<T> bias, simd::vec<T>* y) {
    using V = simd::vec<T>;
    const V a = m[1] + m[2], b = m[1] - m[2], c = m[3] + m[4], d = m[3] - m[4];
    y[0] = (m[0] + bias) + (a + c);
    y[1] = simd::fma(simd::broadcast(T(2)), d, b + bias);
    y[2] = simd::fma(simd::broadcast(T(4)), c, a + bias);
    y[3] = simd::fma(simd::broadcast(T(8)), d, b + (m[5] + bias));
}

/// Step 1 for one channel of one group: rows[r] points at column x0 − 1 of input row y0 − 1 + r
/// (4·W + 2 readable elements); writes V[ξ·6 + η] at dst + (ξ·6 + η)·dst_stride.
template <class T>
inline void winograd2d_input_tile(const T* const* rows, T* stage, T* dst, std::size_t dst_stride) {
    constexpr std::size_t W = simd::width<T>;
    for (std::size_t r = 0; r < 6; ++r) {
        simd::vec<T> d[6], t[6];
        simd::load_deinterleaved4(rows[r], d);  // columns 4t − 1 … 4t + 2 of each tile
        d[4] = simd::shift_in(d[0], rows[r][4 * W]);  // 4t + 3: the next tile's first column
        d[5] = simd::shift_in(d[1], rows[r][4 * W + 1]);
        f43_input_transform<T>(d, t);
        PRODEB_UNROLL for (std::size_t e = 0; e < 6; ++e) simd::store(stage + (r * 6 + e) * W, t[e]);
    }
    for (std::size_t eta = 0; eta < 6; ++eta) {
        simd::vec<T> e[6], t[6];
        PRODEB_UNROLL for (std::size_t r = 0; r < 6; ++r) e[r] = simd::load(stage + (r * 6 + eta) * W);
        f43_input_transform<T>(e, t);
        PRODEB_UNROLL for (std::size_t xi = 0; xi < 6; ++xi) simd::store(dst + (xi * 6 + eta) * dst_stride, t[xi]);
    }
}

/// Step 3 for one output channel of one group: m + (ξ·6 + η)·m_stride holds M[ξη]; out[j] is
/// output row y0 + j at column x0 (j < rows), `cols` of its 4·W columns inside the image.
template <class T, class Act, bool Accumulate>
inline void winograd2d_output_tile(const T* m, std::size_t m_stride, T bias, T* const* out, std::size_t rows, std::size_t cols,
                                   T* row_tmp) {
    constexpr std::size_t W = simd::width<T>;
    // Along η first: Z[ξ][j'] = Σ_η Aᵀ[j'][η]·M[ξ][η], then down ξ for each output row.
    simd::vec<T> z[4][6];
    for (std::size_t xi = 0; xi < 6; ++xi) {
        simd::vec<T> d[6], y[4];
        PRODEB_UNROLL for (std::size_t eta = 0; eta < 6; ++eta) d[eta] = simd::load(m + (xi * 6 + eta) * m_stride);
        f43_output_transform<T>(d, simd::broadcast(T(0)), y);
        PRODEB_UNROLL for (std::size_t j = 0; j < 4; ++j) z[j][xi] = y[j];
    }
    simd::vec<T> y[4][4];  // y[jx][j]: column jx of the tiles' output row j
    PRODEB_UNROLL for (std::size_t jx = 0; jx < 4; ++jx) f43_output_transform<T>(z[jx], simd::broadcast(bias), y[jx]);
    [&]<std::size_t... J>(std::index_sequence<J...>) PRODEB_ALWAYS_INLINE {
        auto row = [&]<std::size_t j>() PRODEB_ALWAYS_INLINE {
            if (j >= rows) return;
            simd::vec<T> r[4];
            PRODEB_UNROLL for (std::size_t jx = 0; jx < 4; ++jx) r[jx] = Accumulate ? y[jx][j] : Act::apply(y[jx][j]);
            if (!Accumulate && cols == 4 * W) {
                simd::store_interleaved4(out[j], r);
                return;
            }
            simd::store_interleaved4(row_tmp, r);
            if constexpr (Accumulate)
                for (std::size_t x = 0; x < cols; ++x) out[j][x] += row_tmp[x];
            else
                std::memcpy(out[j], row_tmp, cols * sizeof(T));
        };
        (row.template operator()<J>(), ...);
    }(std::make_index_sequence<4>{});
}

template <class T, class Act, bool Accumulate>
void conv3x3_winograd2d_run(Planes<const T> in, Planes<T> out, const T* packed, const T* bias, const Winograd2DPlan<T>& plan,
                            T* scratch) {
    constexpr std::size_t W = simd::width<T>, OB = Conv3x3Blocking<T>::OB, GC = Winograd2DPlan<T>::group_columns;
    constexpr std::size_t edge_row = Winograd2DPlan<T>::edge_row, pad = Layout<std::remove_const_t<T>>::pad;
    const std::size_t H = in.extent.h, Wd = in.extent.w, in_c = in.channels;
    const std::size_t blocks = (out.channels + OB - 1) / OB;
    const std::size_t G = plan.per_task, gw = G * W;  // one V or M row: the task's groups
    // Columns a row can be read at without leaving it: the left halo, the interior rounded up to
    // whole vectors and the right halo (all zero past the image).
    const std::ptrdiff_t readable_end = static_cast<std::ptrdiff_t>((Wd + pad - 1) / pad * pad + pad);
    // Group g's first output row and column.
    const auto origin = [&](std::size_t g) { return std::pair<std::size_t, std::size_t>{4 * (g / plan.group_cols), GC * (g % plan.group_cols)}; };
    parallel_for(plan.parts, [&](std::size_t part_begin, std::size_t part_end) {
        for (std::size_t part = part_begin; part < part_end; ++part) {
            T* V = scratch + part * plan.scratch_per_part();
            T* Mb = V + plan.v_size;
            T* stage = Mb + plan.m_size;
            T* edge = stage + 36 * W;
            T* row_tmp = edge + 6 * edge_row;
            const std::size_t t_begin = plan.tasks * part / plan.parts, t_end = plan.tasks * (part + 1) / plan.parts;
            // The input rows and columns a task's tiles read.
            const auto prefetch_task = [&](Planes<const T> p, std::size_t task) {
                const std::size_t g0 = task * G, g1 = std::min(plan.groups, g0 + G) - 1;
                const std::size_t tr_first = g0 / plan.group_cols, tr_last = g1 / plan.group_cols;
                const std::size_t x_first = tr_first == tr_last ? GC * (g0 % plan.group_cols) : 0;
                const std::size_t x_end = std::min(Wd, tr_first == tr_last ? GC * (g1 % plan.group_cols + 1) : GC * plan.group_cols);
                prefetch_rows(p, static_cast<std::ptrdiff_t>(4 * tr_first) - 1, static_cast<std::ptrdiff_t>(4 * tr_last + 5),
                              static_cast<std::ptrdiff_t>(x_first) - 1, x_end - x_first + 2);
            };
            for (std::size_t task = t_begin; task < t_end; ++task) {
                const std::size_t g0 = task * G, count = std::min(G, plan.groups - g0);
                // 1. transformed input tiles, V[ξη][c][g]: channel by channel, so that each
                // channel's rows are read in runs (the groups of a task are consecutive along
                // the rows). The input rows come from memory, not the caches (the maps of a
                // network are larger than L2): each channel of the next task is prefetched
                // while the same channel of this one transforms, a task ahead (the first task of a
                // part prefetches its own next channel).
                for (std::size_t c = 0; c < in_c; ++c) {
                    if (task == t_begin && c + 1 < in_c) prefetch_task(in.slice(c + 1, 1), task);
                    if (task + 1 < t_end) prefetch_task(in.slice(c, 1), task + 1);
                    for (std::size_t g = 0; g < count; ++g) {
                        const auto [y0, x0] = origin(g0 + g);
                        const std::ptrdiff_t first = static_cast<std::ptrdiff_t>(x0) - 1;
                        const bool at_edge = first + static_cast<std::ptrdiff_t>(GC + 2) > readable_end;
                        const T* rows[6];
                        for (std::size_t r = 0; r < 6; ++r) {
                            const std::ptrdiff_t yy = static_cast<std::ptrdiff_t>(y0 + r) - 1;
                            rows[r] = in.row(c, std::min(yy, static_cast<std::ptrdiff_t>(H))) + first;
                            if (at_edge) {
                                T* e = edge + r * edge_row;
                                const std::size_t n = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, readable_end - first));
                                std::memcpy(e, rows[r], std::min(n, edge_row) * sizeof(T));
                                if (n < edge_row) std::memset(e + n, 0, (edge_row - n) * sizeof(T));
                                rows[r] = e;
                            }
                        }
                        winograd2d_input_tile<T>(rows, stage, V + c * gw + g * W, plan.v_plane());
                    }
                }
                for (std::size_t b = 0; b < blocks; ++b) {
                    const std::size_t oc0 = b * OB, noc = std::min(OB, out.channels - oc0);
                    // 2. M[ξη] for this block of output channels: one product per transform.
                    for (std::size_t k = 0; k < 36; ++k)
                        taps_dispatch_oc<T, 1, act::Identity, false, 1>(noc, std::make_index_sequence<OB>{}, V + k * plan.v_plane(), gw, 0, in_c,
                                                                        packed + (k * blocks + b) * in_c * OB, nullptr, Mb + k * plan.m_plane(), gw,
                                                                        count);
                    // 3. output tiles.
                    for (std::size_t o = 0; o < noc; ++o)
                        for (std::size_t g = 0; g < count; ++g) {
                            const auto [y0, x0] = origin(g0 + g);
                            const std::size_t rows_here = std::min<std::size_t>(4, H - y0), cols = std::min(GC, Wd - x0);
                            T* dst[4];
                            for (std::size_t j = 0; j < rows_here; ++j) dst[j] = out.row(oc0 + o, static_cast<std::ptrdiff_t>(y0 + j)) + x0;
                            winograd2d_output_tile<T, Act, Accumulate>(Mb + o * gw + g * W, plan.m_plane(), bias ? bias[oc0 + o] : T(0), dst,
                                                                       rows_here, cols, row_tmp);
                        }
                }
            }
        }
    });
}

}  // namespace detail

/// out = Act(conv3x3(in) + bias) (or out += conv3x3(in) + bias with `accumulate`, Act must then be
/// Identity) with F(4×4, 3×3). `packed` comes from pack_conv3x3_winograd2d<T> for
/// (out.channels, in.channels); `scratch` holds plan.scratch_size() elements for
/// plan = Winograd2DPlan<T>(in.extent, in.channels, threads) with the same thread count.
template <class T, class Act = act::Identity>
void conv3x3_winograd2d_forward(Planes<const T> in, Planes<T> out, const T* packed, const T* bias, const Winograd2DPlan<T>& plan,
                                T* scratch, bool accumulate = false) {
    if (!(in.extent == out.extent)) throw std::invalid_argument("prodeb: conv3x3 (Winograd 4x4): input and output extents differ");
    if (plan.in_c != in.channels || plan.tile_rows != (in.extent.h + 3) / 4 ||
        plan.group_cols != (in.extent.w + plan.group_columns - 1) / plan.group_columns)
        throw std::invalid_argument("prodeb: conv3x3 (Winograd 4x4): the plan was made for another shape");
    if (accumulate) {
        if constexpr (std::is_same_v<Act, act::Identity>) detail::conv3x3_winograd2d_run<T, Act, true>(in, out, packed, bias, plan, scratch);
        else throw std::invalid_argument("prodeb: conv3x3 (Winograd 4x4): accumulation needs the identity activation");
    } else {
        detail::conv3x3_winograd2d_run<T, Act, false>(in, out, packed, bias, plan, scratch);
    }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
