// SPDX-License-Identifier: MIT
// Tests of the exact spatially varying blur (SpatialBlur) and its K-level approximation
// (FastSpatialBlur), docs/design.md §3. Optimised code is checked against a plain double-precision
// transcription of the scatter loop.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>
#include <vector>

namespace test_blur {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using test_helpers::max_abs_diff;
using test_helpers::random_image;
using test_helpers::uniform01;

// A smooth σ-map spanning exactly [0, smax] (plateaus at both ends).
Image smooth_sigma(std::size_t h, std::size_t w, float smax) {
    Image s(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double f = 0.5 + 0.35 * std::sin(6.0 * static_cast<double>(i) / static_cast<double>(h) + 0.5) +
                             0.25 * std::cos(5.0 * static_cast<double>(j) / static_cast<double>(w));
            s(i, j) = static_cast<float>(std::clamp(1.2 * f - 0.1, 0.0, 1.0) * smax);
        }
    return s;
}

// docs/design.md §3 verbatim, in double: source y with s = σ(y) sends x(y)·g(di)g(dj)/Z(y) to y+(di,dj),
// g(d) = exp(−d²/2s²), |di|,|dj| ≤ ceil(3s), outside destinations dropped, Z over the in-image part.
// adjoint = true gives the gather form out(y) = Σ g(di)g(dj)/Z(y)·u(y+(di,dj)).
std::vector<double> reference(const Image& sigma, const Image& x, bool adjoint) {
    const long H = static_cast<long>(sigma.height()), W = static_cast<long>(sigma.width());
    std::vector<double> out(sigma.size(), 0.0);
    for (long i = 0; i < H; ++i)
        for (long j = 0; j < W; ++j) {
            const double s = sigma(static_cast<std::size_t>(i), static_cast<std::size_t>(j));
            const std::size_t y = static_cast<std::size_t>(i * W + j);
            if (s == 0.0) {
                out[y] += x[y];
                continue;
            }
            const long r = static_cast<long>(std::ceil(3.0 * s));
            auto g = [s](long d) { return std::exp(-static_cast<double>(d * d) / (2.0 * s * s)); };
            double z = 0.0;
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj)
                    if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W) z += g(di) * g(dj);
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj) {
                    if (i + di < 0 || i + di >= H || j + dj < 0 || j + dj >= W) continue;
                    const std::size_t p = static_cast<std::size_t>((i + di) * W + j + dj);
                    const double wgt = g(di) * g(dj) / z;
                    if (adjoint)
                        out[y] += wgt * x[p];
                    else
                        out[p] += wgt * x[y];
                }
        }
    return out;
}

double dot(const Image& a, const Image& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += static_cast<double>(a[i]) * b[i];
    return s;
}
bool bit_identical(const Image& a, const Image& b) {
    return a.height() == b.height() && a.width() == b.width() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Relative mismatch of ⟨A x, y⟩ and ⟨x, Aᵀ y⟩.
template <class Op>
double adjoint_mismatch(const Op& op, const Image& x, const Image& y) {
    const double lhs = dot(op.apply(x), y), rhs = dot(x, op.adjoint(y));
    return std::fabs(lhs - rhs) / std::max(std::fabs(lhs), 1e-30);
}

struct ThreadCountGuard {
    std::size_t saved = num_threads();
    ~ThreadCountGuard() { set_num_threads(saved); }
};

}  // namespace

TEST_CASE("blur: exact operator matches the scalar scatter reference (awkward sizes)") {
    struct Case { std::size_t h, w; float smax; };
    for (Case c : {Case{1, 1, 3}, Case{5, 7, 3}, Case{17, 3, 3}, Case{64, 48, 3}, Case{1, 37, 3}, Case{29, 1, 3}, Case{17, 3, 9}, Case{23, 19, 20}}) {
        CAPTURE(c.h);
        CAPTURE(c.w);
        CAPTURE(c.smax);
        Image sigma = random_image(c.h, c.w, 11 + static_cast<std::uint32_t>(c.h * 131 + c.w), 0.0f, c.smax);
        if (sigma.size() > 3) sigma[1] = 0.0f;  // a σ = 0 source among blurred ones
        const Image x = random_image(c.h, c.w, 7), u = random_image(c.h, c.w, 8, -1.0f, 1.0f);
        const SpatialBlur A(sigma);
        CHECK(max_abs_diff(A.apply(x), reference(sigma, x, false)) < 1e-5);
        CHECK(max_abs_diff(A.adjoint(u), reference(sigma, u, true)) < 1e-5);
    }
}

