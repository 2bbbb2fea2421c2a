// SPDX-License-Identifier: MIT
// prodeb — int8 3×3 convolution (stride 1, zero padding 1): u8 activations × s8 weights with
// int32 accumulation (AVX-512 VNNI `vpdpbusd`: 64 multiply-adds per instruction, four times an
// fp32 FMA's), dequantised, bias and activation fused, fp32 out.
//
// Quantisation (docs/design.md §2, "Reduced precision"):
//   activations  x[c] ≈ s[c] · q, q = clamp(round(x / s[c]), 0, 255) u8, s[c] = max(x[c]) / 255: one
//                scale per input channel and call (channels' ranges differ widely); only non-negative
//                inputs qualify (ReLU outputs, their pools and concatenations: every ProDebNet layer
//                but the first), so no zero point and no compensation term;
//   weights      the activation scale folded in, w'[o][c] = w[o][c] · s[c], then w' ≈ s_w[o] · k,
//                k = clamp(round(w' / s_w[o]), −127, 127) s8, s_w[o] = max|w'[o]| / 127 per output
//                channel: packed per call (O·I·9 values, small beside the convolution);
//   output       y = Act(s_w[o] · Σ q·k + b[o]) with Σ q·k exact in int32 (|Σ| ≤ 9·In·255·127,
//                below 2^31 for In ≤ 7 000).
// Layout of the quantised input: channel quads (channels 4j … 4j+3, missing ones zero) interleaved
// per pixel, so that one 32-bit lane holds the four bytes vpdpbusd multiplies with one broadcast
// 32-bit word of four weights; each quad plane has a zero halo (a row above and below, 16 pixels
// left, at least 16 right), the convolution's zero padding, as in the fp32 layout (tensor.hpp).
// Register blocking as the fp32 direct kernel: OB output channels × NX vectors of 16 pixels.
// Every output is computed by the same instructions whatever the thread split: results do not
// depend on the thread count, and equal the scalar reference below bit for bit.
//
// The kernels are compiled with a target attribute and chosen at run time (int8_supported()), so a
// baseline x86-64 build uses them on a CPU that has VNNI; elsewhere (aarch64, other CPUs, the
// scalar build) the layer runs in fp32.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/kernels/planes.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <type_traits>
#include <vector>

#if (defined(__x86_64__) || defined(_M_X64)) && defined(__GNUC__) && !defined(PRODEB_FORCE_SCALAR)
#define PRODEB_INT8_X86 1
#include <immintrin.h>
#define PRODEB_TARGET_VNNI __attribute__((target("avx512f,avx512bw,avx512vnni")))
#else
#define PRODEB_INT8_X86 0
#endif

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

/// Whether this CPU runs the int8 kernels (x86-64 with AVX-512 F, BW and VNNI), asked of the CPU.
inline bool int8_supported() {
#if PRODEB_INT8_X86
    static const bool s = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vnni");
    return s;
#else
    return false;
#endif
}

/// Register blocking of the int8 kernel (32 vector registers: 24 accumulators).
struct Int8Blocking {
    static constexpr std::size_t OB = 6;
    static constexpr std::size_t NX = 4;
};

/// Quantised activations: u8, channel quads interleaved per pixel, zero halo.
struct QuantisedPlanes {
    static constexpr std::size_t pad = 16;  // pixels left of the interior (64 bytes)
    std::uint8_t* base = nullptr;
    std::size_t quads = 0;
    std::size_t stride = 0;  // pixels between rows
    Extent extent{};

    static constexpr std::size_t stride_for(std::size_t w) { return (w + pad - 1) / pad * pad + 2 * pad; }
    static constexpr std::size_t quads_for(std::size_t channels) { return (channels + 3) / 4; }
    static constexpr std::size_t plane_bytes(Extent e) { return (e.h + 2) * stride_for(e.w) * 4; }
    static constexpr std::size_t bytes(Extent e, std::size_t channels) { return quads_for(channels) * plane_bytes(e); }
    static QuantisedPlanes over(std::uint8_t* p, Extent e, std::size_t channels) { return {p, quads_for(channels), stride_for(e.w), e}; }
    /// Interior row y (−1 and H: the zero halo rows) of quad j: 4 bytes per pixel.
    std::uint8_t* row(std::size_t j, std::ptrdiff_t y) const {
        return base + j * plane_bytes(extent) + (static_cast<std::size_t>(y + 1) * stride + pad) * 4;
    }
};

