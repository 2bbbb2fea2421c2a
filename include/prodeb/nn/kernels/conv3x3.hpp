// SPDX-License-Identifier: MIT
// prodeb — direct 3×3 convolution kernels (stride 1, zero padding 1), no im2col.
//
// Forward: vectorised along rows; each task computes OB output channels × NX vectors of one
// output row in registers (OB·NX accumulators), streaming the 9·Cin taps: per tap NX input
// loads and OB weight broadcasts feed OB·NX FMAs. The zero halo of the layout supplies the
// padding, so there are no bounds checks; stores spill into the right halo, which is
// re-zeroed. Each output element is computed by the same instruction sequence whatever
// the thread split, so results do not depend on the thread count.
// Weight gradient: per (output-channel group, input channel) task, 9 taps × DOB output
// channels of vector accumulators over all rows, summed in a fixed order (deterministic).
// The input gradient is the forward kernel run with transposed, flipped weights.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/planes.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

/// Register blocking for the forward kernel: output channels × row vectors.
template <class T>
struct Conv3x3Blocking {
    static constexpr int OB = simd::registers >= 32 ? 6 : 4;
    static constexpr int NX = simd::registers >= 32 ? 4 : 2;
    static constexpr int DOB = simd::registers >= 32 ? 3 : 1;  // weight-gradient block
};

/// Packs weights w[o][i][ky][kx] (PyTorch OIHW) into blocks of OB output channels:
/// packed[blk][i][tap][OB], zero-filled where the last block is partial. With
/// `transpose_flip`, packs the weights of the adjoint convolution instead (input and output
/// channels swapped, taps rotated by 180°) — used for the input gradient.
template <class T>
constexpr std::size_t packed_conv3x3_size(std::size_t out_c, std::size_t in_c, bool transpose_flip) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    return (O + OB - 1) / OB * I * 9 * OB;
}

/// Writes packed_conv3x3_size(out_c, in_c, transpose_flip) elements to p.
template <class T>
void pack_conv3x3(const T* w, std::size_t out_c, std::size_t in_c, bool transpose_flip, T* p) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    const std::size_t O = transpose_flip ? in_c : out_c, I = transpose_flip ? out_c : in_c;
    const std::size_t blocks = (O + OB - 1) / OB;
    for (std::size_t b = 0; b < blocks; ++b)
        for (std::size_t i = 0; i < I; ++i)
            for (std::size_t t = 0; t < 9; ++t)
                for (std::size_t ob = 0; ob < OB; ++ob) {
                    const std::size_t o = b * OB + ob;
                    T v = T(0);
                    if (o < O) v = transpose_flip ? w[(i * in_c + o) * 9 + (8 - t)] : w[(o * in_c + i) * 9 + t];
                    p[((b * I + i) * 9 + t) * OB + ob] = v;
                }
}

