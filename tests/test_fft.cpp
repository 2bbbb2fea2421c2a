// SPDX-License-Identifier: MIT
// FFT plans against a naive O(n²) DFT in double, plus round trip, Parseval, linearity, batching,
// 2-D and the real-input convenience. Tolerances: relative L2 error < 1e-12 (double), < 1e-5 (float).
#include <doctest/doctest.h>

#include "prodeb/prodeb.hpp"

#include <cmath>
#include <complex>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace test_fft {  // one namespace per file: the suite is built as a unity build

namespace {

using cd = std::complex<double>;

constexpr double tol_double = 1e-12;
constexpr double tol_float = 1e-5;

template <class T>
constexpr double tol() { return std::is_same_v<T, float> ? tol_float : tol_double; }

// Deterministic, library-independent uniform numbers in [-1, 1).
struct Rng {
    std::uint64_t s;
    double next() {
        s += 0x9E3779B97F4A7C15ull;
        std::uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) * (2.0 / 9007199254740992.0) - 1.0;
    }
};

template <class T>
std::vector<std::complex<T>> random_signal(std::size_t n, std::uint64_t seed) {
    Rng r{seed};
    std::vector<std::complex<T>> x(n);
    for (auto& v : x) {
        const double re = r.next(), im = r.next();
        v = {static_cast<T>(re), static_cast<T>(im)};
    }
    return x;
}

// exp(sign·2πi·k/n) with k reduced exactly.
cd root(std::uint64_t k, std::uint64_t n, int sign) {
    const double a = 2.0 * 3.14159265358979323846 * static_cast<double>(k % n) / static_cast<double>(n);
    return {std::cos(a), sign * std::sin(a)};
}

// Naive DFT in double: sign −1 forward (unscaled), +1 inverse (scaled by 1/n).
template <class T>
std::vector<cd> naive_dft(const std::vector<std::complex<T>>& x, int sign) {
    const std::size_t n = x.size();
    std::vector<cd> X(n);
    for (std::size_t k = 0; k < n; ++k) {
        cd s = 0;
        for (std::size_t j = 0; j < n; ++j) s += cd(x[j]) * root(std::uint64_t(j) * k, n, sign);
        X[k] = sign > 0 ? s / static_cast<double>(n) : s;
    }
    return X;
}

// Naive 2-D DFT (rows×cols, row-major) in double, directly from the double sum.
template <class T>
std::vector<cd> naive_dft2(const std::vector<std::complex<T>>& x, std::size_t rows, std::size_t cols, int sign) {
    std::vector<cd> X(rows * cols), wr(rows), wc(cols);
    for (std::size_t k = 0; k < rows; ++k) wr[k] = root(k, rows, sign);
    for (std::size_t k = 0; k < cols; ++k) wc[k] = root(k, cols, sign);
    for (std::size_t u = 0; u < rows; ++u)
        for (std::size_t v = 0; v < cols; ++v) {
            cd s = 0;
            for (std::size_t r = 0; r < rows; ++r)
                for (std::size_t c = 0; c < cols; ++c) s += cd(x[r * cols + c]) * wr[(r * u) % rows] * wc[(c * v) % cols];
            X[u * cols + v] = sign > 0 ? s / static_cast<double>(rows * cols) : s;
        }
    return X;
}

// ‖a − b‖₂ / ‖b‖₂ (b ≠ 0).
template <class A, class B>
double rel_l2(const std::vector<A>& a, const std::vector<B>& b) {
    REQUIRE(a.size() == b.size());
    double num = 0, den = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        num += std::norm(cd(a[i]) - cd(b[i]));
        den += std::norm(cd(b[i]));
    }
    return std::sqrt(num / den);
}

template <class T>
void check_against_naive(std::size_t n) {
    CAPTURE(n);
    const prodeb::FftPlan<T> plan(n);
    const auto x = random_signal<T>(n, 1000 + n);
    CHECK(rel_l2(plan.forward(x), naive_dft(x, -1)) < tol<T>());
    CHECK(rel_l2(plan.inverse(x), naive_dft(x, +1)) < tol<T>());
}

}  // namespace

TEST_CASE("fft: forward and inverse match a naive DFT for every length 1..64") {
    for (std::size_t n = 1; n <= 64; ++n) {
        check_against_naive<double>(n);
        check_against_naive<float>(n);
    }
}

TEST_CASE("fft: larger lengths, mixed radix and Bluestein, match a naive DFT") {
    // 100 = 4·5²; 243 = 3⁵; 1000 = 2³·5³; 1001 = 7·11·13; 74 = 2·37, 97 and 1009 prime (Bluestein).
    for (std::size_t n : {74u, 97u, 100u, 128u, 243u, 256u, 1000u, 1001u, 1009u}) {
        check_against_naive<double>(n);
        check_against_naive<float>(n);
    }
}