/// What quantising a row found: bit 0 set for a negative, NaN or infinite value (the layer then runs in fp32),
/// the bits above it the number of values above their channel's range by more than rounding,
/// 255.5·s[c] (clamped to 255: only fixed, calibrated scales can be exceeded).
inline constexpr std::uint32_t quantise_invalid = 1;
constexpr std::uint32_t quantise_saturated_count(std::uint32_t status) { return status >> 1; }

/// Smallest and largest value of a plane's interior (both NaN if any value is NaN), and its mean.
struct ValueRange {
    float min = 0, max = 0;
    double mean = 0;
};

/// A thread's memory for the int8 path (one layer at a time): grown to the largest layer, reused.
struct Int8Scratch {
    std::vector<ValueRange> ranges;
    std::vector<float> in_scale, inv_scale, w_scale, bias;
    std::vector<std::int32_t> words;
    std::vector<std::uint8_t> quantised;  // the bands' slots (Int8Bands)
};

/// The scale for activations in [0, max]: max / 255 (0 for an all-zero channel, whose folded weights
/// are then zero and do not inflate the output channel's weight scale).
inline float activation_scale(float max) { return max > 0 ? max / 255.0f : 0.0f; }

/// q = clamp(round(x · inv), 0, 255), rounding half to even (as the vector conversion does).
inline std::uint8_t quantise_activation(float x, float inv) {
    const float r = std::nearbyint(x * inv);
    return static_cast<std::uint8_t>(r <= 0 ? 0 : r >= 255 ? 255 : r);
}

/// Elements of the packed int8 weights (32-bit words of four s8): blocks × quads × 9 × OB.
constexpr std::size_t packed_conv3x3_int8_size(std::size_t out_c, std::size_t in_c) {
    constexpr std::size_t OB = Int8Blocking::OB;
    return (out_c + OB - 1) / OB * QuantisedPlanes::quads_for(in_c) * 9 * OB;
}

/// w[o][c][tap] with input channel c's activation scale folded in.
inline float folded_weight(float w, float in_scale) { return w * in_scale; }

/// The s8 weight of a folded weight for an output channel with scale s_w, given inv_s = inverse_scale(s_w).
inline std::int8_t quantise_weight(float w, float inv_s) {
    const float r = std::nearbyint(w * inv_s);
    return static_cast<std::int8_t>(r < -127 ? -127 : r > 127 ? 127 : r);
}

/// 1 / s, or 0 for s = 0 (an all-zero channel: its values quantise to 0).
inline float inverse_scale(float s) { return s > 0 ? 1.0f / s : 0.0f; }

/// Per-output-channel scales s_w[o] = max_{i,tap} |w'[o][i][tap]| / 127 of the weights folded with
/// the input channels' scales, written to w_scale[0..out_c).
inline void conv3x3_int8_weight_scales(const float* w, std::size_t out_c, std::size_t in_c, const float* in_scale, float* w_scale) {
    for (std::size_t o = 0; o < out_c; ++o) {
        float m = 0;
        for (std::size_t i = 0; i < in_c; ++i)
            for (std::size_t t = 0; t < 9; ++t) m = std::max(m, std::fabs(folded_weight(w[(o * in_c + i) * 9 + t], in_scale[i])));
        w_scale[o] = m / 127.0f;
    }
}

