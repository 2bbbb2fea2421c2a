// SPDX-License-Identifier: MIT
// prodeb — 2×2 transposed convolution, stride 2 (each input pixel paints a 2×2 output block).
//
// Forward: for each output channel pair and sub-row dy, accumulate the two sub-columns
// (dx = 0, 1) as vectors over input pixels, then interleave them into the output row.
// Backward: the output gradient is split into its four (dy, dx) phases at input resolution;
// the input gradient is then a 1×1 convolution over 4·Out phase planes, and the weight
// gradient a set of dot products — both vectorised along rows, reduced in a fixed order.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/planes.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cstring>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

namespace detail {

// One register block of the forward: NO output channels × both sub-columns × N row vectors of
// output sub-row dy, summed over the input channels in order (each input vector loaded once for
// all NO channels: 2·NO FMAs per load).
template <class T, class Act, std::size_t NO, std::size_t N>
inline void upconv2_block(Planes<const T> in, Planes<T> out, const T* w, const T* bias, std::size_t y, std::size_t o0, std::size_t dy,
                          std::size_t v0) {
    using V = simd::vec<T>;
    constexpr std::size_t W = simd::width<T>;
    const std::size_t I = in.channels, O = out.channels;
    V a0[NO][N], a1[NO][N];
    PRODEB_UNROLL for (std::size_t k = 0; k < NO; ++k) {
        const V b = simd::broadcast(bias ? bias[o0 + k] : T(0));
        PRODEB_UNROLL for (std::size_t j = 0; j < N; ++j) a0[k][j] = a1[k][j] = b;
    }
    for (std::size_t i = 0; i < I; ++i) {
        const T* ir = in.row(i, static_cast<std::ptrdiff_t>(y)) + v0 * W;
        V xv[N];
        PRODEB_UNROLL for (std::size_t j = 0; j < N; ++j) xv[j] = simd::load(ir + j * W);
        const T* wi = w + ((i * O + o0) * 2 + dy) * 2;
        PRODEB_UNROLL for (std::size_t k = 0; k < NO; ++k) {
            const V w0 = simd::broadcast(wi[k * 4 + 0]), w1 = simd::broadcast(wi[k * 4 + 1]);
            PRODEB_UNROLL for (std::size_t j = 0; j < N; ++j) {
                a0[k][j] = simd::fma(w0, xv[j], a0[k][j]);
                a1[k][j] = simd::fma(w1, xv[j], a1[k][j]);
            }
        }
    }
    PRODEB_UNROLL for (std::size_t k = 0; k < NO; ++k) {
        T* orow = out.row(o0 + k, static_cast<std::ptrdiff_t>(2 * y + dy));
        PRODEB_UNROLL for (std::size_t j = 0; j < N; ++j)
            simd::store_interleaved(orow + 2 * (v0 + j) * W, Act::apply(a0[k][j]), Act::apply(a1[k][j]));
    }
}

template <class T, class Act, std::size_t NO>
inline void upconv2_rows(Planes<const T> in, Planes<T> out, const T* w, const T* bias, std::size_t y, std::size_t o0) {
    constexpr std::size_t W = simd::width<T>, NX = 2;
    const std::size_t vectors = (in.extent.w + W - 1) / W;
    for (std::size_t dy = 0; dy < 2; ++dy) {
        std::size_t v0 = 0;
        for (; v0 + NX <= vectors; v0 += NX) upconv2_block<T, Act, NO, NX>(in, out, w, bias, y, o0, dy, v0);
        static_assert(NX == 2, "extend the tail below");
        if (v0 < vectors) upconv2_block<T, Act, NO, 1>(in, out, w, bias, y, o0, dy, v0);
        const std::size_t spill = 2 * vectors * W - 2 * in.extent.w;
        if (spill)
            for (std::size_t k = 0; k < NO; ++k)
                std::memset(out.row(o0 + k, static_cast<std::ptrdiff_t>(2 * y + dy)) + 2 * in.extent.w, 0, spill * sizeof(T));
    }
}

}  // namespace detail

