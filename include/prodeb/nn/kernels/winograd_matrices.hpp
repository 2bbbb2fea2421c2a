// SPDX-License-Identifier: MIT
// prodeb — the one-dimensional Winograd (Toom–Cook) transforms F(m, 3), derived from their
// interpolation points at compile time in double precision (not tabulated by hand).
//
// For the correlation y_i = Σ_k g_k·d_{i+k} (i < m, k < 3, d of length n = m + 2):
//     y = Aᵀ [ (G g) ⊙ (Bᵀ d) ]
// It is the transpose of the Toom–Cook product of two polynomials evaluated at the points
// a_0 … a_{n−2} and ∞:
//     Aᵀ[i][j] = a_j^i,                Aᵀ[i][n−1] = [i = m−1]        (evaluation, transposed)
//     G[j][k]  = a_j^k / f_j,          G[n−1][k]  = [k = 2],   f_j = Π_{l≠j} (a_j − a_l)
//     Bᵀ[j][·] = coefficients of Π_{l≠j} (x − a_l),   Bᵀ[n−1][·] = those of Π_l (x − a_l)
// (the Lagrange denominators f_j are moved into G so that Bᵀ stays integral where it can).
// Points: F(2,3) 0, ±1; F(4,3) 0, ±1, ±2; F(6,3) 0, ±1, ±2, ±1/2 — the usual choices, which
// keep the coefficients small and so the float error low. tests/test_winograd.cpp checks the
// identity above in double for every m.
#pragma once

#include "prodeb/config.hpp"

#include <array>

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

template <int M>
struct WinogradF3Matrices {
    static constexpr int m = M, n = M + 2;
    double AT[M][M + 2]{};
    double G[M + 2][3]{};
    double BT[M + 2][M + 2]{};
};

namespace detail {
template <int M>
constexpr std::array<double, M + 1> winograd_points() {
    static_assert(M == 2 || M == 4 || M == 6, "prodeb: Winograd F(m, 3) is provided for m = 2, 4, 6");
    if constexpr (M == 2) return {0.0, 1.0, -1.0};
    else if constexpr (M == 4) return {0.0, 1.0, -1.0, 2.0, -2.0};
    else return {0.0, 1.0, -1.0, 2.0, -2.0, 0.5, -0.5};
}

/// Coefficients (constant term first) of Π_{l ≠ skip} (x − a_l) over the finite points.
template <int M>
constexpr std::array<double, M + 2> product_polynomial(const std::array<double, M + 1>& a, int skip) {
    std::array<double, M + 2> c{};
    c[0] = 1.0;
    int degree = 0;
    for (int l = 0; l < M + 1; ++l) {
        if (l == skip) continue;
        ++degree;
        for (int k = degree; k >= 0; --k) c[static_cast<std::size_t>(k)] = (k > 0 ? c[static_cast<std::size_t>(k - 1)] : 0.0) - a[static_cast<std::size_t>(l)] * c[static_cast<std::size_t>(k)];
    }
    return c;
}
}  // namespace detail

template <int M>
constexpr WinogradF3Matrices<M> make_winograd_f3() {
    constexpr int n = M + 2;
    const auto a = detail::winograd_points<M>();
    WinogradF3Matrices<M> w{};
    for (int i = 0; i < M; ++i) {
        for (int j = 0; j < n - 1; ++j) {
            double p = 1.0;
            for (int e = 0; e < i; ++e) p *= a[static_cast<std::size_t>(j)];
            w.AT[i][j] = p;
        }
        w.AT[i][n - 1] = (i == M - 1) ? 1.0 : 0.0;
    }
    for (int j = 0; j < n - 1; ++j) {
        double f = 1.0;
        for (int l = 0; l < n - 1; ++l)
            if (l != j) f *= a[static_cast<std::size_t>(j)] - a[static_cast<std::size_t>(l)];
        double p = 1.0;
        for (int k = 0; k < 3; ++k) {
            w.G[j][k] = p / f;
            p *= a[static_cast<std::size_t>(j)];
        }
        const auto c = detail::product_polynomial<M>(a, j);
        for (int l = 0; l < n; ++l) w.BT[j][l] = c[static_cast<std::size_t>(l)];
    }
    for (int k = 0; k < 3; ++k) w.G[n - 1][k] = (k == 2) ? 1.0 : 0.0;
    const auto c = detail::product_polynomial<M>(a, -1);
    for (int l = 0; l < n; ++l) w.BT[n - 1][l] = c[static_cast<std::size_t>(l)];
    return w;
}

/// The transforms of F(M, 3), as compile-time constants.
template <int M>
inline constexpr WinogradF3Matrices<M> winograd_f3 = make_winograd_f3<M>();

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