/// Packs weights w[o][i][ky][kx] (OIHW), folded with in_scale, as s8 with the scales of
/// conv3x3_int8_weight_scales: packed[block][quad][tap][OB] 32-bit words, byte k of a word = input
/// channel 4·quad + k (zero past the last input or output channel). With `ranges` it also writes the
/// corrected bias to out_bias (bias may be null):
///   bias correction (after Nagel et al., "Data-free quantization", 2019): the rounding of the weights
///   shifts each output by Σ_c Σ_tap Δw[o][c][tap]·x[c], whose expectation, Σ_c mean(x[c])·Σ_tap Δw,
///   is taken off the bias: out_bias[o] = bias[o] − Σ_c mean[c]·Σ_tap (s_w[o]·k/s[c] − w). Without it
///   the shipped model's int8 P loses about 0.4 dB of PSNR to fp32 (a mean shift SSIM hardly sees);
///   with it, under 0.1 dB. Channels with scale 0 (all zero) contribute nothing.
inline void pack_conv3x3_int8(const float* w, std::size_t out_c, std::size_t in_c, const float* in_scale, const float* w_scale,
                              std::int32_t* p, const ValueRange* ranges = nullptr, const float* bias = nullptr, float* out_bias = nullptr) {
    constexpr std::size_t OB = Int8Blocking::OB;
    const std::size_t quads = QuantisedPlanes::quads_for(in_c);
    std::fill(p, p + packed_conv3x3_int8_size(out_c, in_c), 0);
    for (std::size_t o = 0; o < out_c; ++o) {
        const float inv = inverse_scale(w_scale[o]);
        const std::size_t b = o / OB, ob = o % OB;
        double shift = 0;
        for (std::size_t i = 0; i < in_c; ++i) {
            std::int32_t ksum = 0;
            double wsum = 0;
            for (std::size_t t = 0; t < 9; ++t) {
                const float wv = w[(o * in_c + i) * 9 + t];
                const std::int8_t k = quantise_weight(folded_weight(wv, in_scale[i]), inv);
                std::int32_t& word = p[((b * quads + i / 4) * 9 + t) * OB + ob];
                word = static_cast<std::int32_t>(static_cast<std::uint32_t>(word) | std::uint32_t(std::uint8_t(k)) << (8 * (i % 4)));
                ksum += k;
                wsum += double(wv);
            }
            if (ranges && in_scale[i] > 0) shift += (double(w_scale[o]) * double(ksum) / double(in_scale[i]) - wsum) * ranges[i].mean;
        }
        if (ranges && out_bias) out_bias[o] = static_cast<float>(double(bias ? bias[o] : 0.0f) - shift);
    }
}

#if PRODEB_INT8_X86
// GCC 12 warns inside its own AVX-512 intrinsics (their _mm512_undefined_* placeholders, GCC bug
// 105593, fixed in GCC 13) when they are inlined into target-attribute functions of a build
// without -mavx512f: a false positive, silenced for these kernels only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
namespace detail {

PRODEB_TARGET_VNNI inline void value_range_rows(Planes<const float> in, std::size_t c, ValueRange& r) {
    const std::size_t w = in.extent.w, full = w / 16 * 16;
    __m512 lo = _mm512_set1_ps(r.min), hi = _mm512_set1_ps(r.max);
    __mmask16 nan = 0;  // vminps/vmaxps drop a NaN operand: it is tracked apart
    double sum = 0;
    for (std::size_t y = 0; y < in.extent.h; ++y) {
        const float* p = in.row(c, static_cast<std::ptrdiff_t>(y));
        __m512 row_sum = _mm512_setzero_ps();
        std::size_t x = 0;
        for (; x < full; x += 16) {
            const __m512 v = _mm512_loadu_ps(p + x);
            nan |= _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q);
            lo = _mm512_min_ps(lo, v);
            hi = _mm512_max_ps(hi, v);
            row_sum = _mm512_add_ps(row_sum, v);
        }
        if (x < w) {
            const __mmask16 m = static_cast<__mmask16>((1u << (w - x)) - 1);
            const __m512 v = _mm512_maskz_loadu_ps(m, p + x);
            nan |= _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q);
            lo = _mm512_mask_min_ps(lo, m, lo, v);
            hi = _mm512_mask_max_ps(hi, m, hi, v);
            row_sum = _mm512_add_ps(row_sum, v);  // zeros past the row's end
        }
        sum += double(_mm512_reduce_add_ps(row_sum));
    }
    r.mean = sum / double(in.extent.h * in.extent.w);
    r.min = nan ? std::nanf("") : _mm512_reduce_min_ps(lo);
    r.max = nan ? std::nanf("") : _mm512_reduce_max_ps(hi);
}