namespace detail {

// One register block: NOC output channels × NX row vectors, KY rows × KX columns of taps per
// input channel (3 × 3: the 3×3 convolution; 1 × 3: the row convolution of Winograd F(m×1),
// kernels/conv3x3_winograd.hpp; 1 × 1: the per-element products of F(4×4),
// kernels/conv3x3_winograd2d.hpp).
template <class T, int KY, int NOC, int NX, class Act, bool Accumulate, int KX = 3>
inline void taps_block(const T* in_base, std::size_t in_plane, std::size_t in_stride, std::size_t in_c, const T* wblk,
                          const T* bias, T* out_base, std::size_t out_plane) {
    using V = simd::vec<T>;
    constexpr std::size_t W = simd::width<T>;
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    V acc[NOC][NX];
    PRODEB_UNROLL for (int o = 0; o < NOC; ++o) {
        const V b = simd::broadcast(bias ? bias[o] : T(0));
        PRODEB_UNROLL for (int j = 0; j < NX; ++j)
            if constexpr (Accumulate) acc[o][j] = simd::load(out_base + static_cast<std::size_t>(o) * out_plane + static_cast<std::size_t>(j) * W) + b;
            else acc[o][j] = b;
    }
    const T* wp = wblk;
    for (std::size_t ic = 0; ic < in_c; ++ic) {
        const T* p = in_base + ic * in_plane;
        PRODEB_UNROLL for (int ky = 0; ky < KY; ++ky) {
            PRODEB_UNROLL for (int kx = 0; kx < KX; ++kx) {
                const T* q = p + static_cast<std::size_t>(ky) * in_stride + static_cast<std::size_t>(kx);
                V v[NX];
                PRODEB_UNROLL for (int j = 0; j < NX; ++j) v[j] = simd::load(q + static_cast<std::size_t>(j) * W);
                PRODEB_UNROLL for (int o = 0; o < NOC; ++o) {
                    const V wv = simd::broadcast(wp[o]);
                    PRODEB_UNROLL for (int j = 0; j < NX; ++j) acc[o][j] = simd::fma(wv, v[j], acc[o][j]);
                }
                wp += OB;
            }
        }
    }
    PRODEB_UNROLL for (int o = 0; o < NOC; ++o)
        PRODEB_UNROLL for (int j = 0; j < NX; ++j)
            simd::store(out_base + static_cast<std::size_t>(o) * out_plane + static_cast<std::size_t>(j) * W, Act::apply(acc[o][j]));
}

template <class T, int KY, int NOC, class Act, bool Accumulate, int KX = 3>
inline void taps_row_block(const T* in_base, std::size_t in_plane, std::size_t in_stride, std::size_t in_c, const T* wblk,
                              const T* bias, T* out_base, std::size_t out_plane, std::size_t vectors) {
    constexpr std::size_t W = simd::width<T>;
    constexpr int NX = Conv3x3Blocking<T>::NX;
    std::size_t v = 0;
    for (; v + NX <= vectors; v += NX)
        taps_block<T, KY, NOC, NX, Act, Accumulate, KX>(in_base + v * W, in_plane, in_stride, in_c, wblk, bias, out_base + v * W, out_plane);
    const std::size_t rest = vectors - v;
    if (rest == 0) return;
    // Remainder: dispatch on the number of vectors left (compile-time register blocks).
    auto tail = [&]<int N>() {
        taps_block<T, KY, NOC, N, Act, Accumulate, KX>(in_base + v * W, in_plane, in_stride, in_c, wblk, bias, out_base + v * W, out_plane);
    };
    if constexpr (NX > 1) {
        if (rest == 1) tail.template operator()<1>();
        if constexpr (NX > 2) {
            if (rest == 2) tail.template operator()<2>();
            if constexpr (NX > 3) {
                if (rest == 3) tail.template operator()<3>();
                static_assert(NX <= 4, "extend the remainder dispatch");
            }
        }
    }
}

template <class T, int KY, class Act, bool Accumulate, int KX = 3, std::size_t... N>
inline void taps_dispatch_oc(std::size_t noc, std::index_sequence<N...>, const T* in_base, std::size_t in_plane,
                                std::size_t in_stride, std::size_t in_c, const T* wblk, const T* bias, T* out_base,
                                std::size_t out_plane, std::size_t vectors) {
    ((noc == N + 1 ? taps_row_block<T, KY, int(N + 1), Act, Accumulate, KX>(in_base, in_plane, in_stride, in_c, wblk, bias, out_base, out_plane,
                                                                       vectors)
                   : void()),
     ...);
}

}  // namespace detail