TEST_CASE("fft: factorisation picks the radix passes or Bluestein") {
    for (std::size_t n : {1u, 2u, 3u, 4u, 5u, 7u, 11u, 13u, 60u, 243u, 1000u, 1001u}) {
        const prodeb::FftPlan<double> p(n);
        CAPTURE(n);
        CHECK_FALSE(p.uses_bluestein());
        std::size_t prod = 1;
        for (std::size_t f : p.factors()) prod *= f;
        CHECK(prod == n);
    }
    for (std::size_t n : {17u, 34u, 74u, 97u, 1009u}) {
        CAPTURE(n);
        CHECK(prodeb::FftPlan<double>(n).uses_bluestein());
    }
    CHECK(prodeb::FftPlan<double>(64).factors() == std::vector<std::size_t>{4, 4, 4});
}

TEST_CASE("fft: known transforms (delta, constant, pure tone)") {
    const std::size_t n = 12;
    const prodeb::FftPlan<double> p(n);
    std::vector<cd> delta(n, 0.0);
    delta[0] = 1.0;
    for (const cd& v : p.forward(delta)) CHECK(std::abs(v - cd(1.0)) < 1e-15);
    const auto c = p.forward(std::vector<cd>(n, cd(1.0)));
    CHECK(std::abs(c[0] - cd(double(n))) < 1e-13);
    for (std::size_t k = 1; k < n; ++k) CHECK(std::abs(c[k]) < 1e-13);
    std::vector<cd> tone(n);
    for (std::size_t j = 0; j < n; ++j) tone[j] = root(3 * j, n, +1);  // exp(+2πi·3j/n) → n at bin 3
    const auto t = p.forward(tone);
    for (std::size_t k = 0; k < n; ++k) CHECK(std::abs(t[k] - cd(k == 3 ? double(n) : 0.0)) < 1e-12);
}

TEST_CASE("fft: round trip, Parseval and linearity") {
    std::vector<std::size_t> sizes;
    for (std::size_t n = 1; n <= 64; ++n) sizes.push_back(n);
    for (std::size_t n : {100u, 128u, 243u, 256u, 1000u, 1009u, 4096u}) sizes.push_back(n);
    for (std::size_t n : sizes) {
        CAPTURE(n);
        const prodeb::FftPlan<double> p(n);
        const auto x = random_signal<double>(n, 7 * n + 1);
        const auto y = random_signal<double>(n, 9 * n + 2);
        const auto X = p.forward(x);
        CHECK(rel_l2(p.inverse(X), x) < tol_double);

        double ex = 0, eX = 0;
        for (std::size_t i = 0; i < n; ++i) { ex += std::norm(x[i]); eX += std::norm(X[i]); }
        CHECK(std::abs(ex - eX / double(n)) / ex < tol_double);

        const cd alpha(0.7, -1.3), beta(-2.1, 0.4);
        std::vector<cd> comb(n), expect(n);
        const auto Y = p.forward(y);
        for (std::size_t i = 0; i < n; ++i) { comb[i] = alpha * x[i] + beta * y[i]; expect[i] = alpha * X[i] + beta * Y[i]; }
        CHECK(rel_l2(p.forward(comb), expect) < tol_double);

        const prodeb::FftPlan<float> pf(n);
        const auto xf = random_signal<float>(n, 5 * n + 3);
        CHECK(rel_l2(pf.inverse(pf.forward(xf)), xf) < tol_float);
    }
}

TEST_CASE("fft: interleaved batches equal separate transforms") {
    for (std::size_t n : {1u, 8u, 12u, 15u, 49u, 17u, 100u}) {
        CAPTURE(n);
        const prodeb::FftPlan<double> p(n);
        const std::size_t count = 5;
        std::vector<std::vector<cd>> sig;
        std::vector<cd> batch(n * count);
        for (std::size_t b = 0; b < count; ++b) {
            sig.push_back(random_signal<double>(n, 100 * n + b));
            for (std::size_t e = 0; e < n; ++e) batch[e * count + b] = sig[b][e];
        }
        std::vector<cd> scratch(p.scratch_size(count));
        auto fwd = batch;
        p.forward(fwd.data(), scratch.data(), count);
        auto inv = fwd;
        p.inverse(inv.data(), scratch.data(), count);
        for (std::size_t b = 0; b < count; ++b) {
            std::vector<cd> got(n);
            for (std::size_t e = 0; e < n; ++e) got[e] = fwd[e * count + b];
            CHECK(rel_l2(got, naive_dft(sig[b], -1)) < tol_double);
        }
        CHECK(rel_l2(inv, batch) < tol_double);
    }
}