// One row of one quad: 16 pixels per step, four channels clamped to [0, 255] and shifted into the
// bytes of a 32-bit lane; the halo columns are written as zeros. inv_scale[c]: channel c's inverse
// scale (every channel's, indexed by channel). The fp32 rows are read in whole vectors past the interior into their zero
// right halo (the layout's invariant, which the fp32 kernels' padding relies on as well), so no
// load is masked, and a missing channel (c ≥ channels) reads channel 4·quad with scale 0: the loop
// has no branch (masked loads and a branch per channel ran it at a third of a plain read's speed).
// dst: the quantised row's interior (out.row(quad, ·)); y: the source row, −1 … H (the halo rows:
// zeros, or a band's neighbours — nn/bands.hpp — so they are read like any row). Returns the row's
// status (above quantise_invalid; one compare per vector for each).
PRODEB_TARGET_VNNI inline std::uint32_t quantise_row(Planes<const float> in, std::size_t quad, std::ptrdiff_t y, const float* inv_scale,
                                                std::uint8_t* dst_row, std::size_t stride) {
    std::uint8_t* dst = dst_row - QuantisedPlanes::pad * 4;
    std::memset(dst, 0, QuantisedPlanes::pad * 4);
    const __m512i zero = _mm512_setzero_si512(), top = _mm512_set1_epi32(255);
    const std::size_t interior = stride - QuantisedPlanes::pad;  // whole vectors up to the row's end, within the fp32 halo
    const float* src[4];
    __m512 vinv[4];
    for (std::size_t k = 0; k < 4; ++k) {
        const std::size_t c = 4 * quad + k;
        src[k] = in.row(c < in.channels ? c : 4 * quad, y);
        vinv[k] = _mm512_set1_ps(c < in.channels ? inv_scale[c] : 0.0f);
    }
    const __m512 fzero = _mm512_setzero_ps(), top_value = _mm512_set1_ps(255.5f), finf = _mm512_set1_ps(INFINITY);
    const __m512i one = _mm512_set1_epi32(1);
    __mmask16 bad = 0;
    __m512i above = _mm512_setzero_si512();  // per lane: values clamped
    for (std::size_t x = 0; x < interior; x += 16) {
        __m512 v[4];
        PRODEB_UNROLL for (std::size_t k = 0; k < 4; ++k) v[k] = _mm512_loadu_ps(src[k] + x);
        __m512i word = zero;
        PRODEB_UNROLL for (std::size_t k = 0; k < 4; ++k) {
            bad |= _mm512_cmp_ps_mask(v[k], fzero, _CMP_NGE_UQ) | _mm512_cmp_ps_mask(v[k], finf, _CMP_EQ_OQ);  // x < 0, NaN or +inf
            const __m512 scaled = _mm512_mul_ps(v[k], vinv[k]);
            above = _mm512_mask_add_epi32(above, _mm512_cmp_ps_mask(scaled, top_value, _CMP_GT_OQ), above, one);  // clamped beyond rounding
            __m512i q = _mm512_cvtps_epi32(scaled);  // round to nearest even
            q = _mm512_min_epi32(_mm512_max_epi32(q, zero), top);
            word = _mm512_or_si512(word, _mm512_slli_epi32(q, static_cast<unsigned>(8 * k)));
        }
        _mm512_storeu_si512(dst + (QuantisedPlanes::pad + x) * 4, word);
    }
    return (bad ? quantise_invalid : 0u) | static_cast<std::uint32_t>(_mm512_reduce_add_epi32(above)) << 1;
}

template <class Act>
PRODEB_TARGET_VNNI inline __m512 int8_activation(__m512 v) {
    if constexpr (std::is_same_v<Act, act::ReLU>) return _mm512_max_ps(v, _mm512_setzero_ps());
    else return v;
}

template <std::size_t NOC, std::size_t NX, class Act>
PRODEB_TARGET_VNNI inline void int8_block(const std::uint8_t* in_base, std::size_t plane_bytes, std::size_t row_bytes, std::size_t quads,
                                          const std::int32_t* wblk, const float* scale, const float* bias, float* out_base,
                                          std::size_t out_plane) {
    constexpr std::size_t OB = Int8Blocking::OB;
    __m512i acc[NOC][NX];
    PRODEB_UNROLL for (std::size_t o = 0; o < NOC; ++o)
        PRODEB_UNROLL for (std::size_t j = 0; j < NX; ++j) acc[o][j] = _mm512_setzero_si512();
    const std::int32_t* wp = wblk;
    for (std::size_t q = 0; q < quads; ++q) {
        const std::uint8_t* p = in_base + q * plane_bytes;
        PRODEB_UNROLL for (std::size_t ky = 0; ky < 3; ++ky)
            PRODEB_UNROLL for (std::size_t kx = 0; kx < 3; ++kx) {
                const std::uint8_t* s = p + ky * row_bytes + kx * 4;
                __m512i a[NX];
                PRODEB_UNROLL for (std::size_t j = 0; j < NX; ++j) a[j] = _mm512_loadu_si512(s + j * 64);
                PRODEB_UNROLL for (std::size_t o = 0; o < NOC; ++o) {
                    const __m512i wv = _mm512_set1_epi32(wp[o]);
                    PRODEB_UNROLL for (std::size_t j = 0; j < NX; ++j) acc[o][j] = _mm512_dpbusd_epi32(acc[o][j], a[j], wv);
                }
                wp += OB;
            }
    }
    PRODEB_UNROLL for (std::size_t o = 0; o < NOC; ++o) {
        const __m512 s = _mm512_set1_ps(scale[o]), b = _mm512_set1_ps(bias ? bias[o] : 0.0f);
        PRODEB_UNROLL for (std::size_t j = 0; j < NX; ++j)
            _mm512_storeu_ps(out_base + o * out_plane + j * 16, int8_activation<Act>(_mm512_fmadd_ps(_mm512_cvtepi32_ps(acc[o][j]), s, b)));
    }
}