/// out = Act(conv3x3(in; packed) + bias). `in` and `out` share one extent; `bias` may be null
/// (zero). `packed` comes from pack_conv3x3 for (out.channels, in.channels). With
/// `accumulate` (Act must be Identity), out += conv3x3(in) + bias instead.
template <class T, class Act = act::Identity>
void conv3x3_forward(Planes<const T> in, Planes<T> out, const T* packed, const T* bias, bool accumulate = false) {
    constexpr std::size_t OB = Conv3x3Blocking<T>::OB;
    constexpr std::size_t W = simd::width<T>;
    if (!(in.extent == out.extent)) throw std::invalid_argument("prodeb: conv3x3: input and output extents differ");
    const std::size_t H = in.extent.h, Wd = in.extent.w;
    const std::size_t vectors = (Wd + W - 1) / W;
    const std::size_t blocks = (out.channels + OB - 1) / OB;
    const std::size_t in_c = in.channels;
    parallel_for(H * blocks, [&](std::size_t begin, std::size_t end) {
        for (std::size_t t = begin; t < end; ++t) {
            const std::size_t y = t / blocks, b = t % blocks;
            const std::size_t oc0 = b * OB;
            const std::size_t noc = std::min(OB, out.channels - oc0);
            // Row y-1, column -1 of input channel 0: the top-left tap of output (y, 0).
            const T* in_base = in.row(0, static_cast<std::ptrdiff_t>(y) - 1) - 1;
            T* out_base = out.row(oc0, static_cast<std::ptrdiff_t>(y));
            const T* wblk = packed + b * in_c * 9 * OB;
            const T* bb = bias ? bias + oc0 : nullptr;
            // Accumulation is a compile-time variant: the plain forward keeps its exact code.
            if (accumulate)
                detail::taps_dispatch_oc<T, 3, Act, true>(noc, std::make_index_sequence<OB>{}, in_base, in.plane, in.stride, in_c, wblk, bb,
                                                          out_base, out.plane, vectors);
            else
                detail::taps_dispatch_oc<T, 3, Act, false>(noc, std::make_index_sequence<OB>{}, in_base, in.plane, in.stride, in_c, wblk, bb,
                                                           out_base, out.plane, vectors);
            const std::size_t spill = vectors * W - Wd;
            if (spill)
                for (std::size_t o = 0; o < noc; ++o) std::memset(out_base + o * out.plane + Wd, 0, spill * sizeof(T));
        }
    });
}

/// dW[o][i][ky][kx] += Σ dz[o](y,x)·in[i](y+ky−1, x+kx−1) and db[o] += Σ dz[o] (db may be null).
/// Requires zero halos (and zero row tails) in both inputs.
template <class T>
void conv3x3_weight_grad(Planes<const T> in, Planes<const T> dz, T* dw, T* db) {
    using V = simd::vec<T>;
    constexpr std::size_t W = simd::width<T>;
    constexpr std::size_t DOB = Conv3x3Blocking<T>::DOB;
    const std::size_t H = in.extent.h, Wd = in.extent.w;
    const std::size_t vectors = (Wd + W - 1) / W;
    const std::size_t I = in.channels, O = dz.channels;
    const std::size_t groups = (O + DOB - 1) / DOB;
    parallel_for(groups * I, [&](std::size_t begin, std::size_t end) {
        for (std::size_t t = begin; t < end; ++t) {
            const std::size_t g = t / I, i = t % I;
            const std::size_t o0 = g * DOB, no = std::min(DOB, O - o0);
            V acc[DOB][9];
            PRODEB_UNROLL for (std::size_t o = 0; o < DOB; ++o)
                PRODEB_UNROLL for (int k = 0; k < 9; ++k) acc[o][k] = simd::broadcast(T(0));
            for (std::size_t y = 0; y < H; ++y) {
                const T* ip = in.row(i, static_cast<std::ptrdiff_t>(y) - 1) - 1;
                const T* dp[DOB];
                PRODEB_UNROLL for (std::size_t o = 0; o < DOB; ++o) dp[o] = dz.row(o0 + std::min(o, no - 1), static_cast<std::ptrdiff_t>(y));
                for (std::size_t v = 0; v < vectors; ++v) {
                    V d[DOB];
                    PRODEB_UNROLL for (std::size_t o = 0; o < DOB; ++o) d[o] = simd::load(dp[o] + v * W);
                    PRODEB_UNROLL for (int ky = 0; ky < 3; ++ky)
                        PRODEB_UNROLL for (int kx = 0; kx < 3; ++kx) {
                            const V xv = simd::load(ip + static_cast<std::size_t>(ky) * in.stride + static_cast<std::size_t>(kx) + v * W);
                            PRODEB_UNROLL for (std::size_t o = 0; o < DOB; ++o) acc[o][ky * 3 + kx] = simd::fma(d[o], xv, acc[o][ky * 3 + kx]);
                        }
                }
            }
            for (std::size_t o = 0; o < no; ++o)
                for (int k = 0; k < 9; ++k) dw[((o0 + o) * I + i) * 9 + static_cast<std::size_t>(k)] += simd::hsum(acc[o][k]);
        }
    });
    if (db) {
        parallel_for(O, [&](std::size_t begin, std::size_t end) {
            for (std::size_t o = begin; o < end; ++o) {
                V acc = simd::broadcast(T(0));
                for (std::size_t y = 0; y < H; ++y) {
                    const T* dp = dz.row(o, static_cast<std::ptrdiff_t>(y));
                    for (std::size_t v = 0; v < vectors; ++v) acc = acc + simd::load(dp + v * W);
                }
                db[o] += simd::hsum(acc);
            }
        });
    }
}

