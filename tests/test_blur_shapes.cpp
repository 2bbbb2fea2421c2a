// SPDX-License-Identifier: MIT
// Tests of the non-Gaussian PSF shapes (blur_shape.hpp, blur_shaped.hpp): pillbox, elliptical and
// mixture, each against a plain double-precision transcription of the scatter form, the adjoint
// identity, energy conservation (Aᵀ1 = 1), second moments (σ keeps its meaning), extremes
// (σ = 0, windows larger than the image, 1×1 images), thread counts and invalid input.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

namespace test_blur_shapes {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using test_helpers::max_abs_diff;
using test_helpers::random_image;
using test_helpers::uniform01;

// A σ-map with zeros, plateaus (8-bit-like quantisation) and smooth parts up to smax.
Image sigma_map(std::size_t h, std::size_t w, float smax) {
    Image s(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double f = 0.5 + 0.4 * std::sin(5.0 * double(i) / double(h)) * std::cos(4.0 * double(j) / double(w) + 0.3);
            double v = std::clamp(1.3 * f - 0.15, 0.0, 1.0);
            if (j % 3 == 0) v = std::round(v * 16.0) / 16.0;
            s(i, j) = static_cast<float>(v * smax);
        }
    return s;
}

std::vector<BlurShape> shapes() {
    BlurShape pill{BlurKind::pillbox};
    BlurShape ell{BlurKind::elliptical, 0.4, 35.0};
    BlurShape thin{BlurKind::elliptical, 0.05, -80.0};
    BlurShape mix{BlurKind::mixture};
    mix.pillbox_share = 0.3;
    return {pill, ell, thin, mix};
}

// The kernel k_s(di, dj) of blur_shape.hpp's table, in double, unnormalised.
double kernel(const BlurShape& sh, double s, long di, long dj, long r) {
    const double d2 = double(di * di + dj * dj);
    auto g = [&] { return std::exp(-0.5 * d2 / (s * s)); };
    auto p = [&] { return std::clamp(2.0 * s + 0.5 - std::sqrt(d2), 0.0, 1.0); };
    switch (sh.kind) {
        case BlurKind::gaussian: return g();
        case BlurKind::pillbox: return p();
        case BlurKind::elliptical: {
            const double th = sh.angle_degrees * 3.14159265358979323846 / 180.0;
            const double u = (dj * std::cos(th) + di * std::sin(th)) / s, v = (-dj * std::sin(th) + di * std::cos(th)) / (sh.aspect * s);
            return std::exp(-0.5 * (u * u + v * v));
        }
        case BlurKind::mixture: {
            double gs = 0.0, ps = 0.0;
            for (long a = -r; a <= r; ++a)
                for (long b = -r; b <= r; ++b) {
                    const double e2 = double(a * a + b * b);
                    gs += std::exp(-0.5 * e2 / (s * s));
                    ps += std::clamp(2.0 * s + 0.5 - std::sqrt(e2), 0.0, 1.0);
                }
            return (1.0 - sh.pillbox_share) * g() / gs + sh.pillbox_share * p() / ps;
        }
    }
    return 0.0;
}

long radius(const BlurShape& sh, double s) {
    if (s == 0.0) return 0;
    if (sh.kind == BlurKind::pillbox) return 2.0 * s > 0.5 ? static_cast<long>(std::ceil(2.0 * s + 0.5)) - 1 : 0;
    return static_cast<long>(std::ceil(3.0 * s));
}

// The scatter form verbatim (adjoint = false) or its gather form (true), in double.
std::vector<double> reference(const BlurShape& sh, const Image& sigma, const Image& x, bool adjoint) {
    const long H = long(sigma.height()), W = long(sigma.width());
    std::vector<double> out(sigma.size(), 0.0);
    for (long i = 0; i < H; ++i)
        for (long j = 0; j < W; ++j) {
            const double s = sigma(std::size_t(i), std::size_t(j));
            const std::size_t y = std::size_t(i * W + j);
            const long r = radius(sh, s);
            if (r == 0) { out[y] += x[y]; continue; }
            double z = 0.0;
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj)
                    if (i + di >= 0 && i + di < H && j + dj >= 0 && j + dj < W) z += kernel(sh, s, di, dj, r);
            for (long di = -r; di <= r; ++di)
                for (long dj = -r; dj <= r; ++dj) {
                    if (i + di < 0 || i + di >= H || j + dj < 0 || j + dj >= W) continue;
                    const std::size_t d = std::size_t((i + di) * W + j + dj);
                    const double k = kernel(sh, s, di, dj, r) / z;
                    if (adjoint) out[y] += k * x[d];
                    else out[d] += k * x[y];
                }
        }
    return out;
}

double dot(const Image& a, const Image& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += double(a[i]) * double(b[i]);
    return s;
}

}  // namespace

