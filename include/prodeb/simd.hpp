// SPDX-License-Identifier: MIT
// prodeb — a thin SIMD shim over xsimd with a scalar fallback.
//
// The rest of the library only uses `simd::vec<T>` and the free functions below, so it does
// not care which instruction set it runs on. Only APIs present in xsimd 8.1 *and* in current
// xsimd are used (no hadd/reduce_add: the horizontal sum stores and adds in a fixed order,
// which also keeps results identical across thread counts).
#pragma once

#include "prodeb/config.hpp"

#include <cmath>
#include <cstddef>
#include <type_traits>

#if !defined(PRODEB_FORCE_SCALAR)
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsic headers
// and -Wuninitialized (_mm512_undefined_*, GCC bug 105593, fixed in GCC 13). The warning is attributed to the
// intrinsic header's lines, so silencing it around this include affects nothing else.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <xsimd/xsimd.hpp>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

PRODEB_BEGIN_NAMESPACE
namespace simd {

#if !defined(PRODEB_FORCE_SCALAR)

template <class T>
using vec = xsimd::batch<T>;

/// Number of lanes of `vec<T>`.
template <class T>
inline constexpr std::size_t width = vec<T>::size;

/// Number of architectural vector registers (used to size register blocks).
inline constexpr int registers =
#if defined(__AVX512F__)
    32;
#elif defined(__x86_64__) || defined(_M_X64)
    16;
#else
    32;
#endif

template <class T>
inline vec<T> load(const T* p) noexcept { return vec<T>::load_unaligned(p); }
template <class T>
inline vec<T> load_aligned(const T* p) noexcept { return vec<T>::load_aligned(p); }
template <class T>
inline void store(T* p, const vec<T>& v) noexcept { v.store_unaligned(p); }
template <class T>
inline void store_aligned(T* p, const vec<T>& v) noexcept { v.store_aligned(p); }
template <class T>
inline vec<T> broadcast(T x) noexcept { return vec<T>(x); }
template <class T>
inline vec<T> fma(const vec<T>& a, const vec<T>& b, const vec<T>& c) noexcept { return xsimd::fma(a, b, c); }
template <class T>
inline vec<T> max(const vec<T>& a, const vec<T>& b) noexcept { return xsimd::max(a, b); }
template <class T>
inline vec<T> min(const vec<T>& a, const vec<T>& b) noexcept { return xsimd::min(a, b); }
template <class T>
inline vec<T> exp(const vec<T>& a) noexcept { return xsimd::exp(a); }
template <class T>
inline vec<T> sqrt(const vec<T>& a) noexcept { return xsimd::sqrt(a); }
template <class T>
inline vec<T> relu(const vec<T>& a) noexcept { return xsimd::max(a, vec<T>(T(0))); }
/// Lanes where `m > 0` keep `a`, the others become 0 (ReLU's derivative mask).
template <class T>
inline vec<T> keep_where_positive(const vec<T>& m, const vec<T>& a) noexcept {
    return xsimd::select(m > vec<T>(T(0)), a, vec<T>(T(0)));
}
/// Stores the lanes of a and b interleaved (a0 b0 a1 b1 ...) to 2·width consecutive elements.
/// Not xsimd::zip_lo/zip_hi: in xsimd 8.1 they interleave within 128-bit lanes on AVX and
/// AVX-512 (a different permutation than in later versions). Two permutes per pair on x86
/// (the transposed convolution writes every output through this); lanes through memory
/// elsewhere.
template <class T>
inline void store_interleaved(T* p, const vec<T>& a, const vec<T>& b) noexcept {
#if defined(__AVX512F__)
    if constexpr (std::is_same_v<T, float> && width<T> == 16) {
        const __m512 ra = a, rb = b;
        const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
        const __m512i hi = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
        _mm512_storeu_ps(p, _mm512_permutex2var_ps(ra, lo, rb));
        _mm512_storeu_ps(p + 16, _mm512_permutex2var_ps(ra, hi, rb));
        return;
    } else if constexpr (std::is_same_v<T, double> && width<T> == 8) {
        const __m512d ra = a, rb = b;
        const __m512i lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11), hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
        _mm512_storeu_pd(p, _mm512_permutex2var_pd(ra, lo, rb));
        _mm512_storeu_pd(p + 8, _mm512_permutex2var_pd(ra, hi, rb));
        return;
    }
#elif defined(__AVX__)
    if constexpr (std::is_same_v<T, float> && width<T> == 8) {
        const __m256 ra = a, rb = b;
        const __m256 lo = _mm256_unpacklo_ps(ra, rb), hi = _mm256_unpackhi_ps(ra, rb);  // per 128-bit half
        _mm256_storeu_ps(p, _mm256_permute2f128_ps(lo, hi, 0x20));
        _mm256_storeu_ps(p + 8, _mm256_permute2f128_ps(lo, hi, 0x31));
        return;
    } else if constexpr (std::is_same_v<T, double> && width<T> == 4) {
        const __m256d ra = a, rb = b;
        const __m256d lo = _mm256_unpacklo_pd(ra, rb), hi = _mm256_unpackhi_pd(ra, rb);
        _mm256_storeu_pd(p, _mm256_permute2f128_pd(lo, hi, 0x20));
        _mm256_storeu_pd(p + 4, _mm256_permute2f128_pd(lo, hi, 0x31));
        return;
    }
#elif defined(__SSE2__)
    if constexpr (std::is_same_v<T, float> && width<T> == 4) {
        const __m128 ra = a, rb = b;
        _mm_storeu_ps(p, _mm_unpacklo_ps(ra, rb));
        _mm_storeu_ps(p + 4, _mm_unpackhi_ps(ra, rb));
        return;
    } else if constexpr (std::is_same_v<T, double> && width<T> == 2) {
        const __m128d ra = a, rb = b;
        _mm_storeu_pd(p, _mm_unpacklo_pd(ra, rb));
        _mm_storeu_pd(p + 2, _mm_unpackhi_pd(ra, rb));
        return;
    }
#endif
    alignas(64) T la[width<T>], lb[width<T>];
    a.store_aligned(la);
    b.store_aligned(lb);
    for (std::size_t i = 0; i < width<T>; ++i) {
        p[2 * i] = la[i];
        p[2 * i + 1] = lb[i];
    }
}