template <std::size_t NOC, class Act>
PRODEB_TARGET_VNNI inline void int8_row(const std::uint8_t* in_base, std::size_t plane_bytes, std::size_t row_bytes, std::size_t quads,
                                        const std::int32_t* wblk, const float* scale, const float* bias, float* out_base,
                                        std::size_t out_plane, std::size_t vectors) {
    constexpr std::size_t NX = Int8Blocking::NX;
    std::size_t v = 0;
    for (; v + NX <= vectors; v += NX)
        int8_block<NOC, NX, Act>(in_base + v * 64, plane_bytes, row_bytes, quads, wblk, scale, bias, out_base + v * 16, out_plane);
    const std::size_t rest = vectors - v;
    const std::uint8_t* ib = in_base + v * 64;
    float* ob = out_base + v * 16;
    if (rest == 1) int8_block<NOC, 1, Act>(ib, plane_bytes, row_bytes, quads, wblk, scale, bias, ob, out_plane);
    else if (rest == 2) int8_block<NOC, 2, Act>(ib, plane_bytes, row_bytes, quads, wblk, scale, bias, ob, out_plane);
    else if (rest == 3) int8_block<NOC, 3, Act>(ib, plane_bytes, row_bytes, quads, wblk, scale, bias, ob, out_plane);
    static_assert(Int8Blocking::NX == 4, "extend the remainder dispatch");
}

// One task: output row y (input row y_in of `in`: a band's planes may start lower), output
// channels oc0 … oc0 + noc − 1.
template <class Act>
PRODEB_TARGET_VNNI void int8_task(const QuantisedPlanes& in, Planes<float> out, const std::int32_t* packed, const float* scale,
                                  const float* bias, std::size_t y, std::size_t b, std::size_t y_in) {
    constexpr std::size_t OB = Int8Blocking::OB;
    const std::size_t oc0 = b * OB, noc = std::min(OB, out.channels - oc0);
    const std::size_t vectors = (in.extent.w + 15) / 16;
    // Row y − 1, pixel −1 of quad 0: the top-left tap of output (y, 0).
    const std::uint8_t* in_base = in.row(0, static_cast<std::ptrdiff_t>(y_in) - 1) - 4;
    const std::size_t plane = QuantisedPlanes::plane_bytes(in.extent), row_bytes = in.stride * 4;
    const std::int32_t* wblk = packed + b * in.quads * 9 * OB;
    float* out_base = out.row(oc0, static_cast<std::ptrdiff_t>(y));
    const float* bb = bias ? bias + oc0 : nullptr;
    switch (noc) {
        case 1: int8_row<1, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
        case 2: int8_row<2, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
        case 3: int8_row<3, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
        case 4: int8_row<4, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
        case 5: int8_row<5, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
        default: int8_row<6, Act>(in_base, plane, row_bytes, in.quads, wblk, scale + oc0, bb, out_base, out.plane, vectors); break;
    }
    static_assert(Int8Blocking::OB == 6, "extend the output-channel dispatch");
    // The last vector spills into the right halo of the fp32 rows: zero it again.
    const std::size_t spill = vectors * 16 - in.extent.w;
    if (spill)
        for (std::size_t o = 0; o < noc; ++o) std::memset(out_base + o * out.plane + in.extent.w, 0, spill * sizeof(float));
}

}  // namespace detail
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