TEST_CASE("blur shapes: exact operator and adjoint match the double scatter reference (awkward sizes)") {
    for (const BlurShape& sh : shapes())
        for (const auto& hw : {std::pair<std::size_t, std::size_t>{23, 37}, {17, 5}, {1, 29}, {40, 40}}) {
            const std::size_t h = hw.first, w = hw.second;
            CAPTURE(to_string(sh.kind));
            CAPTURE(h);
            CAPTURE(w);
            const Image s = sigma_map(h, w, 3.0f);
            const Image x = random_image(h, w, 7);
            const ShapedSpatialBlur A(s, sh);
            // float taps and float accumulation over ≤ 19² terms of values ≤ 1: 2e-6 is ~20 ulps
            CHECK(max_abs_diff(A.apply(x), reference(sh, s, x, false)) < 2e-6);
            CHECK(max_abs_diff(A.adjoint(x), reference(sh, s, x, true)) < 2e-6);
        }
}

TEST_CASE("blur shapes: dot-product adjoint test, energy conservation, thread counts") {
    for (const BlurShape& sh : shapes()) {
        CAPTURE(to_string(sh.kind));
        const Image s = sigma_map(61, 47, 4.5f);
        const ShapedSpatialBlur A(s, sh);
        const Image x = random_image(61, 47, 3, -1.0f, 1.0f), u = random_image(61, 47, 4, -1.0f, 1.0f);
        const double lhs = dot(A.apply(x), u), rhs = dot(x, A.adjoint(u));
        CHECK(std::fabs(lhs - rhs) <= 1e-5 * std::max(1.0, std::fabs(lhs)));
        const Image at1 = A.adjoint(Image(61, 47, 1.0f));
        for (std::size_t i = 0; i < at1.size(); ++i) REQUIRE(std::fabs(at1[i] - 1.0f) < 2e-6f);
        const Image ax = A.apply(x);
        double sx = 0.0, sax = 0.0;
        for (std::size_t i = 0; i < x.size(); ++i) { sx += x[i]; sax += ax[i]; }
        CHECK(std::fabs(sx - sax) < 1e-4);
        // bit-identical on 1, 2 and 3 threads, apply and adjoint
        const std::size_t saved = num_threads();
        std::vector<Image> a, t;
        for (std::size_t n : {1u, 2u, 3u}) {
            set_num_threads(n);
            a.push_back(A.apply(x));
            t.push_back(A.adjoint(u));
        }
        set_num_threads(saved);
        for (std::size_t k = 1; k < a.size(); ++k) {
            CHECK(std::equal(a[k].data(), a[k].data() + a[k].size(), a[0].data()));
            CHECK(std::equal(t[k].data(), t[k].data() + t[k].size(), t[0].data()));
        }
    }
}

TEST_CASE("blur shapes: the second moment per axis is sigma^2 (along the ellipse's major axis)") {
    // One interior source: A applied to a unit impulse is the normalised kernel.
    for (double s : {2.0, 3.0, 5.0}) {
        const std::size_t n = 61, c = 30;
        Image impulse(n, n, 0.0f);
        impulse(c, c) = 1.0f;
        for (const BlurShape& sh : shapes()) {
            if (sh.kind == BlurKind::elliptical && sh.aspect < 0.1) continue;  // a line on the grid: no clean moments
            CAPTURE(to_string(sh.kind));
            CAPTURE(s);
            const ShapedSpatialBlur A(Image(n, n, static_cast<float>(s)), sh);
            const Image k = A.apply(impulse);
            const double th = sh.kind == BlurKind::elliptical ? sh.angle_degrees * 3.14159265358979323846 / 180.0 : 0.0;
            double m0 = 0.0, mu = 0.0, mv = 0.0;
            for (std::size_t i = 0; i < n; ++i)
                for (std::size_t j = 0; j < n; ++j) {
                    const double di = double(i) - double(c), dj = double(j) - double(c);
                    const double u = dj * std::cos(th) + di * std::sin(th), v = -dj * std::sin(th) + di * std::cos(th);
                    m0 += k(i, j);
                    mu += k(i, j) * u * u;
                    mv += k(i, j) * v * v;
                }
            CHECK(m0 == doctest::Approx(1.0).epsilon(1e-5));
            // the 3σ truncation of the Gaussians lowers their variance by 3 %; the pillbox's
            // anti-aliased rim is within 4 % of the disc's ρ²/4 for ρ ≥ 4
            CHECK(std::sqrt(mu) == doctest::Approx(s).epsilon(0.04));
            const double across = sh.kind == BlurKind::elliptical ? sh.aspect * s : s;
            CHECK(std::sqrt(mv) == doctest::Approx(across).epsilon(0.05));
        }
    }
}