/// w in PyTorch ConvTranspose2d layout [in][out][2][2]. One task: an input row × a block of OB
/// output channels (each input vector feeds 2·OB FMAs); every output element sums over the input
/// channels in order, so results do not depend on the blocking or the thread split.
template <class T, class Act = act::Identity>
void upconv2_forward(Planes<const T> in, Planes<T> out, const T* w, const T* bias) {
    constexpr std::size_t OB = simd::registers >= 32 ? 6 : 2;  // 2·OB·2 accumulators
    const std::size_t H = in.extent.h, O = out.channels;
    const std::size_t blocks = (O + OB - 1) / OB;
    parallel_for(H * blocks, [&](std::size_t begin, std::size_t end) {
        for (std::size_t t = begin; t < end; ++t) {
            const std::size_t y = t / blocks, o0 = (t % blocks) * OB, no = std::min(OB, O - o0);
            [&]<std::size_t... K>(std::index_sequence<K...>) {
                ((no == K + 1 ? detail::upconv2_rows<T, Act, K + 1>(in, out, w, bias, y, o0) : void()), ...);
            }(std::make_index_sequence<OB>{});
        }
    });
}

/// Splits g (extent 2H×2W, C channels) into phases (extent H×W, 4·C channels):
/// phase plane 4·c + 2·dy + dx holds g[c](2y+dy, 2x+dx).
template <class T>
void split_phases(Planes<const T> g, Planes<T> phases) {
    const std::size_t H = phases.extent.h, Wd = phases.extent.w;
    parallel_for(g.channels * H, [&](std::size_t b, std::size_t e) {
        for (std::size_t t = b; t < e; ++t) {
            const std::size_t c = t / H, y = t % H;
            for (std::size_t dy = 0; dy < 2; ++dy) {
                const T* gr = g.row(c, static_cast<std::ptrdiff_t>(2 * y + dy));
                T* p0 = phases.row(4 * c + 2 * dy, static_cast<std::ptrdiff_t>(y));
                T* p1 = phases.row(4 * c + 2 * dy + 1, static_cast<std::ptrdiff_t>(y));
                for (std::size_t x = 0; x < Wd; ++x) { p0[x] = gr[2 * x]; p1[x] = gr[2 * x + 1]; }
            }
        }
    });
}

/// dx[i] = Σ_{o,dy,dx} w[i][o][dy][dx] · phase[4o+2dy+dx]   (overwrites dx, or adds into it
/// with `accumulate`). A register block is NI input channels × NV row vectors: independent
/// FMA chains, each phase row loaded once per block. Every element sums over p in order,
/// whatever the blocking or the thread split.
template <class T>
void upconv2_input_grad(Planes<const T> phases, Planes<T> dx, const T* w, bool accumulate = false) {
    using V = simd::vec<T>;
    constexpr std::size_t W = simd::width<T>;
    constexpr std::size_t NX = simd::registers >= 32 ? 4 : 2, IB = simd::registers >= 32 ? 3 : 2;
    const std::size_t H = dx.extent.h, Wd = dx.extent.w, I = dx.channels, P = phases.channels;
    const std::size_t vectors = (Wd + W - 1) / W;
    const std::size_t iblocks = (I + IB - 1) / IB;
    parallel_for(H * iblocks, [&](std::size_t b, std::size_t e) {
        for (std::size_t t = b; t < e; ++t) {
            const std::size_t y = t / iblocks, i0 = (t % iblocks) * IB, ni = std::min(IB, I - i0);
            auto block = [&]<std::size_t NI, std::size_t NV>(std::size_t v0) {
                V acc[NI][NV];
                PRODEB_UNROLL for (std::size_t k = 0; k < NI; ++k)
                    PRODEB_UNROLL for (std::size_t j = 0; j < NV; ++j)
                        acc[k][j] = accumulate ? simd::load(dx.row(i0 + k, static_cast<std::ptrdiff_t>(y)) + (v0 + j) * W) : simd::broadcast(T(0));
                for (std::size_t p = 0; p < P; ++p) {
                    const T* pr = phases.row(p, static_cast<std::ptrdiff_t>(y)) + v0 * W;
                    V ph[NV];
                    PRODEB_UNROLL for (std::size_t j = 0; j < NV; ++j) ph[j] = simd::load(pr + j * W);
                    PRODEB_UNROLL for (std::size_t k = 0; k < NI; ++k) {
                        const V wv = simd::broadcast(w[(i0 + k) * P + p]);
                        PRODEB_UNROLL for (std::size_t j = 0; j < NV; ++j) acc[k][j] = simd::fma(wv, ph[j], acc[k][j]);
                    }
                }
                PRODEB_UNROLL for (std::size_t k = 0; k < NI; ++k)
                    PRODEB_UNROLL for (std::size_t j = 0; j < NV; ++j) simd::store(dx.row(i0 + k, static_cast<std::ptrdiff_t>(y)) + (v0 + j) * W, acc[k][j]);
            };
            auto row = [&]<std::size_t NI>() {
                std::size_t v = 0;
                for (; v + NX <= vectors; v += NX) block.template operator()<NI, NX>(v);
                for (; v < vectors; ++v) block.template operator()<NI, 1>(v);
            };
            [&]<std::size_t... K>(std::index_sequence<K...>) { ((ni == K + 1 ? row.template operator()<K + 1>() : void()), ...); }(
                std::make_index_sequence<IB>{});
            const std::size_t spill = vectors * W - Wd;
            if (spill)
                for (std::size_t k = 0; k < ni; ++k) std::memset(dx.row(i0 + k, static_cast<std::ptrdiff_t>(y)) + Wd, 0, spill * sizeof(T));
        }
    });
}