TEST_CASE("blur: dot-product adjoint test for random sigma maps") {
    struct Case { std::size_t h, w; float smax; std::uint32_t seed; };
    for (Case c : {Case{32, 40, 3, 1}, Case{31, 17, 0.5f, 2}, Case{40, 30, 20, 3}, Case{1, 50, 4, 4}, Case{50, 1, 4, 5}, Case{3, 2, 10, 6}}) {
        CAPTURE(c.seed);
        const Image sigma = random_image(c.h, c.w, c.seed, 0.0f, c.smax);
        const SpatialBlur A(sigma);
        const Image x = random_image(c.h, c.w, 100 + c.seed, -1.0f, 1.0f), y = random_image(c.h, c.w, 200 + c.seed, -1.0f, 1.0f);
        CHECK(adjoint_mismatch(A, x, y) < 1e-5);
        const Image xp = random_image(c.h, c.w, 300 + c.seed), yp = random_image(c.h, c.w, 400 + c.seed);
        CHECK(adjoint_mismatch(A, xp, yp) < 1e-5);
    }
}

TEST_CASE("blur: every source keeps its energy (A^T 1 = 1, sum of A x = sum of x)") {
    for (auto [h, w, smax] : {std::tuple<std::size_t, std::size_t, float>{32, 24, 3}, {7, 5, 20}, {1, 9, 6}, {9, 1, 6}, {64, 64, 1}}) {
        const Image sigma = random_image(h, w, static_cast<std::uint32_t>(h + w), 0.0f, smax);
        const SpatialBlur A(sigma);
        const Image at1 = A.adjoint(Image(h, w, 1.0f));
        for (std::size_t i = 0; i < at1.size(); ++i) REQUIRE(std::fabs(at1[i] - 1.0f) < 1e-6);
        const Image x = random_image(h, w, 5);
        const Image ax = A.apply(x);
        double sx = 0.0, sax = 0.0;
        for (std::size_t i = 0; i < x.size(); ++i) { sx += x[i]; sax += ax[i]; }
        CHECK(std::fabs(sx - sax) < 1e-5 * sx);
    }
}

TEST_CASE("blur: sigma = 0 is exactly the identity") {
    const Image x = random_image(13, 21, 3, -2.0f, 2.0f);
    const SpatialBlur A(Image(13, 21, 0.0f));
    CHECK(A.is_identity());
    CHECK(A.max_radius() == 0);
    CHECK(bit_identical(A.apply(x), x));
    CHECK(bit_identical(A.adjoint(x), x));
    // A σ = 0 source gathers only itself: Aᵀu equals u there exactly.
    Image sigma = random_image(13, 21, 4, 0.5f, 2.0f);
    sigma(6, 10) = 0.0f;
    const SpatialBlur B(sigma);
    CHECK_FALSE(B.is_identity());
    CHECK(B.adjoint(x)(6, 10) == x(6, 10));
    const FastSpatialBlur F(Image(13, 21, 0.0f), 4);
    CHECK(F.is_identity());
    CHECK(bit_identical(F.apply(x), x));
    CHECK(bit_identical(F.adjoint(x), x));
}

TEST_CASE("blur: constant sigma equals a plain separable Gaussian blur away from the borders") {
    for (float s : {0.7f, 1.0f, 2.5f}) {
        CAPTURE(s);
        const std::size_t h = 48, w = 40;
        const Image x = random_image(h, w, 21);
        const SpatialBlur A(Image(h, w, s));
        const long r = static_cast<long>(std::ceil(3.0 * s));
        std::vector<double> k(static_cast<std::size_t>(2 * r + 1));
        double z = 0.0;
        for (long d = -r; d <= r; ++d) z += k[static_cast<std::size_t>(d + r)] = std::exp(-0.5 * d * d / (static_cast<double>(s) * s));
        for (double& v : k) v /= z;
        const Image ax = A.apply(x), atx = A.adjoint(x);
        double worst = 0.0;
        // Destinations at least 2r from every border: all their sources have full windows.
        for (long i = 2 * r; i < static_cast<long>(h) - 2 * r; ++i)
            for (long j = 2 * r; j < static_cast<long>(w) - 2 * r; ++j) {
                double v = 0.0;
                for (long di = -r; di <= r; ++di)
                    for (long dj = -r; dj <= r; ++dj)
                        v += k[static_cast<std::size_t>(di + r)] * k[static_cast<std::size_t>(dj + r)] * x(static_cast<std::size_t>(i + di), static_cast<std::size_t>(j + dj));
                worst = std::max({worst, std::fabs(v - ax(static_cast<std::size_t>(i), static_cast<std::size_t>(j))),
                                  std::fabs(v - atx(static_cast<std::size_t>(i), static_cast<std::size_t>(j)))});
            }
        CHECK(worst < 1e-5);
    }
}