TEST_CASE("blur shapes: extremes — sigma 0 is the identity, windows larger than the image, 1x1, black") {
    for (const BlurShape& sh : shapes()) {
        CAPTURE(to_string(sh.kind));
        const Image x = random_image(9, 11, 5);
        const ShapedSpatialBlur I(Image(9, 11, 0.0f), sh);
        CHECK(I.is_identity());
        const Image ix = I.apply(x);
        CHECK(std::equal(ix.data(), ix.data() + ix.size(), x.data()));
        // tiny σ: the pillbox's and Gaussian's centre tap dominate, still exact against the reference
        const Image tiny(9, 11, 0.2f);
        CHECK(max_abs_diff(ShapedSpatialBlur(tiny, sh).apply(x), reference(sh, tiny, x, false)) < 2e-6);
        // σ = 40 on a 9×11 image: every window covers the image many times over
        const Image big(9, 11, 40.0f);
        const ShapedSpatialBlur B(big, sh);
        const Image at1 = B.adjoint(Image(9, 11, 1.0f));
        for (std::size_t i = 0; i < at1.size(); ++i) REQUIRE(std::fabs(at1[i] - 1.0f) < 1e-5f);
        const Image bx = B.apply(x);
        for (std::size_t i = 0; i < bx.size(); ++i) REQUIRE(std::isfinite(bx[i]));
        // 1×1: every shape is the identity on one pixel
        const Image one(1, 1, 0.7f);
        CHECK(ShapedSpatialBlur(Image(1, 1, 3.0f), sh).apply(one)[0] == doctest::Approx(0.7f));
        // black in, black out
        const Image zero = ShapedSpatialBlur(sigma_map(9, 11, 3.0f), sh).apply(Image(9, 11, 0.0f));
        CHECK(std::all_of(zero.data(), zero.data() + zero.size(), [](float v) { return v == 0.0f; }));
    }
}

TEST_CASE("blur shapes: the Gaussian shape is SpatialBlur bit for bit; a mixture with m = 0 matches it") {
    const Image s = sigma_map(33, 29, 3.0f), x = random_image(33, 29, 9);
    const Image a = SpatialBlur(s).apply(x), b = ShapedSpatialBlur(s).apply(x);
    CHECK(std::equal(a.data(), a.data() + a.size(), b.data()));
    BlurShape m0{BlurKind::mixture};
    m0.pillbox_share = 0.0;
    const Image c = ShapedSpatialBlur(s, m0).apply(x);
    double d = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, double(std::fabs(a[i] - c[i])));
    CHECK(d < 2e-6);  // same weights, 2-D taps against separable outer products
}

TEST_CASE("blur shapes: aliasing, scaled forms and the forward model") {
    const BlurShape sh{BlurKind::pillbox};
    const Image s = sigma_map(20, 24, 2.5f), x = random_image(20, 24, 11), a = random_image(20, 24, 12, 0.5f, 1.0f);
    const ShapedSpatialBlur A(s, sh);
    Image y = x;
    A.apply(y, y);
    const Image ax = A.apply(x);
    CHECK(std::equal(y.data(), y.data() + y.size(), ax.data()));
    Image scaled;
    A.apply_and_scale(x, a, scaled);
    for (std::size_t i = 0; i < x.size(); ++i) REQUIRE(scaled[i] == doctest::Approx(ax[i] * a[i]).epsilon(1e-6));
    const ForwardModel F(s, a, sh);
    const Image fx = F.apply(x), u = random_image(20, 24, 13);
    CHECK(dot(fx, u) == doctest::Approx(dot(x, F.adjoint(u))).epsilon(1e-6));
    CHECK(F.shape() == sh);
}

TEST_CASE("blur shapes: invalid shapes and sigma maps are clear errors") {
    const Image s(4, 4, 1.0f);
    CHECK_THROWS_AS(ShapedSpatialBlur(s, BlurShape{BlurKind::elliptical, 0.0}), std::invalid_argument);
    CHECK_THROWS_AS(ShapedSpatialBlur(s, BlurShape{BlurKind::elliptical, 1.5}), std::invalid_argument);
    CHECK_THROWS_AS(ShapedSpatialBlur(s, BlurShape{BlurKind::elliptical, 0.5, std::nan("")}), std::invalid_argument);
    BlurShape m{BlurKind::mixture};
    m.pillbox_share = 1.1;
    CHECK_THROWS_AS(ShapedSpatialBlur(s, m), std::invalid_argument);
    Image bad(4, 4, 1.0f);
    bad(1, 2) = -1.0f;
    CHECK_THROWS_WITH_AS(ShapedSpatialBlur(bad, BlurShape{BlurKind::pillbox}), doctest::Contains("row 1, column 2"), std::domain_error);
    CHECK_THROWS_WITH_AS(ShapedSpatialBlur(Image(4, 4, 65.0f), BlurShape{BlurKind::pillbox}), doctest::Contains("largest sigma of a pillbox"),
                         std::domain_error);
    CHECK_NOTHROW(ShapedSpatialBlur(Image(4, 4, 65.0f)));  // the Gaussian goes to max_blur_sigma
    const ShapedSpatialBlur A(s, BlurShape{BlurKind::pillbox});
    CHECK_THROWS_AS(A.apply(Image(4, 5, 1.0f)), std::invalid_argument);
    Image nan_in(4, 4, 1.0f);
    nan_in[3] = std::nanf("");
    CHECK_THROWS_AS(A.apply(nan_in), std::domain_error);
}

}  // namespace test_blur_shapes