/// Whether load_deinterleaved4 / store_interleaved4 are permutes in registers (else they go
/// through memory lane by lane: correct, slow).
template <class T>
inline constexpr bool fast_interleave4 =
#if defined(__AVX512F__)
    std::is_same_v<T, float> && width<T> == 16;
#else
    false;
#endif
/// Lanes 1 … width−1 of a, then x: lane t = a[t + 1], the last lane x.
template <class T>
inline vec<T> shift_in(const vec<T>& a, T x) noexcept {
#if defined(__AVX512F__)
    if constexpr (std::is_same_v<T, float> && width<T> == 16)
        return _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(_mm512_set1_ps(x)), _mm512_castps_si512(a), 1));
#endif
    alignas(64) T lanes[width<T> + 1];
    store_aligned(lanes, a);
    lanes[width<T>] = x;
    return load(lanes + 1);
}
/// Whether load_deinterleaved2 is permutes in registers (the same ones as fast_interleave4's).
template <class T>
inline constexpr bool fast_deinterleave2 = fast_interleave4<T>;
/// even lane t = p[2t], odd lane t = p[2t + 1]: reads 2·width consecutive elements.
template <class T>
inline void load_deinterleaved2(const T* p, vec<T>& even, vec<T>& odd) noexcept {
#if defined(__AVX512F__)
    if constexpr (std::is_same_v<T, float> && width<T> == 16) {
        const __m512 a0 = _mm512_loadu_ps(p), a1 = _mm512_loadu_ps(p + 16);
        even = _mm512_permutex2var_ps(a0, _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30), a1);
        odd = _mm512_permutex2var_ps(a0, _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31), a1);
        return;
    }