// ---- plain reference implementations (for tests) ------------------------------------------

/// Reference forward with explicit bounds checks, w in OIHW layout.
template <class T, class Act = act::Identity>
void conv3x3_forward_reference(Planes<const T> in, Planes<T> out, const T* w, const T* bias) {
    const std::ptrdiff_t H = static_cast<std::ptrdiff_t>(in.extent.h), Wd = static_cast<std::ptrdiff_t>(in.extent.w);
    for (std::size_t o = 0; o < out.channels; ++o)
        for (std::ptrdiff_t y = 0; y < H; ++y)
            for (std::ptrdiff_t x = 0; x < Wd; ++x) {
                T s = bias ? bias[o] : T(0);
                for (std::size_t i = 0; i < in.channels; ++i)
                    for (std::ptrdiff_t ky = 0; ky < 3; ++ky)
                        for (std::ptrdiff_t kx = 0; kx < 3; ++kx) {
                            const std::ptrdiff_t yy = y + ky - 1, xx = x + kx - 1;
                            if (yy < 0 || xx < 0 || yy >= H || xx >= Wd) continue;
                            s += w[((o * in.channels + i) * 3 + static_cast<std::size_t>(ky)) * 3 + static_cast<std::size_t>(kx)] *
                                 in.row(i, yy)[xx];
                        }
                out.row(o, y)[x] = Act::apply_scalar(s);
            }
}

/// Reference weight/bias gradient (overwrites dw, db).
template <class T>
void conv3x3_weight_grad_reference(Planes<const T> in, Planes<const T> dz, T* dw, T* db) {
    const std::ptrdiff_t H = static_cast<std::ptrdiff_t>(in.extent.h), Wd = static_cast<std::ptrdiff_t>(in.extent.w);
    for (std::size_t o = 0; o < dz.channels; ++o) {
        if (db) {
            T s = 0;
            for (std::ptrdiff_t y = 0; y < H; ++y)
                for (std::ptrdiff_t x = 0; x < Wd; ++x) s += dz.row(o, y)[x];
            db[o] = s;
        }
        for (std::size_t i = 0; i < in.channels; ++i)
            for (std::ptrdiff_t ky = 0; ky < 3; ++ky)
                for (std::ptrdiff_t kx = 0; kx < 3; ++kx) {
                    T s = 0;
                    for (std::ptrdiff_t y = 0; y < H; ++y)
                        for (std::ptrdiff_t x = 0; x < Wd; ++x) {
                            const std::ptrdiff_t yy = y + ky - 1, xx = x + kx - 1;
                            if (yy < 0 || xx < 0 || yy >= H || xx >= Wd) continue;
                            s += dz.row(o, y)[x] * in.row(i, yy)[xx];
                        }
                    dw[((o * in.channels + i) * 3 + static_cast<std::size_t>(ky)) * 3 + static_cast<std::size_t>(kx)] = s;
                }
    }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
