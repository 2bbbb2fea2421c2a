// SPDX-License-Identifier: MIT
// Tests of the scene maps (σ, attenuation), the forward model F = diag(a)·A and the noise model
// (docs/design.md §3).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace test_forward_model {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using test_helpers::random_image;
using test_helpers::uniform01;

double dot(const Image& a, const Image& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += static_cast<double>(a[i]) * b[i];
    return s;
}

bool bit_identical(const Image& a, const Image& b) {
    return a.height() == b.height() && a.width() == b.width() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("maps: sigma and attenuation follow docs/design.md §3") {
    Image depth(1, 5);
    const float d[5] = {0.0f, 51.0f, 127.5f, 200.0f, 255.0f};
    for (std::size_t j = 0; j < 5; ++j) depth(0, j) = d[j];
    const Image s = sigma_map_from_depth(depth, 100.0);
    for (std::size_t j = 0; j < 5; ++j) CHECK(s(0, j) == doctest::Approx(3.0 / 255.0 * std::fabs(d[j] - 100.0)).epsilon(1e-6));
    // Defaults: σ in [0, 3], Ri in [1, 1.15].
    CHECK(sigma_map_from_depth(depth, 0.0)(0, 4) == doctest::Approx(3.0).epsilon(1e-7));
    CHECK(sigma_map_from_depth(depth, 255.0)(0, 0) == doctest::Approx(3.0).epsilon(1e-7));
    CHECK(sigma_map_from_depth(depth, 51.0)(0, 1) == 0.0f);
    const Image a = attenuation_from_depth(depth);
    for (std::size_t j = 0; j < 5; ++j) {
        const double ri = 0.15 * d[j] / 255.0 + 1.0;
        CHECK(a(0, j) == doctest::Approx(1.0 / (ri * ri)).epsilon(1e-6));
    }
    CHECK(a(0, 0) == 1.0f);
    CHECK(a(0, 4) == doctest::Approx(1.0 / (1.15 * 1.15)).epsilon(1e-6));
    // Custom parameters.
    SceneParams p;
    p.blur_gain = 10.0;
    p.atten_gain = 0.5;
    p.atten_offset = 2.0;
    CHECK(sigma_map_from_depth(depth, 0.0, p)(0, 2) == doctest::Approx(10.0 / 255.0 * 127.5).epsilon(1e-6));
    CHECK(attenuation_from_depth(depth, p)(0, 4) == doctest::Approx(1.0 / (2.5 * 2.5)).epsilon(1e-6));
    CHECK(SceneParams{}.target_scale == doctest::Approx(1.0 / (1.15 * 1.15)));
}

TEST_CASE("maps: median of a depth map") {
    Image odd(1, 5);
    const float v[5] = {9, 1, 7, 3, 5};
    for (std::size_t j = 0; j < 5; ++j) odd(0, j) = v[j];
    CHECK(median(odd) == 5.0);
    Image even(2, 2);
    even(0, 0) = 4;
    even(0, 1) = 1;
    even(1, 0) = 10;
    even(1, 1) = 2;
    CHECK(median(even) == 3.0);
    CHECK(median(Image(3, 3, 42.0f)) == 42.0);
    CHECK_THROWS_AS(median(Image()), std::invalid_argument);
    odd(0, 2) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(median(odd), std::domain_error);
}

TEST_CASE("maps: invalid depth, focus and parameters are rejected") {
    Image depth(3, 3, 100.0f);
    CHECK_THROWS_AS(sigma_map_from_depth(depth, std::nan("")), std::invalid_argument);
    CHECK_THROWS_AS(sigma_map_from_depth(depth, -1.0), std::invalid_argument);
    CHECK_THROWS_AS(sigma_map_from_depth(depth, 255.5), std::invalid_argument);
    SceneParams p;
    p.blur_gain = -1.0;
    CHECK_THROWS_AS(sigma_map_from_depth(depth, 10.0, p), std::invalid_argument);
    p = {};
    p.atten_offset = 0.0;
    CHECK_THROWS_AS(attenuation_from_depth(depth, p), std::invalid_argument);
    p = {};
    p.atten_gain = std::numeric_limits<double>::infinity();
    CHECK_THROWS_AS(attenuation_from_depth(depth, p), std::invalid_argument);
    p = {};
    p.target_scale = 0.0;
    CHECK_THROWS_AS(validate(p), std::invalid_argument);
    p = {};
    p.atten_gain = -3.0;  // Ri = 1 − 3·D/255 ≤ 0 for D ≥ 85
    CHECK_THROWS_AS(attenuation_from_depth(depth, p), std::invalid_argument);
    depth(1, 1) = 256.0f;
    CHECK_THROWS_AS(sigma_map_from_depth(depth, 10.0), std::domain_error);
    CHECK_THROWS_AS(attenuation_from_depth(depth), std::domain_error);
    depth(1, 1) = -0.5f;
    CHECK_THROWS_AS(sigma_map_from_depth(depth, 10.0), std::domain_error);
    depth(1, 1) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(sigma_map_from_depth(depth, 10.0), std::domain_error);
}

TEST_CASE("forward model: F p = a (A p) and the adjoint test") {
    const std::size_t h = 41, w = 35;
    const Image depth = random_image(h, w, 3, 0.0f, 255.0f);
    const double focus = median(depth);
    const Image sigma = sigma_map_from_depth(depth, focus), atten = attenuation_from_depth(depth);
    const ForwardModel F(sigma, atten);
    CHECK(F.extent() == Extent{h, w});
    CHECK(bit_identical(F.sigma(), sigma));
    CHECK(bit_identical(F.attenuation(), atten));
    const Image p = random_image(h, w, 4), u = random_image(h, w, 5, -1.0f, 1.0f);
    const SpatialBlur A(sigma);
    const Image ap = A.apply(p), fp = F.apply(p);
    double worst = 0.0;
    for (std::size_t i = 0; i < fp.size(); ++i) worst = std::max(worst, std::fabs(static_cast<double>(fp[i]) - static_cast<double>(atten[i]) * ap[i]));
    CHECK(worst < 1e-6);
    Image au = u;
    for (std::size_t i = 0; i < au.size(); ++i) au[i] *= atten[i];
    const Image ftu = F.adjoint(u), ref = A.adjoint(au);
    worst = 0.0;
    for (std::size_t i = 0; i < ftu.size(); ++i) worst = std::max(worst, std::fabs(static_cast<double>(ftu[i]) - ref[i]));
    CHECK(worst < 1e-6);
    const double lhs = dot(fp, u), rhs = dot(p, ftu);
    CHECK(std::fabs(lhs - rhs) <= 1e-5 * std::fabs(lhs));
    // The in-place and out-parameter forms agree.
    Image q = p;
    F.apply(q, q);
    CHECK(bit_identical(q, fp));
    Image r;
    F.adjoint(u, r);
    CHECK(bit_identical(r, ftu));
    // forward_model_from_depth builds the same operator.
    CHECK(bit_identical(forward_model_from_depth(depth, focus).apply(p), fp));
}

TEST_CASE("forward model: the fast variant is adjoint and close to the exact one") {
    const std::size_t h = 40, w = 48;
    Image depth(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) depth(i, j) = static_cast<float>(255.0 * (i + j) / (h + w - 2));
    const Image sigma = sigma_map_from_depth(depth, 0.0), atten = attenuation_from_depth(depth);
    const FastForwardModel Ff(sigma, atten, 13);
    const ForwardModel F(sigma, atten);
    const Image p = random_image(h, w, 7), u = random_image(h, w, 8);
    const Image fp = Ff.apply(p), ftu = Ff.adjoint(u);
    CHECK(std::fabs(dot(fp, u) - dot(p, ftu)) <= 1e-5 * std::fabs(dot(fp, u)));
    const double bound = Ff.blur().error_bound();
    const Image ep = F.apply(p);
    double worst = 0.0;
    for (std::size_t i = 0; i < fp.size(); ++i) worst = std::max(worst, std::fabs(static_cast<double>(fp[i]) - ep[i]));
    CHECK(worst <= bound);  // a ≤ 1 only shrinks the blur's error
}

TEST_CASE("forward model: invalid maps are rejected") {
    const Image sigma(6, 6, 1.0f), atten(6, 6, 0.9f);
    CHECK_NOTHROW(ForwardModel{sigma, atten});
    CHECK_THROWS_AS(ForwardModel(sigma, Image(6, 5, 0.9f)), std::invalid_argument);
    CHECK_THROWS_AS(FastForwardModel(sigma, Image(5, 6, 0.9f), 4), std::invalid_argument);
    for (float bad : {0.0f, -0.1f, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
        CAPTURE(bad);
        Image a = atten;
        a(3, 2) = bad;
        CHECK_THROWS_AS(ForwardModel(sigma, a), std::domain_error);
        CHECK_THROWS_AS(FastForwardModel(sigma, a, 4), std::domain_error);
    }
    Image s = sigma;
    s(0, 0) = -1.0f;
    CHECK_THROWS_AS(ForwardModel(s, atten), std::domain_error);
    s(0, 0) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(ForwardModel(s, atten), std::domain_error);
    const ForwardModel F(sigma, atten);
    CHECK_THROWS_AS(F.apply(Image(6, 7)), std::invalid_argument);
    CHECK_THROWS_AS(F.adjoint(Image(7, 6)), std::invalid_argument);
}

TEST_CASE("noise: reproducible, unclipped Gaussian with the requested sigma") {
    const std::size_t h = 256, w = 255;  // odd pixel count: the last Box–Muller pair is half used
    Image a(h, w, 0.5f), b(h, w, 0.5f), c(h, w, 0.5f);
    add_gaussian_noise(a, 0.1, 42);
    add_gaussian_noise(b, 0.1, 42);
    add_gaussian_noise(c, 0.1, 43);
    CHECK(bit_identical(a, b));
    CHECK_FALSE(bit_identical(a, c));
    double mean = 0.0, var = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const double n = a[i] - 0.5;
        mean += n;
        var += n * n;
    }
    const double n = static_cast<double>(a.size());
    mean /= n;
    var = var / n - mean * mean;
    CHECK(std::fabs(mean) < 5.0 * 0.1 / std::sqrt(n));
    CHECK(std::sqrt(var) == doctest::Approx(0.1).epsilon(0.02));
    Image bright(h, w, 0.95f);  // about a third of the pixels end above 1: nothing is clipped
    add_gaussian_noise(bright, 0.1, 9);
    std::size_t above = 0;
    for (std::size_t i = 0; i < bright.size(); ++i) above += bright[i] > 1.0f;
    CHECK(above > bright.size() / 4);
    // Per-pixel map: a constant map equals the scalar overload; zero σ leaves pixels unchanged.
    Image d(h, w, 0.5f), d_scalar(h, w, 0.5f);
    add_gaussian_noise(d, Image(h, w, 0.1f), 42);
    add_gaussian_noise(d_scalar, static_cast<double>(0.1f), 42);
    CHECK(bit_identical(d_scalar, d));
    Image map(h, w, 0.0f);
    map(10, 10) = 0.3f;
    Image e(h, w, 0.25f);
    add_gaussian_noise(e, map, 7);
    for (std::size_t i = 0; i < e.size(); ++i)
        if (i != 10 * w + 10) REQUIRE(e[i] == 0.25f);
    CHECK(e(10, 10) != 0.25f);
    Image f(h, w, 0.5f);
    add_gaussian_noise(f, 0.0, 1);
    CHECK(bit_identical(f, Image(h, w, 0.5f)));
}

TEST_CASE("noise: independent of the thread count; invalid sigma rejected") {
    const std::size_t saved = num_threads();
    Image a(33, 17, 0.0f), b(33, 17, 0.0f);
    set_num_threads(1);
    add_gaussian_noise(a, 0.2, 5);
    set_num_threads(3);
    add_gaussian_noise(b, 0.2, 5);
    set_num_threads(saved);
    CHECK(bit_identical(a, b));
    Image img(4, 4, 0.5f);
    CHECK_THROWS_AS(add_gaussian_noise(img, -0.1, 1), std::invalid_argument);
    CHECK_THROWS_AS(add_gaussian_noise(img, std::nan(""), 1), std::invalid_argument);
    CHECK_THROWS_AS(add_gaussian_noise(img, Image(4, 5, 0.1f), 1), std::invalid_argument);
    Image neg(4, 4, 0.1f);
    neg(1, 1) = -0.1f;
    CHECK_THROWS_AS(add_gaussian_noise(img, neg, 1), std::domain_error);
    neg(1, 1) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(add_gaussian_noise(img, neg, 1), std::domain_error);
}
}  // namespace test_forward_model