/// Measures each channel's interior (min, max, mean; the max also over the rows above and below, which are
/// quantised with it) to ranges[c] and its scale s[c] =
/// activation_scale(max) to in_scale[c] (the per-call scales of an uncalibrated layer), one task
/// per channel. Returns false if any value is negative or not finite. Allocates nothing.
inline bool measure_activations(Planes<const float> in, ValueRange* ranges, float* in_scale) {
#if PRODEB_INT8_X86
    if (!int8_supported()) throw std::logic_error("prodeb: int8 kernels called on a CPU without AVX-512 VNNI");
    auto usable = [&](std::size_t c) { return ranges[c].min >= 0 && std::isfinite(ranges[c].max); };  // false for NaN
    parallel_for(in.channels, [&](std::size_t begin, std::size_t end) {
        for (std::size_t c = begin; c < end; ++c) {
            ranges[c] = {in.row(c, 0)[0], in.row(c, 0)[0]};
            detail::value_range_rows(in, c, ranges[c]);
            // The rows above and below are quantised with the same scale: zeros (the halo), or a
            // band's neighbours (nn/bands.hpp), whose values must not saturate either.
            for (const std::ptrdiff_t y : {std::ptrdiff_t{-1}, static_cast<std::ptrdiff_t>(in.extent.h)}) {
                const float* r = in.row(c, y);
                for (std::size_t x = 0; x < in.extent.w; ++x) ranges[c].max = std::max(ranges[c].max, r[x]);
            }
            in_scale[c] = usable(c) ? activation_scale(ranges[c].max) : 0.0f;
        }
    });
    for (std::size_t c = 0; c < in.channels; ++c)
        if (!usable(c)) return false;
    return true;
#else
    (void)in, (void)ranges, (void)in_scale;
    throw std::logic_error("prodeb: int8 kernels are not compiled for this instruction set");
#endif
}

/// Quantises in with fixed per-channel inverse scales inv_scale[c] (1 / s[c], calibrated ahead:
/// values above 255·s[c] saturate at 255) into out, halos included, one task per channel quad and
/// row band. Returns false, the quantised planes unspecified, if any value is negative, NaN or +inf.
/// Allocates nothing.
inline bool quantise(Planes<const float> in, const float* inv_scale, QuantisedPlanes out) {
#if PRODEB_INT8_X86
    if (!int8_supported()) throw std::logic_error("prodeb: int8 kernels called on a CPU without AVX-512 VNNI");
    if (!(in.extent == out.extent) || out.quads != QuantisedPlanes::quads_for(in.channels))
        throw std::invalid_argument("prodeb: quantise: the quantised planes were made for another shape");
    // Rows −1 … H (the halo rows included) in bands: enough tasks for every thread even with one quad.
    constexpr std::size_t band = 16;
    const std::size_t rows = in.extent.h + 2, bands = (rows + band - 1) / band;
    std::atomic<bool> fine{true};
    parallel_for(out.quads * bands, [&](std::size_t begin, std::size_t end) {
        bool ok = true;
        for (std::size_t t = begin; t < end; ++t) {
            const std::size_t j = t / bands, r0 = (t % bands) * band;
            for (std::size_t r = r0; r < std::min(rows, r0 + band); ++r)
                ok = (detail::quantise_row(in, j, static_cast<std::ptrdiff_t>(r) - 1, inv_scale, out.row(j, static_cast<std::ptrdiff_t>(r) - 1),
                                           out.stride) &
                      quantise_invalid) == 0 &&
                     ok;
        }
        if (!ok) fine.store(false, std::memory_order_relaxed);
    });
    return fine.load();
#else
    (void)in, (void)inv_scale, (void)out;
    throw std::logic_error("prodeb: int8 kernels are not compiled for this instruction set");
#endif
}