TEST_CASE("fft: 2-D transforms match a naive 2-D DFT on square and non-square sizes") {
    const std::size_t dims[][2] = {{1, 1}, {1, 7}, {7, 1}, {3, 5}, {4, 4}, {16, 12}, {17, 31}, {12, 64}, {37, 53}, {64, 48}};
    for (const auto& d : dims) {
        const std::size_t rows = d[0], cols = d[1];
        CAPTURE(rows);
        CAPTURE(cols);
        const prodeb::FftPlan2D<double> p(rows, cols);
        const auto x = random_signal<double>(rows * cols, rows * 1000 + cols);
        const auto X = p.forward(x);
        CHECK(rel_l2(X, naive_dft2(x, rows, cols, -1)) < tol_double);
        CHECK(rel_l2(p.inverse(x), naive_dft2(x, rows, cols, +1)) < tol_double);
        CHECK(rel_l2(p.inverse(X), x) < tol_double);

        const prodeb::FftPlan2D<float> pf(rows, cols);
        const auto xf = random_signal<float>(rows * cols, rows * 1000 + cols + 1);
        CHECK(rel_l2(pf.forward(xf), naive_dft2(xf, rows, cols, -1)) < tol_float);
        CHECK(rel_l2(pf.inverse(pf.forward(xf)), xf) < tol_float);
    }
}

TEST_CASE("fft: real-input convenience gives a Hermitian spectrum and round-trips") {
    for (std::size_t n : {1u, 2u, 9u, 16u, 31u, 100u}) {
        CAPTURE(n);
        const prodeb::FftPlan<double> p(n);
        Rng r{n};
        std::vector<double> x(n);
        for (auto& v : x) v = r.next();
        const auto X = p.forward_real(x);
        CHECK(rel_l2(X, naive_dft(std::vector<cd>(x.begin(), x.end()), -1)) < tol_double);
        for (std::size_t k = 1; k < n; ++k) CHECK(std::abs(X[n - k] - std::conj(X[k])) < 1e-12 * double(n));
        CHECK(rel_l2(p.inverse_real(X), x) < tol_double);
    }
    const prodeb::FftPlan2D<float> p2(6, 10);
    Rng r{42};
    std::vector<float> img(60);
    for (auto& v : img) v = static_cast<float>(r.next());
    const auto F = p2.forward_real(img);
    for (std::size_t u = 0; u < 6; ++u)
        for (std::size_t v = 0; v < 10; ++v)
            CHECK(std::abs(F[((6 - u) % 6) * 10 + (10 - v) % 10] - std::conj(F[u * 10 + v])) < 1e-5f);
    CHECK(rel_l2(p2.inverse_real(F), img) < tol_float);
}

TEST_CASE("fft: one plan shared by threads gives the serial results") {
    const prodeb::FftPlan2D<double> p(24, 20);
    const std::size_t jobs = 16;
    std::vector<std::vector<cd>> in(jobs), out(jobs);
    for (std::size_t j = 0; j < jobs; ++j) in[j] = random_signal<double>(p.size(), j + 1);
    prodeb::set_num_threads(2);
    prodeb::parallel_for(jobs, [&](std::size_t b, std::size_t e) {
        std::vector<cd> scratch(p.scratch_size());
        for (std::size_t j = b; j < e; ++j) {
            out[j] = in[j];
            p.forward(out[j].data(), scratch.data());
        }
    });
    prodeb::set_num_threads(0);
    for (std::size_t j = 0; j < jobs; ++j) CHECK(out[j] == p.forward(in[j]));
}

TEST_CASE("fft: invalid lengths and size mismatches throw") {
    CHECK_THROWS_AS(prodeb::FftPlan<double>(0), std::invalid_argument);
    CHECK_THROWS_AS(prodeb::FftPlan2D<float>(0, 4), std::invalid_argument);
    CHECK_THROWS_AS(prodeb::FftPlan2D<float>(4, 0), std::invalid_argument);
    CHECK_THROWS_AS(prodeb::FftPlan<double>((std::size_t(1) << 31) + 1), std::invalid_argument);
    const prodeb::FftPlan<double> p(8);
    CHECK_THROWS_AS(p.forward(std::vector<cd>(7)), std::invalid_argument);
    CHECK_THROWS_AS(p.forward_real(std::vector<double>(9)), std::invalid_argument);
    const prodeb::FftPlan2D<double> p2(3, 4);
    CHECK_THROWS_AS(p2.inverse(std::vector<cd>(11)), std::invalid_argument);
}
}  // namespace test_fft
