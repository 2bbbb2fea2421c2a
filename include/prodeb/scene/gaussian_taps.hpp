// SPDX-License-Identifier: MIT
// prodeb — Gaussian tap weights and σ-map checks shared by the exact and the fast blur (docs/design.md §3).
//
// Both operators, and the normalisers Z they divide by, take every tap from gaussian_taps(), so a
// tap g(d) has the same float value wherever it is used: that is what makes Aᵀ1 = 1 hold to
// rounding and the fast blur reproduce the exact one when every σ lies on a level.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/simd.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// Largest blur σ (pixels) the blur operators accept. Far beyond any real defocus (the default
/// scene has σ ≤ 3); a larger value is taken to be a unit error rather than a scene.
inline constexpr double max_blur_sigma = 1000.0;

namespace detail {

inline constexpr std::size_t float_lanes = simd::width<float>;

inline constexpr std::size_t round_up_lanes(std::size_t n) { return (n + float_lanes - 1) / float_lanes * float_lanes; }

/// Window radius r = ceil(3σ), 0 for σ = 0 (σ already validated).
inline int blur_radius(float s) { return s > 0.0f ? static_cast<int>(std::ceil(3.0 * static_cast<double>(s))) : 0; }

/// 1/σ as float, capped so that 0·(1/σ) stays 0 (σ = 0 or subnormal): the centre tap is then
/// exp(0) = 1 and every other tap exp(−∞) = 0, i.e. the identity.
inline float inverse_sigma(float s) { return s > 0.0f ? static_cast<float>(std::min(1.0 / static_cast<double>(s), 1e30)) : 1e30f; }

/// w[t] = exp(−½((d0+t)/σ)²) for t < n, then zeros up to round_up_lanes(n). `w` must hold
/// round_up_lanes(n) floats. Lane-wise, so a tap's value does not depend on d0 or n.
inline void gaussian_taps(float inv_s, std::ptrdiff_t d0, std::size_t n, float* w) {
    alignas(64) static constexpr float iota[64] = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 14, 15,
                                                   16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31,
                                                   32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47,
                                                   48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63};
    static_assert(float_lanes <= 64);
    const simd::vec<float> lane = simd::load_aligned(iota);
    const simd::vec<float> is = simd::broadcast(inv_s);
    const simd::vec<float> minus_half = simd::broadcast(-0.5f);
    for (std::size_t t = 0; t < n; t += float_lanes) {
        const simd::vec<float> u = (simd::broadcast(static_cast<float>(d0 + static_cast<std::ptrdiff_t>(t))) + lane) * is;
        simd::store(w + t, simd::exp(minus_half * u * u));
    }
    for (std::size_t t = n; t < round_up_lanes(n); ++t) w[t] = 0.0f;
}

/// The taps of the last window asked for, recomputed only when (1/σ, d0, n) changes: neighbouring
/// pixels of a smooth or 8-bit-derived σ-map mostly share their window, so most lookups are free.
class TapCache {
public:
    explicit TapCache(std::size_t max_n) : w_(round_up_lanes(std::max<std::size_t>(max_n, 1))) {}
    const float* get(float inv_s, std::ptrdiff_t d0, std::size_t n) {
        if (!valid_ || inv_s != inv_s_ || d0 != d0_ || n != n_) {
            gaussian_taps(inv_s, d0, n, w_.data());
            inv_s_ = inv_s;
            d0_ = d0;
            n_ = n;
            valid_ = true;
            sum_ = -1.0;
        }
        return w_.data();
    }
    /// Sum of the current taps in double (the last get()'s window).
    double sum() {
        if (sum_ < 0.0) {
            sum_ = 0.0;
            for (std::size_t t = 0; t < n_; ++t) sum_ += static_cast<double>(w_[t]);
        }
        return sum_;
    }

private:
    std::vector<float> w_;
    float inv_s_ = 0.0f;
    std::ptrdiff_t d0_ = 0;
    std::size_t n_ = 0;
    bool valid_ = false;
    double sum_ = -1.0;
};

/// Sum of the taps in double (the normalisers Z), in a fixed order.
inline double sum_taps(const float* w, std::size_t n) {
    double z = 0.0;
    for (std::size_t t = 0; t < n; ++t) z += static_cast<double>(w[t]);
    return z;
}

