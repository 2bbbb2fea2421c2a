// SPDX-License-Identifier: MIT
// Tests of the image quality metrics (docs/design.md §5): PSNR and SSIM with its gradient.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace test_metrics {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

// Platform-independent pseudo-random numbers in [0, 1) (splitmix64).
struct Rng {
    std::uint64_t s;
    double next() {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    }
};

template <class T = float>
BasicImage<T> random_image(std::size_t h, std::size_t w, std::uint64_t seed) {
    Rng r{seed};
    BasicImage<T> img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = static_cast<T>(r.next());
    return img;
}

// y = clip(x + amplitude·(u − 0.5)): correlated with x, so SSIM is neither ~0 nor ~1.
template <class T>
BasicImage<T> perturbed(const BasicImage<T>& x, double amplitude, std::uint64_t seed) {
    Rng r{seed};
    BasicImage<T> y(x.height(), x.width());
    for (std::size_t i = 0; i < x.size(); ++i)
        y[i] = static_cast<T>(std::clamp(static_cast<double>(x[i]) + amplitude * (r.next() - 0.5), 0.0, 1.0));
    return y;
}

template <class T>
BasicImage<double> to_double(const BasicImage<T>& a) {
    BasicImage<double> d(a.height(), a.width());
    for (std::size_t i = 0; i < a.size(); ++i) d[i] = static_cast<double>(a[i]);
    return d;
}

// Plain reference SSIM, written from the definition independently of the library: full SSIM
// map with a direct 11×11 window and half-sample-symmetric ("reflect") borders, then the mean
// over the map cropped by 5 px.
template <class T>
double reference_ssim(const BasicImage<T>& xi, const BasicImage<T>& yi) {
    const int H = static_cast<int>(xi.height()), W = static_cast<int>(xi.width());
    std::array<double, 11> g{};
    double gs = 0.0;
    for (int k = 0; k < 11; ++k) gs += g[static_cast<std::size_t>(k)] = std::exp(-(k - 5) * (k - 5) / (2.0 * 1.5 * 1.5));
    for (double& v : g) v /= gs;
    auto refl = [](int i, int n) { return i < 0 ? -i - 1 : (i >= n ? 2 * n - i - 1 : i); };
    const double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
    double sum = 0.0;
    for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c) {
            double mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0;
            for (int a = -5; a <= 5; ++a)
                for (int b = -5; b <= 5; ++b) {
                    const double wt = g[static_cast<std::size_t>(a + 5)] * g[static_cast<std::size_t>(b + 5)];
                    const std::size_t rr = static_cast<std::size_t>(refl(r + a, H)), cc = static_cast<std::size_t>(refl(c + b, W));
                    const double xv = static_cast<double>(xi(rr, cc)), yv = static_cast<double>(yi(rr, cc));
                    mx += wt * xv;
                    my += wt * yv;
                    mxx += wt * xv * xv;
                    myy += wt * yv * yv;
                    mxy += wt * xv * yv;
                }
            const double vx = mxx - mx * mx, vy = myy - my * my, vxy = mxy - mx * my;
            const double s = (2 * mx * my + C1) * (2 * vxy + C2) / ((mx * mx + my * my + C1) * (vx + vy + C2));
            if (r >= 5 && r < H - 5 && c >= 5 && c < W - 5) sum += s;
        }
    return sum / (static_cast<double>(H - 10) * static_cast<double>(W - 10));
}

double max_abs(const BasicImage<double>& a) {
    double m = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i]));
    return m;
}

// Reference file written by scripts/make_ssim_reference.py from scikit-image.
struct Reference {
    struct Case {
        std::string name, x, y;
        double ssim, psnr;
    };
    std::map<std::string, Image> images;
    std::vector<Case> cases;
};