/// out = Act(scale[o] · Σ q·k + bias[o]) with q the quantised input, k the weights packed by
/// pack_conv3x3_int8 and scale[o] = s_w[o] (the activation scales are folded into the weights).
/// Act: act::Identity or act::ReLU.
template <class Act>
void conv3x3_int8_forward(const QuantisedPlanes& in, Planes<float> out, const std::int32_t* packed, const float* scale, const float* bias) {
    static_assert(std::is_same_v<Act, act::Identity> || std::is_same_v<Act, act::ReLU>, "prodeb: the int8 kernel fuses Identity or ReLU");
#if PRODEB_INT8_X86
    if (!int8_supported()) throw std::logic_error("prodeb: int8 kernels called on a CPU without AVX-512 VNNI");
    if (!(in.extent == out.extent)) throw std::invalid_argument("prodeb: conv3x3 (int8): input and output extents differ");
    constexpr std::size_t OB = Int8Blocking::OB;
    const std::size_t blocks = (out.channels + OB - 1) / OB, H = in.extent.h;
    parallel_for(H * blocks, [&](std::size_t begin, std::size_t end) {
        for (std::size_t t = begin; t < end; ++t) detail::int8_task<Act>(in, out, packed, scale, bias, t / blocks, t % blocks, t / blocks);
    });
#else
    (void)in, (void)out, (void)packed, (void)scale, (void)bias;
    throw std::logic_error("prodeb: int8 kernels are not compiled for this instruction set");
#endif
}

/// Row bands of the fused int8 convolution (conv3x3_int8_forward_banded): each worker quantises
/// the input rows of a band (its rows and one above and below, every channel quad) into its own
/// slot, small enough to stay in its core's L2, and convolves them at once, so the fp32 input is
/// read from memory once, while the VNNI work goes on, instead of in a pass of its own.
struct Int8Bands {
    static constexpr std::size_t slot_budget = 256 * 1024;  // bytes of quantised rows per worker
    std::size_t rows = 1;        // output rows per band
    std::size_t count = 1;       // bands
    std::size_t workers = 1;     // slots
    std::size_t slot_bytes = 0;  // per worker

    /// Bands for `threads` workers: at most 16 rows (1/8 re-quantised for the halo rows), at least
    /// 2, fewer where a slot would pass its budget or there would be under 4 bands per thread.
    Int8Bands(Extent e, std::size_t channels, std::size_t threads) : Int8Bands(e, channels, threads, default_rows(e, channels, threads)) {}
    /// Bands of a given height (≥ 1).
    Int8Bands(Extent e, std::size_t channels, std::size_t threads, std::size_t band_rows) {
        if (band_rows == 0 || threads == 0) throw std::invalid_argument("prodeb: Int8Bands: bands and threads must be at least 1");
        rows = std::min(band_rows, std::max<std::size_t>(e.h, 1));
        count = (e.h + rows - 1) / rows;
        workers = std::max<std::size_t>(1, std::min(threads, count));
        slot_bytes = QuantisedPlanes::bytes({rows, e.w}, channels);
    }
    static std::size_t default_rows(Extent e, std::size_t channels, std::size_t threads) {
        const std::size_t row_bytes = QuantisedPlanes::quads_for(channels) * QuantisedPlanes::stride_for(e.w) * 4;
        const std::size_t fit = slot_budget / row_bytes;  // quantised rows a slot holds
        const std::size_t even = (e.h + 4 * threads - 1) / (4 * std::max<std::size_t>(threads, 1));
        return std::clamp<std::size_t>(std::min(fit > 2 ? fit - 2 : 1, even), 2, 16);
    }
    std::size_t scratch_bytes() const { return workers * slot_bytes; }
};