#endif
    alignas(64) T lanes[2][width<T>];
    for (std::size_t t = 0; t < width<T>; ++t) lanes[0][t] = p[2 * t], lanes[1][t] = p[2 * t + 1];
    even = load_aligned(lanes[0]);
    odd = load_aligned(lanes[1]);
}
/// Lane by lane `m < v ? v : m` (a NaN in v never replaces m, a NaN in m stays, a tie keeps m's
/// sign of zero): the comparison of a first-maximum loop, unlike max's NaN and zero rules.
template <class T>
inline vec<T> take_if_greater(const vec<T>& m, const vec<T>& v) noexcept {
    return xsimd::select(m < v, v, m);
}
/// d[k] lane t = p[4t + k] (k < 4): reads 4·width consecutive elements.
template <class T>
inline void load_deinterleaved4(const T* p, vec<T>* d) noexcept {
#if defined(__AVX512F__)
    if constexpr (std::is_same_v<T, float> && width<T> == 16) {
        const __m512 a0 = _mm512_loadu_ps(p), a1 = _mm512_loadu_ps(p + 16), a2 = _mm512_loadu_ps(p + 32), a3 = _mm512_loadu_ps(p + 48);
        // Lanes 0-7 get k = 0 (or 2) of t = 0..7 of a pair of vectors, lanes 8-15 k = 1 (or 3).
        const __m512i i01 = _mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 1, 5, 9, 13, 17, 21, 25, 29);
        const __m512i i23 = _mm512_setr_epi32(2, 6, 10, 14, 18, 22, 26, 30, 3, 7, 11, 15, 19, 23, 27, 31);
        const __m512 p01 = _mm512_permutex2var_ps(a0, i01, a1), p23 = _mm512_permutex2var_ps(a0, i23, a1);
        const __m512 q01 = _mm512_permutex2var_ps(a2, i01, a3), q23 = _mm512_permutex2var_ps(a2, i23, a3);
        d[0] = _mm512_shuffle_f32x4(p01, q01, 0x44);
        d[1] = _mm512_shuffle_f32x4(p01, q01, 0xEE);
        d[2] = _mm512_shuffle_f32x4(p23, q23, 0x44);
        d[3] = _mm512_shuffle_f32x4(p23, q23, 0xEE);
        return;
    }
#endif
    alignas(64) T lanes[4][width<T>];
    for (std::size_t t = 0; t < width<T>; ++t)
        for (std::size_t k = 0; k < 4; ++k) lanes[k][t] = p[4 * t + k];
    for (std::size_t k = 0; k < 4; ++k) d[k] = load_aligned(lanes[k]);
}
/// p[4t + k] = d[k] lane t (k < 4): writes 4·width consecutive elements.
template <class T>
inline void store_interleaved4(T* p, const vec<T>* d) noexcept {
#if defined(__AVX512F__)
    if constexpr (std::is_same_v<T, float> && width<T> == 16) {
        const __m512 d0 = d[0], d1 = d[1], d2 = d[2], d3 = d[3];
        const __m512 p01 = _mm512_shuffle_f32x4(d0, d1, 0x44), q01 = _mm512_shuffle_f32x4(d0, d1, 0xEE);
        const __m512 p23 = _mm512_shuffle_f32x4(d2, d3, 0x44), q23 = _mm512_shuffle_f32x4(d2, d3, 0xEE);
        const __m512i lo = _mm512_setr_epi32(0, 8, 16, 24, 1, 9, 17, 25, 2, 10, 18, 26, 3, 11, 19, 27);
        const __m512i hi = _mm512_setr_epi32(4, 12, 20, 28, 5, 13, 21, 29, 6, 14, 22, 30, 7, 15, 23, 31);
        _mm512_storeu_ps(p, _mm512_permutex2var_ps(p01, lo, p23));
        _mm512_storeu_ps(p + 16, _mm512_permutex2var_ps(p01, hi, p23));
        _mm512_storeu_ps(p + 32, _mm512_permutex2var_ps(q01, lo, q23));
        _mm512_storeu_ps(p + 48, _mm512_permutex2var_ps(q01, hi, q23));
        return;
    }
#endif
    alignas(64) T lanes[4][width<T>];
    for (std::size_t k = 0; k < 4; ++k) store_aligned(lanes[k], d[k]);
    for (std::size_t t = 0; t < width<T>; ++t)
        for (std::size_t k = 0; k < 4; ++k) p[4 * t + k] = lanes[k][t];
}

#else  // scalar fallback: one lane, same interface