Reference load_reference() {
    const std::string path = std::string(PRODEB_TEST_DATA_DIR) + "/ssim_reference.txt";
    std::ifstream in(path);
    REQUIRE_MESSAGE(in.good(), "cannot open " << path);
    Reference ref;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        std::string kind;
        ls >> kind;
        if (kind == "image") {
            std::string name;
            std::size_t h = 0, w = 0;
            ls >> name >> h >> w;
            REQUIRE(ls);
            Image img(h, w);
            for (std::size_t r = 0; r < h; ++r) {
                REQUIRE(std::getline(in, line));
                std::istringstream rs(line);
                for (std::size_t c = 0; c < w; ++c) {
                    long k = -1;
                    rs >> k;
                    REQUIRE((rs && k >= 0 && k <= 65535));
                    img(r, c) = static_cast<float>(static_cast<double>(k) / 65535.0);  // as the script: float32(k/65535)
                }
            }
            ref.images.emplace(name, std::move(img));
        } else if (kind == "case") {
            Reference::Case c;
            std::string s, p;
            ls >> c.name >> c.x >> c.y >> s >> p;
            REQUIRE(ls);
            c.ssim = std::stod(s);
            c.psnr = std::stod(p);  // accepts "inf"
            ref.cases.push_back(c);
        } else {
            FAIL("unexpected line in " << path << ": " << line);
        }
    }
    return ref;
}

}  // namespace

TEST_CASE("metrics: ssim and psnr match the pinned scikit-image values") {
    const Reference ref = load_reference();
    REQUIRE(ref.cases.size() == 11);
    double worst = 0.0;
    for (const auto& c : ref.cases) {
        CAPTURE(c.name);
        REQUIRE(ref.images.count(c.x) == 1);
        REQUIRE(ref.images.count(c.y) == 1);
        const Image& x = ref.images.at(c.x);
        const Image& y = ref.images.at(c.y);
        const double s = ssim(x, y);
        worst = std::max(worst, std::abs(s - c.ssim));
        CHECK(std::abs(s - c.ssim) < 1e-5);   // the contract (docs/design.md §5)
        CHECK(std::abs(s - c.ssim) < 1e-10);  // what double accumulation achieves
        CHECK(std::abs(ssim(y, x) - c.ssim) < 1e-10);
        const double p = psnr(x, y);
        if (std::isinf(c.psnr)) {
            CHECK(std::isinf(p));
            CHECK(p > 0);
        } else {
            CHECK(std::abs(p - c.psnr) < 1e-9);
        }
    }
    MESSAGE("largest |ssim - scikit-image| = " << worst);
}

TEST_CASE("metrics: ssim equals a direct 2-D reference with reflect borders") {
    // Sizes around the SIMD widths (the cropped map is (H-10)x(W-10)), non-square both ways.
    const std::vector<std::pair<std::size_t, std::size_t>> sizes = {{11, 11}, {12, 17}, {16, 16}, {33, 20}, {19, 42}};
    std::uint64_t seed = 1;
    for (const auto& hw : sizes) {
        const std::size_t h = hw.first, w = hw.second;  // not a structured binding: CAPTURE needs a variable
        CAPTURE(h);
        CAPTURE(w);
        const Image x = random_image(h, w, seed++);
        const Image y = perturbed(x, 0.6, seed++);
        CHECK(std::abs(ssim(x, y) - reference_ssim(x, y)) < 1e-12);
        const Image z = random_image(h, w, seed++);  // independent: SSIM near 0
        CHECK(std::abs(ssim(x, z) - reference_ssim(x, z)) < 1e-12);
        const BasicImage<double> xd = to_double(x), yd = to_double(y);
        CHECK(ssim(xd, yd) == ssim(x, y));  // float pixels are widened exactly; same arithmetic
    }
}

