// SPDX-License-Identifier: MIT
// prodeb — additive Gaussian camera noise n ~ N(0, σn²) (docs/design.md §3). Results are not clipped.
//
// Counter-based: the normal deviate of pixel i depends only on (seed, i) — a SplitMix64 hash of the
// pair index feeds one Box–Muller transform for pixels 2m and 2m+1 — so the noise is reproducible,
// independent of the thread count and identical across standard libraries (std::normal_distribution
// is not).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/thread_pool.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE

namespace detail {
inline std::uint64_t splitmix64(std::uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/// The pair of standard normal deviates for pixels 2m and 2m+1.
inline void normal_pair(std::uint64_t seed, std::uint64_t m, double& n0, double& n1) {
    const std::uint64_t key = splitmix64(seed ^ 0xD1B54A32D192ED03ull);
    const std::uint64_t a = splitmix64(key + 2 * m), b = splitmix64(key + 2 * m + 1);
    const double u1 = (static_cast<double>(a >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    const double u2 = static_cast<double>(b >> 11) * 0x1.0p-53;          // [0, 1)
    const double rad = std::sqrt(-2.0 * std::log(u1));
    constexpr double two_pi = 6.283185307179586476925286766559;
    n0 = rad * std::cos(two_pi * u2);
    n1 = rad * std::sin(two_pi * u2);
}

template <class SigmaAt>
void add_noise_impl(Image& img, std::uint64_t seed, SigmaAt sigma_at) {
    const std::size_t n = img.size();
    const std::size_t pairs = (n + 1) / 2;
    parallel_for(pairs, [&](std::size_t b, std::size_t e) {
        for (std::size_t m = b; m < e; ++m) {
            double n0, n1;
            normal_pair(seed, m, n0, n1);
            img[2 * m] += static_cast<float>(sigma_at(2 * m) * n0);
            if (2 * m + 1 < n) img[2 * m + 1] += static_cast<float>(sigma_at(2 * m + 1) * n1);
        }
    });
}
}  // namespace detail

/// img += σn·N(0,1) per pixel (σn finite and ≥ 0, else std::invalid_argument).
inline void add_gaussian_noise(Image& img, double sigma_n, std::uint64_t seed) {
    if (!std::isfinite(sigma_n) || sigma_n < 0.0)
        throw std::invalid_argument("prodeb: add_gaussian_noise: noise sigma " + std::to_string(sigma_n) + " must be finite and >= 0");
    if (sigma_n == 0.0 || img.empty()) return;
    detail::add_noise_impl(img, seed, [sigma_n](std::size_t) { return sigma_n; });
}

/// img += σn(i)·N(0,1) with a per-pixel σn map (same size; finite and ≥ 0, else
/// std::invalid_argument / std::domain_error). The deviates are those of the scalar overload, so a
/// constant map gives the same result as the same σn passed as a scalar.
inline void add_gaussian_noise(Image& img, const Image& sigma_n_map, std::uint64_t seed) {
    require_same_size(img, sigma_n_map, "add_gaussian_noise");
    check_finite(sigma_n_map, "add_gaussian_noise: noise sigma map");
    for (std::size_t i = 0; i < sigma_n_map.size(); ++i)
        if (sigma_n_map[i] < 0.0f)
            throw std::domain_error("prodeb: add_gaussian_noise: noise sigma map has a negative value at row " + std::to_string(i / img.width()) +
                                    ", column " + std::to_string(i % img.width()));
    if (img.empty()) return;
    detail::add_noise_impl(img, seed, [&sigma_n_map](std::size_t i) { return static_cast<double>(sigma_n_map[i]); });
}

PRODEB_END_NAMESPACE