/// gw[i][o][dy][dx] += Σ in[i]·phase[4o+2dy+dx];  gb[o] += Σ over the four phases of o.
/// A task is one input channel × the four phases of one output: four FMA chains sharing each
/// input load, each summed in a fixed order (rows, then vectors), whatever the thread split.
template <class T>
void upconv2_weight_grad(Planes<const T> in, Planes<const T> phases, T* gw, T* gb) {
    using V = simd::vec<T>;
    constexpr std::size_t W = simd::width<T>;
    const std::size_t H = in.extent.h, Wd = in.extent.w, I = in.channels, P = phases.channels;
    const std::size_t vectors = (Wd + W - 1) / W;
    const std::size_t O = P / 4;
    parallel_for(I * O, [&](std::size_t b, std::size_t e) {
        for (std::size_t t = b; t < e; ++t) {
            const std::size_t i = t / O, p0 = 4 * (t % O);
            V acc[4];
            PRODEB_UNROLL for (std::size_t q = 0; q < 4; ++q) acc[q] = simd::broadcast(T(0));
            for (std::size_t y = 0; y < H; ++y) {
                const T* ir = in.row(i, static_cast<std::ptrdiff_t>(y));
                const T* pr[4];
                PRODEB_UNROLL for (std::size_t q = 0; q < 4; ++q) pr[q] = phases.row(p0 + q, static_cast<std::ptrdiff_t>(y));
                for (std::size_t v = 0; v < vectors; ++v) {
                    const V xv = simd::load(ir + v * W);
                    PRODEB_UNROLL for (std::size_t q = 0; q < 4; ++q) acc[q] = simd::fma(xv, simd::load(pr[q] + v * W), acc[q]);
                }
            }
            PRODEB_UNROLL for (std::size_t q = 0; q < 4; ++q) gw[i * P + p0 + q] += simd::hsum(acc[q]);
        }
    });
    if (gb) {
        for (std::size_t o = 0; o < P / 4; ++o) {
            T s = T(0);
            for (std::size_t q = 0; q < 4; ++q) {
                V acc = simd::broadcast(T(0));
                for (std::size_t y = 0; y < H; ++y) {
                    const T* pr = phases.row(4 * o + q, static_cast<std::ptrdiff_t>(y));
                    for (std::size_t v = 0; v < vectors; ++v) acc = acc + simd::load(pr + v * W);
                }
                s += simd::hsum(acc);
            }
            gb[o] += s;
        }
    }
}

/// Reference forward (scalar, explicit indices).
template <class T, class Act = act::Identity>
void upconv2_forward_reference(Planes<const T> in, Planes<T> out, const T* w, const T* bias) {
    const std::size_t H = in.extent.h, Wd = in.extent.w, I = in.channels, O = out.channels;
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t y = 0; y < 2 * H; ++y)
            for (std::size_t x = 0; x < 2 * Wd; ++x) {
                T s = bias ? bias[o] : T(0);
                for (std::size_t i = 0; i < I; ++i)
                    s += in.row(i, static_cast<std::ptrdiff_t>(y / 2))[x / 2] * w[((i * O + o) * 2 + y % 2) * 2 + x % 2];
                out.row(o, static_cast<std::ptrdiff_t>(y))[x] = Act::apply_scalar(s);
            }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