TEST_CASE("metrics: ssim of identical and constant images") {
    const Image x = random_image(20, 23, 7);
    CHECK(std::abs(ssim(x, x) - 1.0) < 1e-12);
    const double C1 = 1e-4;
    for (double a : {0.0, 0.4, 1.0}) {
        CAPTURE(a);
        const BasicImage<double> ca(14, 12, a);
        CHECK(std::abs(ssim(ca, ca) - 1.0) < 1e-12);
        for (double b : {0.0, 0.25, 0.9}) {
            CAPTURE(b);
            const BasicImage<double> cb(14, 12, b);
            // No variance anywhere: only the luminance term (2ab + C1)/(a² + b² + C1) remains.
            CHECK(std::abs(ssim(ca, cb) - (2 * a * b + C1) / (a * a + b * b + C1)) < 1e-12);
        }
    }
    // Black vs white: C1/(1 + C1), almost 0.
    CHECK(std::abs(ssim(BasicImage<double>(11, 11, 0.0), BasicImage<double>(11, 11, 1.0)) - C1 / (1 + C1)) < 1e-15);
    // Anti-correlated image: negative SSIM.
    Image inv(x.height(), x.width());
    for (std::size_t i = 0; i < x.size(); ++i) inv[i] = 1.0f - x[i];
    CHECK(ssim(x, inv) < -0.5);
}

TEST_CASE("metrics: ssim validates its inputs") {
    const Image a = random_image(11, 11, 3), b = random_image(11, 11, 4);
    CHECK_NOTHROW(ssim(a, b));  // the smallest valid size: a single cropped map pixel
    CHECK(std::abs(ssim(a, b) - reference_ssim(a, b)) < 1e-12);
    CHECK_THROWS_WITH_AS(ssim(Image(10, 11), Image(10, 11)),
                         "prodeb: ssim: images must be at least 11x11 (the 11-tap Gaussian window), got 11x10", std::invalid_argument);
    CHECK_THROWS_AS(ssim(Image(11, 10), Image(11, 10)), std::invalid_argument);
    CHECK_THROWS_AS(ssim(Image(), Image()), std::invalid_argument);
    CHECK_THROWS_WITH_AS(ssim(Image(12, 11), Image(11, 12)), "prodeb: ssim: image sizes differ (11x12 vs 12x11)", std::invalid_argument);
    Image bad = a;
    bad(3, 4) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH_AS(ssim(bad, b), "prodeb: ssim: first image contains NaN at row 3, column 4", std::domain_error);
    CHECK_THROWS_AS(ssim(a, bad), std::domain_error);
    Image g;
    CHECK_THROWS_AS(ssim(bad, b, &g, nullptr), std::domain_error);
    bad(3, 4) = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(ssim(a, bad), std::domain_error);
    CHECK_THROWS_AS(ssim(a, b, &g, &g), std::invalid_argument);
}