TEST_CASE("blur: images smaller than the kernel and thin images") {
    for (auto hw : {std::pair<std::size_t, std::size_t>{4, 5}, {1, 1}, {1, 6}, {6, 1}, {2, 2}}) {
        const std::size_t h = hw.first, w = hw.second;  // (clang 14 cannot capture bindings)
        CAPTURE(h);
        CAPTURE(w);
        const Image sigma = random_image(h, w, 9, 5.0f, 15.0f);  // windows far larger than the image
        const Image x = random_image(h, w, 10);
        const SpatialBlur A(sigma);
        CHECK(max_abs_diff(A.apply(x), reference(sigma, x, false)) < 1e-5);
        CHECK(max_abs_diff(A.adjoint(x), reference(sigma, x, true)) < 1e-5);
        const Image at1 = A.adjoint(Image(h, w, 1.0f));
        for (std::size_t i = 0; i < at1.size(); ++i) CHECK(std::fabs(at1[i] - 1.0f) < 1e-6);
        // The fast blur on a map it represents exactly (≤ K distinct values).
        Image two(h, w, 7.0f);
        two[0] = 2.0f;
        const FastSpatialBlur F(two, 4);
        CHECK(max_abs_diff(F.apply(x), reference(two, x, false)) < 1e-5);
        CHECK(max_abs_diff(F.adjoint(x), reference(two, x, true)) < 1e-5);
    }
}

TEST_CASE("blur: results are bit-identical for 1, 2 and 3 threads") {
    ThreadCountGuard guard;
    const Image sigma = smooth_sigma(67, 53, 3.0f);
    Image rough = random_image(67, 53, 31, 0.0f, 6.0f);
    const Image x = random_image(67, 53, 32), u = random_image(67, 53, 33, -1.0f, 1.0f);
    std::vector<Image> results[3];
    for (std::size_t t : {1, 2, 3}) {
        set_num_threads(t);
        const SpatialBlur A(sigma), B(rough);
        const FastSpatialBlur F(sigma, 8);
        std::vector<Image>& r = results[t - 1];
        r = {A.apply(x), A.adjoint(u), B.apply(x), B.adjoint(u), F.apply(x), F.adjoint(u)};
    }
    for (std::size_t t = 1; t < 3; ++t)
        for (std::size_t k = 0; k < results[0].size(); ++k) {
            CAPTURE(t);
            CAPTURE(k);
            CHECK(bit_identical(results[0][k], results[t][k]));
        }
}

TEST_CASE("blur: output may alias the input; a wrong-size output is resized") {
    const Image sigma = random_image(20, 30, 41, 0.0f, 3.0f);
    const Image x = random_image(20, 30, 42);
    const SpatialBlur A(sigma);
    const FastSpatialBlur F(sigma, 6);
    const Image ax = A.apply(x), atx = A.adjoint(x), fx = F.apply(x), ftx = F.adjoint(x);
    Image y = x;
    A.apply(y, y);
    CHECK(bit_identical(y, ax));
    y = x;
    A.adjoint(y, y);
    CHECK(bit_identical(y, atx));
    y = x;
    F.apply(y, y);
    CHECK(bit_identical(y, fx));
    y = x;
    F.adjoint(y, y);
    CHECK(bit_identical(y, ftx));
    Image wrong(3, 4);
    A.apply(x, wrong);
    CHECK(bit_identical(wrong, ax));
    Image wrong2;
    F.adjoint(x, wrong2);
    CHECK(bit_identical(wrong2, ftx));
}