inline std::string pixel_position(std::size_t i, std::size_t width) {
    return "row " + std::to_string(i / width) + ", column " + std::to_string(i % width);
}

/// Throws unless every σ is finite, ≥ 0 and ≤ max_blur_sigma (std::domain_error), and the map is
/// non-empty (std::invalid_argument).
inline void validate_sigma_map(const Image& sigma, const std::string& what) {
    if (sigma.empty()) throw std::invalid_argument("prodeb: " + what + ": the sigma map is empty");
    check_finite(sigma, what + ": sigma map");
    for (std::size_t i = 0; i < sigma.size(); ++i) {
        const float s = sigma[i];
        if (s < 0.0f)
            throw std::domain_error("prodeb: " + what + ": sigma map has a negative value (" + std::to_string(s) + ") at " +
                                    pixel_position(i, sigma.width()));
        if (static_cast<double>(s) > max_blur_sigma)
            throw std::domain_error("prodeb: " + what + ": sigma map value " + std::to_string(s) + " at " + pixel_position(i, sigma.width()) +
                                    " exceeds the maximum blur sigma " + std::to_string(max_blur_sigma) + " px");
    }
}

/// The in-image part of the square window of radius r around source (i, j) of an h×w image: rows
/// [r0, r1], columns [c0, c1] (shared by every exact blur).
struct BlurWindow {
    std::size_t r0, r1, c0, c1;
    std::size_t nrows() const { return r1 - r0 + 1; }
    std::size_t ncols() const { return c1 - c0 + 1; }
    std::ptrdiff_t row_d0(std::size_t i) const { return static_cast<std::ptrdiff_t>(r0) - static_cast<std::ptrdiff_t>(i); }
    std::ptrdiff_t col_d0(std::size_t j) const { return static_cast<std::ptrdiff_t>(c0) - static_cast<std::ptrdiff_t>(j); }
    // Row and column taps coincide (e.g. away from the borders): one tap vector serves both.
    bool square(std::size_t i, std::size_t j) const { return row_d0(i) == col_d0(j) && nrows() == ncols(); }
};
inline BlurWindow blur_window(std::size_t i, std::size_t j, int r, std::size_t h, std::size_t w) {
    const std::size_t ru = static_cast<std::size_t>(r);
    return {i > ru ? i - ru : 0, std::min(h - 1, i + ru), j > ru ? j - ru : 0, std::min(w - 1, j + ru)};
}

// dst = src ⊙ scale (a row of A·diag(scale)), or a plain copy without a scale; src may alias dst.
inline void copy_scaled(const float* src, const float* scale, float* dst, std::size_t n) {
    if (scale)
        for (std::size_t k = 0; k < n; ++k) dst[k] = src[k] * scale[k];
    else
        std::memmove(dst, src, n * sizeof(float));
}

/// Throws std::invalid_argument unless img has extent e.
inline void require_extent(const Image& img, Extent e, const std::string& what) {
    if (img.height() != e.h || img.width() != e.w)
        throw std::invalid_argument("prodeb: " + what + ": image is " + to_string(img.extent()) +
                                    ", the operator is " + to_string(e));
}

/// Makes out an h×w image (keeps its buffer when it already has that size).
inline void ensure_extent(Image& out, Extent e) {
    if (out.height() != e.h || out.width() != e.w) out.resize(e.h, e.w);
}

/// Splits rows [0, h) into `parts` contiguous bands of about equal cost (prefix[i] = cost of rows
/// < i, prefix.size() = h+1). Band boundaries depend on the costs and the part count only.
inline std::size_t band_boundary(const std::vector<double>& prefix, std::size_t part, std::size_t parts) {
    const std::size_t h = prefix.size() - 1;
    if (part == 0) return 0;
    if (part >= parts) return h;
    const double target = prefix[h] * static_cast<double>(part) / static_cast<double>(parts);
    return static_cast<std::size_t>(std::lower_bound(prefix.begin(), prefix.end(), target) - prefix.begin());
}

}  // namespace detail
PRODEB_END_NAMESPACE