TEST_CASE("metrics: ssim gradient matches central finite differences") {
    // 16x16 as asked, and 13x21 so the map width (11) exercises the SIMD tail.
    const std::vector<std::pair<std::size_t, std::size_t>> sizes = {{16, 16}, {13, 21}};
    std::uint64_t seed = 100;
    for (const auto& hw : sizes) {
        const std::size_t h = hw.first, w = hw.second;
        for (int pair = 0; pair < 2; ++pair) {
            const BasicImage<double> x = random_image<double>(h, w, seed++);
            const BasicImage<double> y = pair == 0 ? random_image<double>(h, w, seed++) : perturbed(x, 0.5, seed++);
            BasicImage<double> gx, gy;
            const double value = ssim(x, y, &gx, &gy);
            CHECK(value == ssim(x, y));
            REQUIRE(gx.height() == h);
            REQUIRE(gx.width() == w);
            REQUIRE(gy.height() == h);
            for (double eps : {1e-3, 1e-4}) {
                CAPTURE(h);
                CAPTURE(w);
                CAPTURE(pair);
                CAPTURE(eps);
                for (int which = 0; which < 2; ++which) {
                    const BasicImage<double>& grad = which == 0 ? gx : gy;
                    BasicImage<double> fd(h, w);
                    BasicImage<double> xp = x, yp = y;
                    BasicImage<double>& v = which == 0 ? xp : yp;
                    for (std::size_t i = 0; i < v.size(); ++i) {
                        const double keep = v[i];
                        v[i] = keep + eps;
                        const double up = ssim(xp, yp);
                        v[i] = keep - eps;
                        const double down = ssim(xp, yp);
                        v[i] = keep;
                        fd[i] = (up - down) / (2 * eps);
                    }
                    double err2 = 0.0, ref2 = 0.0, worst = 0.0;
                    for (std::size_t i = 0; i < fd.size(); ++i) {
                        err2 += (grad[i] - fd[i]) * (grad[i] - fd[i]);
                        ref2 += fd[i] * fd[i];
                        worst = std::max(worst, std::abs(grad[i] - fd[i]));
                    }
                    CAPTURE(which);
                    REQUIRE(ref2 > 0.0);
                    CHECK(std::sqrt(err2 / ref2) < 1e-5);  // relative L2 error (asked: 1e-3; seen: ~4e-7 at eps 1e-3)
                    CHECK(worst < 1e-4 * max_abs(fd));     // and pixel by pixel
                }
            }
            // Asking for one gradient gives the same numbers as asking for both.
            BasicImage<double> only_x, only_y;
            CHECK(ssim(x, y, &only_x, nullptr) == value);
            CHECK(ssim(x, y, nullptr, &only_y) == value);
            CHECK(ssim(x, y, nullptr, nullptr) == value);
            for (std::size_t i = 0; i < gx.size(); ++i) {
                CHECK(only_x[i] == gx[i]);
                CHECK(only_y[i] == gy[i]);
            }
        }
    }
}

TEST_CASE("metrics: ssim gradient properties") {
    const Image x = random_image(24, 19, 11), y = perturbed(x, 0.4, 12);
    // At y = x SSIM is at its maximum 1, so the gradient vanishes.
    {
        const BasicImage<double> xd = to_double(x);
        BasicImage<double> g;
        ssim(xd, xd, &g, nullptr);
        CHECK(max_abs(g) < 1e-12);
    }
    // Symmetry: d/dx SSIM(x, y) = d/dy SSIM(y, x).
    Image gx, gy_swapped;
    CHECK(ssim(x, y, &gx, nullptr) == doctest::Approx(ssim(y, x, nullptr, &gy_swapped)).epsilon(1e-14));
    double worst = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < gx.size(); ++i) {
        worst = std::max(worst, static_cast<double>(std::abs(gx[i] - gy_swapped[i])));
        scale = std::max(scale, static_cast<double>(std::abs(gx[i])));
    }
    CHECK(worst <= 1e-6 * scale);
    // Float images: the same double computation, rounded to float once at the end.
    const BasicImage<double> xd = to_double(x), yd = to_double(y);
    BasicImage<double> gxd, gyd;
    Image gxf, gyf;
    CHECK(ssim(x, y, &gxf, &gyf) == ssim(xd, yd, &gxd, &gyd));
    for (std::size_t i = 0; i < gxf.size(); ++i) {
        CHECK(gxf[i] == static_cast<float>(gxd[i]));
        CHECK(gyf[i] == static_cast<float>(gyd[i]));
    }
    // A gradient output may be the input image itself.
    Image xa = x;
    const double v = ssim(xa, y, &xa, nullptr);
    CHECK(v == ssim(x, y));
    for (std::size_t i = 0; i < xa.size(); ++i) CHECK(xa[i] == gxf[i]);
}

