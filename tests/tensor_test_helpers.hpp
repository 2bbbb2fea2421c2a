// SPDX-License-Identifier: MIT
// Helpers shared by the kernel and layer suites: random tensors and the halo invariant.
// Include it after prodeb's header (the modular or the single one: the single-header suite uses it too).
#pragma once

#include <cstdint>
#include <random>

namespace test_helpers {

/// Uniform values in [lo, hi) in the interior of t (the halo stays zero).
template <std::size_t C, class T>
void randomise(prodeb::Tensor<C, T>& t, std::uint64_t seed, double lo = -1, double hi = 1) {
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<double> u(lo, hi);
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < t.height(); ++y)
            for (std::size_t x = 0; x < t.width(); ++x) t(c, y, x) = static_cast<T>(u(g));
}
/// Uniform values in [-scale, scale) in a span (weights, biases).
template <class Span>
void randomise(Span s, std::uint64_t seed, double scale) {
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<double> u(-scale, scale);
    for (auto& v : s) v = static_cast<typename Span::value_type>(u(g));
}
/// Whether every element outside the interior (halo rows, pad columns) is zero.
template <std::size_t C, class T>
bool halo_is_zero(const prodeb::Tensor<C, T>& t) {
    using prodeb::Layout;
    auto v = t.view();
    for (std::size_t c = 0; c < C; ++c)
        for (std::ptrdiff_t y = -1; y <= static_cast<std::ptrdiff_t>(t.height()); ++y) {
            const T* r = v.row(c, y) - Layout<T>::pad;
            for (std::size_t x = 0; x < v.stride(); ++x) {
                const bool inside = y >= 0 && y < static_cast<std::ptrdiff_t>(t.height()) && x >= Layout<T>::pad &&
                                    x < Layout<T>::pad + t.width();
                if (!inside && r[x] != T(0)) return false;
            }
        }
    return true;
}

}  // namespace test_helpers