/// The int8 convolution of an fp32 input, quantised band by band with per-channel inverse scales
/// inv_scale[c] (values above 255·s[c] saturate), into out = Act(scale[o] · Σ q·k + bias[o]):
/// the same values as quantise followed by conv3x3_int8_forward, bit for bit, whatever the
/// bands and threads. scratch: bands.scratch_bytes() bytes, bands = Int8Bands(extent, channels,
/// num_threads()). Returns false, out unspecified, if any input value is negative, NaN or +inf; with
/// `saturated`, also the number of interior values above their range by more than rounding
/// (clamped; rows above and below a band are another band's interior, or the zero halo).
template <class Act>
bool conv3x3_int8_forward_banded(Planes<const float> in, const float* inv_scale, Planes<float> out, const std::int32_t* packed,
                                 const float* scale, const float* bias, const Int8Bands& bands, std::uint8_t* scratch,
                                 std::size_t* saturated = nullptr) {
    static_assert(std::is_same_v<Act, act::Identity> || std::is_same_v<Act, act::ReLU>, "prodeb: the int8 kernel fuses Identity or ReLU");
#if PRODEB_INT8_X86
    if (!int8_supported()) throw std::logic_error("prodeb: int8 kernels called on a CPU without AVX-512 VNNI");
    if (!(in.extent == out.extent)) throw std::invalid_argument("prodeb: conv3x3 (int8): input and output extents differ");
    constexpr std::size_t OB = Int8Blocking::OB;
    const std::size_t blocks = (out.channels + OB - 1) / OB, H = in.extent.h, quads = QuantisedPlanes::quads_for(in.channels);
    std::atomic<bool> invalid{false};
    std::atomic<std::size_t> clamped{0};
    parallel_for(bands.workers, [&](std::size_t wbegin, std::size_t wend) {
        bool bad = false;
        std::size_t count = 0;
        for (std::size_t w = wbegin; w < wend; ++w) {
            const std::size_t first = w * bands.count / bands.workers, last = (w + 1) * bands.count / bands.workers;
            for (std::size_t band = first; band < last; ++band) {
                const std::size_t y0 = band * bands.rows, n = std::min(bands.rows, H - y0);
                const QuantisedPlanes local = QuantisedPlanes::over(scratch + w * bands.slot_bytes, {n, in.extent.w}, in.channels);
                for (std::size_t j = 0; j < quads; ++j)
                    for (std::ptrdiff_t r = -1; r <= static_cast<std::ptrdiff_t>(n); ++r) {
                        const std::uint32_t status =
                            detail::quantise_row(in, j, static_cast<std::ptrdiff_t>(y0) + r, inv_scale, local.row(j, r), local.stride);
                        bad = bad || (status & quantise_invalid) != 0;
                        if (r >= 0 && r < static_cast<std::ptrdiff_t>(n)) count += quantise_saturated_count(status);
                    }
                const bool next = band + 1 < last;
                for (std::size_t r = 0; r < n; ++r) {
                    // While row r is convolved, the next band's r-th new input row is brought into L2
                    // (quantising a band otherwise waits on memory: a third of an int8 pass).
                    const std::ptrdiff_t yp = static_cast<std::ptrdiff_t>(y0 + n + 1 + r);
                    if (next) prefetch_rows(in, yp, yp + 1, 0, in.extent.w);
                    for (std::size_t b = 0; b < blocks; ++b) detail::int8_task<Act>(local, out, packed, scale, bias, y0 + r, b, r);
                }
            }
        }
        if (bad) invalid.store(true, std::memory_order_relaxed);
        if (count) clamped.fetch_add(count, std::memory_order_relaxed);
    });
    if (saturated) *saturated = clamped.load();
    return !invalid.load();
#else
    (void)in, (void)inv_scale, (void)out, (void)packed, (void)scale, (void)bias, (void)bands, (void)scratch, (void)saturated;
    throw std::logic_error("prodeb: int8 kernels are not compiled for this instruction set");
#endif
}

// ---- plain reference (for tests) -----------------------------------------------------------

/// The int8 convolution in scalar code from unpacked values: q[c][y][x] (u8, c < in_c), k (s8,
/// OIHW), the same dequantisation (one fma in float) and activation.
template <class Act>
void conv3x3_int8_reference(const std::uint8_t* q, std::size_t in_c, Extent e, const std::int8_t* k, std::size_t out_c, const float* scale,
                            const float* bias, Planes<float> out) {
    const std::ptrdiff_t H = static_cast<std::ptrdiff_t>(e.h), Wd = static_cast<std::ptrdiff_t>(e.w);
    for (std::size_t o = 0; o < out_c; ++o)
        for (std::ptrdiff_t y = 0; y < H; ++y)
            for (std::ptrdiff_t x = 0; x < Wd; ++x) {
                std::int32_t s = 0;
                for (std::size_t i = 0; i < in_c; ++i)
                    for (std::ptrdiff_t ky = 0; ky < 3; ++ky)
                        for (std::ptrdiff_t kx = 0; kx < 3; ++kx) {
                            const std::ptrdiff_t yy = y + ky - 1, xx = x + kx - 1;
                            if (yy < 0 || xx < 0 || yy >= H || xx >= Wd) continue;
                            s += std::int32_t(q[(i * e.h + std::size_t(yy)) * e.w + std::size_t(xx)]) *
                                 std::int32_t(k[((o * in_c + i) * 3 + std::size_t(ky)) * 3 + std::size_t(kx)]);
                        }
                const float v = std::fma(static_cast<float>(s), scale[o], bias ? bias[o] : 0.0f);
                out.row(o, y)[x] = std::is_same_v<Act, act::ReLU> ? (v > 0 ? v : 0.0f) : v;  // as vmaxps(v, 0)
            }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