TEST_CASE("metrics: ssim reuses scratch and outputs without stale data") {
    // Scratch memory is kept between calls and gradient outputs of the right size are written
    // in place: neither may leak old contents into a later result.
    const Image xs = random_image(13, 21, 31), ys = perturbed(xs, 0.5, 32);
    const Image xl = random_image(40, 37, 33), yl = perturbed(xl, 0.5, 34);
    Image gx1, gy1;
    const double v1 = ssim(xs, ys, &gx1, &gy1);
    Image big_x, big_y;
    ssim(xl, yl, &big_x, &big_y);  // grows the scratch, fills it with other data
    Image gx2(13, 21, 123.0f), gy2(13, 21, -7.0f);  // right size, garbage contents
    CHECK(ssim(xs, ys, &gx2, &gy2) == v1);
    CHECK(ssim(xs, ys) == v1);
    Image gx3(40, 37, 5.0f);  // wrong size: resized
    CHECK(ssim(xs, ys, &gx3, nullptr) == v1);
    REQUIRE(gx3.height() == 13);
    REQUIRE(gx3.width() == 21);
    bool same = true;
    for (std::size_t i = 0; i < gx1.size(); ++i) same = same && gx2[i] == gx1[i] && gy2[i] == gy1[i] && gx3[i] == gx1[i];
    CHECK(same);
    // Only grad_y, after a call that used four factor maps.
    Image only_y;
    CHECK(ssim(xs, ys, nullptr, &only_y) == v1);
    for (std::size_t i = 0; i < gy1.size(); ++i) same = same && only_y[i] == gy1[i];
    CHECK(same);
}

TEST_CASE("metrics: ssim does not depend on the thread count") {
    const std::size_t saved = num_threads();
    const Image x = random_image(70, 53, 21), y = perturbed(x, 0.3, 22);
    set_num_threads(1);
    Image gx1, gy1;
    const double v1 = ssim(x, y, &gx1, &gy1);
    for (std::size_t t : {2, 3, 5}) {
        CAPTURE(t);
        set_num_threads(t);
        Image gx, gy;
        CHECK(ssim(x, y, &gx, &gy) == v1);
        CHECK(ssim(x, y) == v1);
        bool same = true;
        for (std::size_t i = 0; i < gx.size(); ++i) same = same && gx[i] == gx1[i] && gy[i] == gy1[i];
        CHECK(same);
    }
    set_num_threads(saved);
}

TEST_CASE("metrics: psnr known values and errors") {
    // Values exactly representable in float, so the expected numbers are exact.
    const Image zero(4, 4, 0.0f), eighth(4, 4, 0.125f);
    CHECK(mse(zero, eighth) == 1.0 / 64);
    CHECK(psnr(zero, eighth) == doctest::Approx(10.0 * std::log10(64.0)).epsilon(1e-14));  // 18.0618 dB
    CHECK(psnr(zero, eighth) == doctest::Approx(18.061799739838872).epsilon(1e-14));
    Image one_off(2, 2, 0.5f);
    one_off(1, 0) = 1.0f;  // one pixel of four off by 0.5: MSE = 0.0625
    CHECK(psnr(Image(2, 2, 0.5f), one_off) == doctest::Approx(12.041199826559248).epsilon(1e-14));
    CHECK(psnr(one_off, Image(2, 2, 0.5f)) == psnr(Image(2, 2, 0.5f), one_off));
    const BasicImage<double> a(3, 5, 0.2), b(3, 5, 0.3);  // MSE 0.01 → 20 dB
    CHECK(psnr(a, b) == doctest::Approx(20.0).epsilon(1e-12));
    // Identical images: +infinity by definition (MSE = 0).
    const double same = psnr(one_off, one_off);
    CHECK(std::isinf(same));
    CHECK(same > 0);
    // Errors.
    CHECK_THROWS_WITH_AS(psnr(Image(2, 3), Image(3, 2)), "prodeb: mse: image sizes differ (3x2 vs 2x3)", std::invalid_argument);
    CHECK_THROWS_AS(psnr(Image(), Image()), std::invalid_argument);
    Image bad(2, 2, 0.5f);
    bad(0, 1) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(psnr(bad, one_off), std::domain_error);
    CHECK_THROWS_AS(psnr(one_off, bad), std::domain_error);
}
}  // namespace test_metrics