TEST_CASE("blur: invalid sigma maps and inputs are rejected") {
    Image sigma(6, 7, 1.0f);
    sigma(2, 3) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(SpatialBlur{sigma}, std::domain_error);
    CHECK_THROWS_AS(FastSpatialBlur(sigma, 4), std::domain_error);
    sigma(2, 3) = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(SpatialBlur{sigma}, std::domain_error);
    sigma(2, 3) = -0.5f;
    CHECK_THROWS_WITH_AS(SpatialBlur{sigma}, "prodeb: SpatialBlur: sigma map has a negative value (-0.500000) at row 2, column 3", std::domain_error);
    CHECK_THROWS_AS(FastSpatialBlur(sigma, 4), std::domain_error);
    sigma(2, 3) = static_cast<float>(SpatialBlur::max_sigma) * 1.01f;
    CHECK_THROWS_AS(SpatialBlur{sigma}, std::domain_error);
    CHECK_THROWS_AS(SpatialBlur{Image()}, std::invalid_argument);
    sigma(2, 3) = static_cast<float>(SpatialBlur::max_sigma);  // the largest accepted value
    CHECK_NOTHROW(SpatialBlur{sigma});
    sigma(2, 3) = 1.0f;
    const SpatialBlur A(sigma);
    Image out;
    CHECK_THROWS_AS(A.apply(Image(7, 6), out), std::invalid_argument);
    CHECK_THROWS_AS(A.adjoint(Image(6, 8), out), std::invalid_argument);
    CHECK_THROWS_AS(A.apply_and_scale(Image(6, 7), Image(6, 6), out), std::invalid_argument);
    Image bad(6, 7, 0.5f);
    bad(5, 6) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(A.apply(bad, out), std::domain_error);
    CHECK_THROWS_AS(A.adjoint(bad, out), std::domain_error);
    // Level counts.
    const Image smooth = smooth_sigma(8, 8, 3.0f);
    CHECK_THROWS_AS(FastSpatialBlur(smooth, 0), std::invalid_argument);
    CHECK_THROWS_AS(FastSpatialBlur(smooth, FastSpatialBlur::max_levels + 1), std::invalid_argument);
    CHECK_THROWS_AS(FastSpatialBlur(smooth, 1), std::invalid_argument);  // one level, varying σ
    CHECK_NOTHROW(FastSpatialBlur(Image(8, 8, 2.0f), 1));
    const FastSpatialBlur F(smooth, 4);
    CHECK_THROWS_AS(F.apply(Image(8, 9), out), std::invalid_argument);
    CHECK_THROWS_AS(F.adjoint(bad, out), std::invalid_argument);
}

TEST_CASE("fast blur: exact when every sigma lies on a level") {
    const std::size_t h = 37, w = 29;
    // Piecewise constant map with 5 distinct values (incl. 0 and a large σ), K = 5 and K = 8.
    const float values[5] = {0.0f, 0.4f, 1.3f, 2.0f, 7.5f};
    std::mt19937 g(5);
    Image sigma(h, w);
    for (std::size_t i = 0; i < sigma.size(); ++i) sigma[i] = values[g() % 5];
    const Image x = random_image(h, w, 51), u = random_image(h, w, 52, -1.0f, 1.0f);
    const SpatialBlur A(sigma);
    const Image ax = A.apply(x), atu = A.adjoint(u);
    for (int K : {5, 8}) {
        CAPTURE(K);
        const FastSpatialBlur F(sigma, K);
        CHECK(F.levels() == std::vector<float>(values, values + 5));
        CHECK(max_abs_diff(F.apply(x), ax) < 1e-5);
        CHECK(max_abs_diff(F.adjoint(u), atu) < 1e-5);
    }
    // A constant map with one level; and a smooth map quantised onto the levels a K = 13 blur chose.
    const Image c(h, w, 1.7f);
    CHECK(max_abs_diff(FastSpatialBlur(c, 1).apply(x), SpatialBlur(c).apply(x)) < 1e-5);
    const Image smooth = smooth_sigma(h, w, 3.0f);
    const std::vector<float> lv = FastSpatialBlur(smooth, 13).levels();
    REQUIRE(lv.size() == 13);
    CHECK(lv.front() == 0.0f);
    CHECK(lv.back() == 3.0f);
    CHECK(std::is_sorted(lv.begin(), lv.end()));
    Image snapped(h, w);
    for (std::size_t i = 0; i < smooth.size(); ++i)
        snapped[i] = *std::min_element(lv.begin(), lv.end(), [&](float a, float b) { return std::fabs(a - smooth[i]) < std::fabs(b - smooth[i]); });
    const FastSpatialBlur Fs(snapped, 13);
    const SpatialBlur As(snapped);
    CHECK(max_abs_diff(Fs.apply(x), As.apply(x)) < 1e-5);
    CHECK(max_abs_diff(Fs.adjoint(u), As.adjoint(u)) < 1e-5);
}