template <class T>
struct vec {
    static constexpr std::size_t size = 1;
    T v;
    vec() = default;
    vec(T x) : v(x) {}  // NOLINT: implicit like xsimd's broadcast constructor
    friend vec operator+(vec a, vec b) { return {a.v + b.v}; }
    friend vec operator-(vec a, vec b) { return {a.v - b.v}; }
    friend vec operator*(vec a, vec b) { return {a.v * b.v}; }
    friend vec operator/(vec a, vec b) { return {a.v / b.v}; }
    friend vec operator-(vec a) { return {-a.v}; }
    vec& operator+=(vec b) { v += b.v; return *this; }
    vec& operator-=(vec b) { v -= b.v; return *this; }
    vec& operator*=(vec b) { v *= b.v; return *this; }
};

template <class T>
inline constexpr std::size_t width = 1;
inline constexpr int registers = 16;

template <class T>
inline vec<T> load(const T* p) noexcept { return {*p}; }
template <class T>
inline vec<T> load_aligned(const T* p) noexcept { return {*p}; }
template <class T>
inline void store(T* p, const vec<T>& v) noexcept { *p = v.v; }
template <class T>
inline void store_aligned(T* p, const vec<T>& v) noexcept { *p = v.v; }
template <class T>
inline vec<T> broadcast(T x) noexcept { return {x}; }
template <class T>
inline vec<T> fma(const vec<T>& a, const vec<T>& b, const vec<T>& c) noexcept { return {std::fma(a.v, b.v, c.v)}; }
template <class T>
inline vec<T> max(const vec<T>& a, const vec<T>& b) noexcept { return {a.v < b.v ? b.v : a.v}; }
template <class T>
inline vec<T> min(const vec<T>& a, const vec<T>& b) noexcept { return {b.v < a.v ? b.v : a.v}; }
template <class T>
inline vec<T> exp(const vec<T>& a) noexcept { return {std::exp(a.v)}; }
template <class T>
inline vec<T> sqrt(const vec<T>& a) noexcept { return {std::sqrt(a.v)}; }
template <class T>
inline vec<T> relu(const vec<T>& a) noexcept { return {a.v > T(0) ? a.v : T(0)}; }
template <class T>
inline vec<T> keep_where_positive(const vec<T>& m, const vec<T>& a) noexcept { return {m.v > T(0) ? a.v : T(0)}; }
template <class T>
inline void store_interleaved(T* p, const vec<T>& a, const vec<T>& b) noexcept { p[0] = a.v; p[1] = b.v; }
template <class T>
inline constexpr bool fast_interleave4 = false;
template <class T>
inline vec<T> shift_in(const vec<T>&, T x) noexcept { return {x}; }
template <class T>
inline void load_deinterleaved4(const T* p, vec<T>* d) noexcept {
    for (std::size_t k = 0; k < 4; ++k) d[k] = {p[k]};
}
template <class T>
inline constexpr bool fast_deinterleave2 = false;
template <class T>
inline void load_deinterleaved2(const T* p, vec<T>& even, vec<T>& odd) noexcept {
    even = {p[0]};
    odd = {p[1]};
}
template <class T>
inline vec<T> take_if_greater(const vec<T>& m, const vec<T>& v) noexcept { return {m.v < v.v ? v.v : m.v}; }
template <class T>
inline void store_interleaved4(T* p, const vec<T>* d) noexcept {
    for (std::size_t k = 0; k < 4; ++k) p[k] = d[k].v;
}

#endif

/// Horizontal sum in a fixed lane order (deterministic, no version-specific xsimd API).
template <class T>
inline T hsum(const vec<T>& v) noexcept {
    alignas(64) T lanes[width<T>];
    store(lanes, v);
    T s = T(0);
    for (std::size_t i = 0; i < width<T>; ++i) s += lanes[i];
    return s;
}

/// Numerically stable logistic function on a vector: 1/(1+exp(-x)) never produces NaN for
/// finite or infinite x (exp overflow gives +inf and 1/inf = 0).
template <class T>
inline vec<T> sigmoid(const vec<T>& x) noexcept {
    const vec<T> one = broadcast(T(1));
    return one / (one + exp(-x));
}

}  // namespace simd
PRODEB_END_NAMESPACE