TEST_CASE("fast blur: adjoint test and A^T 1 = 1") {
    for (int K : {2, 4, 13}) {
        CAPTURE(K);
        for (auto [h, w] : {std::pair<std::size_t, std::size_t>{33, 45}, {1, 40}, {40, 1}}) {
            const Image sigma = random_image(h, w, 61, 0.0f, 4.0f);
            const FastSpatialBlur F(sigma, K);
            CHECK(adjoint_mismatch(F, random_image(h, w, 62, -1.0f, 1.0f), random_image(h, w, 63, -1.0f, 1.0f)) < 1e-5);
            CHECK(adjoint_mismatch(F, random_image(h, w, 64), random_image(h, w, 65)) < 1e-5);
            const Image at1 = F.adjoint(Image(h, w, 1.0f));
            for (std::size_t i = 0; i < at1.size(); ++i) REQUIRE(std::fabs(at1[i] - 1.0f) < 1e-6);
        }
    }
    // Large σ (windows wider than the image) and both schemes.
    for (FastBlurScheme scheme : {FastBlurScheme::warped_variance, FastBlurScheme::uniform_linear}) {
        const Image sigma = random_image(30, 41, 66, 0.0f, 20.0f);
        const FastSpatialBlur F(sigma, 8, scheme);
        CHECK(adjoint_mismatch(F, random_image(30, 41, 67), random_image(30, 41, 68)) < 1e-5);
        const Image at1 = F.adjoint(Image(30, 41, 1.0f));
        for (std::size_t i = 0; i < at1.size(); ++i) REQUIRE(std::fabs(at1[i] - 1.0f) < 1e-6);
    }
}

TEST_CASE("fast blur: the default scheme beats uniform levels with linear weights") {
    const Image sigma = smooth_sigma(48, 56, 3.0f);
    for (int K : {4, 8, 13, 25}) {
        CAPTURE(K);
        const FastSpatialBlur warped(sigma, K), linear(sigma, K, FastBlurScheme::uniform_linear);
        CHECK(warped.error_bound() < linear.error_bound());
        // Linear levels are uniform in σ.
        const std::vector<float> lv = linear.levels();
        for (std::size_t k = 0; k < lv.size(); ++k) CHECK(lv[k] == doctest::Approx(3.0 * k / (lv.size() - 1)).epsilon(1e-5));
    }
}

TEST_CASE("fast blur: error against the exact operator is within the documented bound") {
    // Documented in blur_fast.hpp for a σ-map spanning [0, 3].
    const std::map<int, double> documented = {{4, 1.38e-1}, {8, 3.42e-2}, {13, 1.36e-2}, {25, 5.30e-3}};
    const std::size_t h = 72, w = 64;
    const Image sigma = smooth_sigma(h, w, 3.0f);
    const SpatialBlur A(sigma);
    const Image x = random_image(h, w, 71), checker = [&] {
        Image c(h, w);
        for (std::size_t i = 0; i < h; ++i)
            for (std::size_t j = 0; j < w; ++j) c(i, j) = ((i / 8 + j / 8) % 2) ? 1.0f : 0.0f;
        return c;
    }();
    double previous = 1.0;
    for (const auto& entry : documented) {
        const int K = entry.first;
        const double bound = entry.second;
        CAPTURE(K);
        const FastSpatialBlur F(sigma, K);
        const double eb = F.error_bound();
        CHECK(eb <= bound * 1.001);
        CHECK(eb >= bound * 0.9);  // the table is current
        CHECK(eb < previous);
        previous = eb;
        for (const Image* in : {&x, &checker}) {
            CHECK(max_abs_diff(F.apply(*in), A.apply(*in)) <= eb);
            CHECK(max_abs_diff(F.adjoint(*in), A.adjoint(*in)) <= eb);
        }
    }
}
}  // namespace test_blur
