// SPDX-License-Identifier: MIT
// Tests of the classical methods (docs/design.md §4): Zhang–Nayar, the least-squares upper limit, the
// closed-form edge intensification and the uncompensated projection. The optimised code is checked
// against plain double-precision transcriptions that build F as a dense matrix straight from the
// §3 formula (scatter form), plus the stiff and extreme cases: σ = 0, σ = 20, all-0 / all-1 /
// saturated targets, unattainable targets (a = 1e-3), odd sizes, NaN and invalid parameters.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace test_baselines {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using test_helpers::max_abs_diff;
using test_helpers::random_image;
using test_helpers::uniform01;

// A textured target: smooth shading, a step edge and fine stripes, scaled by s.
Image textured_target(std::size_t h, std::size_t w, double s = 1.0 / (1.15 * 1.15)) {
    Image t(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            double v = 0.5 + 0.3 * std::sin(0.4 * static_cast<double>(i)) * std::cos(0.3 * static_cast<double>(j));
            if (j > w / 2) v = ((i / 2) % 2) ? 0.95 : 0.1;
            t(i, j) = static_cast<float>(s * std::clamp(v, 0.0, 1.0));
        }
    return t;
}

// A smooth σ-map in [lo, hi], quantised to 1/8 px like one from an 8-bit depth map (neighbours share
// σ, which keeps the blur's tap cache warm and the tests fast), and the attenuation of a depth ramp
// (a in [1/1.15², 1]).
Image smooth_sigma(std::size_t h, std::size_t w, float lo, float hi) {
    Image s(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double f = 0.5 + 0.5 * std::sin(3.0 * static_cast<double>(i) / static_cast<double>(h) + 2.0 * static_cast<double>(j) / static_cast<double>(w));
            s(i, j) = static_cast<float>(std::clamp(std::round(8.0 * (lo + (hi - lo) * f)) / 8.0, double(lo), double(hi)));
        }
    return s;
}
Image ramp_attenuation(std::size_t h, std::size_t w) {
    Image a(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double ri = 0.15 * static_cast<double>(i + j) / static_cast<double>(h + w) + 1.0;
            a(i, j) = static_cast<float>(1.0 / (ri * ri));
        }
    return a;
}

Image scaled(const Image& x, float s) {
    Image y(x.extent());
    for (std::size_t i = 0; i < x.size(); ++i) y[i] = x[i] * s;
    return y;
}

// Dense F (row = destination, column = source) from docs/design.md §3, in double: source y with s = σ(y)
// sends g(di)g(dj)/Z(y) to y + (di, dj), |di|, |dj| ≤ ceil(3s), Z over the in-image part; then a.
struct Dense {
    std::size_t n = 0;
    std::vector<double> m;  // n×n
    double operator()(std::size_t dst, std::size_t src) const { return m[dst * n + src]; }
};
Dense dense_forward(const Image& sigma, const Image& atten) {
    const std::ptrdiff_t h = static_cast<std::ptrdiff_t>(sigma.height()), w = static_cast<std::ptrdiff_t>(sigma.width());
    Dense d;
    d.n = sigma.size();
    d.m.assign(d.n * d.n, 0.0);
    for (std::ptrdiff_t i = 0; i < h; ++i)
        for (std::ptrdiff_t j = 0; j < w; ++j) {
            const double s = sigma(static_cast<std::size_t>(i), static_cast<std::size_t>(j));
            const std::size_t src = static_cast<std::size_t>(i * w + j);
            if (s == 0.0) {
                d.m[src * d.n + src] = 1.0;
                continue;
            }
            const std::ptrdiff_t r = static_cast<std::ptrdiff_t>(std::ceil(3.0 * s));
            double z = 0.0;
            std::vector<std::pair<std::size_t, double>> taps;
            for (std::ptrdiff_t di = -r; di <= r; ++di)
                for (std::ptrdiff_t dj = -r; dj <= r; ++dj) {
                    const std::ptrdiff_t y = i + di, x = j + dj;
                    if (y < 0 || y >= h || x < 0 || x >= w) continue;
                    const double g = std::exp(-double(di * di) / (2 * s * s)) * std::exp(-double(dj * dj) / (2 * s * s));
                    z += g;
                    taps.emplace_back(static_cast<std::size_t>(y * w + x), g);
                }
            for (auto [dst, g] : taps) d.m[dst * d.n + src] = g / z;
        }
    for (std::size_t dst = 0; dst < d.n; ++dst)
        for (std::size_t src = 0; src < d.n; ++src) d.m[dst * d.n + src] *= atten[dst];
    return d;
}
std::vector<double> mul(const Dense& d, const std::vector<double>& x) {
    std::vector<double> y(d.n, 0.0);
    for (std::size_t i = 0; i < d.n; ++i)
        for (std::size_t k = 0; k < d.n; ++k) y[i] += d(i, k) * x[k];
    return y;
}
std::vector<double> mul_t(const Dense& d, const std::vector<double>& x) {
    std::vector<double> y(d.n, 0.0);
    for (std::size_t i = 0; i < d.n; ++i)
        for (std::size_t k = 0; k < d.n; ++k) y[k] += d(i, k) * x[i];
    return y;
}
double sq_dist(const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return s;
}
std::vector<double> as_vec(const Image& x) { return std::vector<double>(x.data(), x.data() + x.size()); }

// Plain Zhang–Nayar (docs/design.md §4 as written, no safeguard) in double with the dense F.
std::vector<double> reference_zhang_nayar(const Dense& f, const std::vector<double>& t, int iters) {
    std::vector<double> p(t);
    for (double& v : p) v = std::clamp(v, 0.0, 1.0);
    for (int k = 0; k < iters; ++k) {
        std::vector<double> r = mul(f, p);
        for (std::size_t i = 0; i < r.size(); ++i) r[i] -= t[i];
        std::vector<double> g = mul_t(f, r);
        double gg = 0;
        for (std::size_t i = 0; i < g.size(); ++i) {
            if ((p[i] <= 0 && g[i] > 0) || (p[i] >= 1 && g[i] < 0)) g[i] = 0;
            gg += g[i] * g[i];
        }
        if (gg == 0) break;
        const std::vector<double> fg = mul(f, g);
        double c = 0;
        for (double v : fg) c += v * v;
        const double alpha = gg / c;
        for (std::size_t i = 0; i < p.size(); ++i) p[i] = std::clamp(p[i] - alpha * g[i], 0.0, 1.0);
    }
    return p;
}

// Plain projected gradient to (near) convergence in double: the reference least-squares optimum.
std::vector<double> reference_optimum(const Dense& f, const std::vector<double>& t, double L, int iters) {
    std::vector<double> p(t), pp(t);
    for (double& v : p) v = std::clamp(v, 0.0, 1.0);
    pp = p;
    double tk = 1;
    for (int k = 0; k < iters; ++k) {  // FISTA in double, restarted when the momentum hurts
        const double tn = 0.5 * (1 + std::sqrt(1 + 4 * tk * tk));
        std::vector<double> y(p.size());
        for (std::size_t i = 0; i < p.size(); ++i) y[i] = p[i] + (tk - 1) / tn * (p[i] - pp[i]);
        std::vector<double> r = mul(f, y);
        for (std::size_t i = 0; i < r.size(); ++i) r[i] -= t[i];
        const std::vector<double> g = mul_t(f, r);
        pp = p;
        double against = 0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            p[i] = std::clamp(y[i] - g[i] / L, 0.0, 1.0);
            against += (y[i] - p[i]) * (p[i] - pp[i]);
        }
        tk = against > 0 ? 1.0 : tn;
    }
    return p;
}

void check_in_unit_range(const Image& p) {
    for (std::size_t i = 0; i < p.size(); ++i) {
        REQUIRE(std::isfinite(p[i]));
        REQUIRE(p[i] >= 0.0f);
        REQUIRE(p[i] <= 1.0f);
    }
}

void check_non_increasing(const std::vector<double>& h) {
    for (std::size_t k = 1; k < h.size(); ++k) {
        INFO("iteration " << k << ": " << h[k - 1] << " -> " << h[k]);
        CHECK(h[k] <= h[k - 1]);
    }
}

}  // namespace

TEST_CASE("baselines: Zhang-Nayar matches a plain double-precision transcription with a dense F") {
    const std::size_t h = 9, w = 11;
    const Image sigma = smooth_sigma(h, w, 0.0f, 2.5f), atten = ramp_attenuation(h, w);
    const ForwardModel model(sigma, atten);
    const Dense f = dense_forward(sigma, atten);
    const Image t = textured_target(h, w);
    const std::vector<double> ref = reference_zhang_nayar(f, as_vec(t), 10);
    for (bool incremental : {false, true}) {
        ZhangNayarOptions o;
        o.incremental_forward = incremental;
        o.monotone = false;  // the algorithm exactly as written
        const BaselineResult r = zhang_nayar(t, model, o);
        CHECK(r.iterations == 10);
        CHECK(r.stop == StopReason::iteration_limit);
        CHECK(r.objective_history.size() == 11);
        CHECK(max_abs_diff(r.projector, ref) < 2e-4);
        CHECK(r.objective == doctest::Approx(sq_dist(mul(f, ref), as_vec(t))).epsilon(1e-3));
        // The reported objective is the true one at the returned P.
        CHECK(r.objective == doctest::Approx(least_squares_objective(model, r.projector, t)).epsilon(1e-5));
        // Applications counted honestly: 1 + 3 per iteration when computed directly.
        if (!incremental) CHECK(r.forward_applications == 31);
        if (incremental) CHECK(r.forward_applications + r.sparse_applications <= 31);
        // The safeguarded default takes the same steps here (no increase to prevent).
        const BaselineResult d = zhang_nayar(t, model, ZhangNayarOptions{.incremental_forward = incremental});
        CHECK(d.backtracks == 0);
        CHECK(max_abs_diff(d.projector, as_vec(r.projector)) == 0.0);
    }
}

TEST_CASE("baselines: sigma = 0 -- Zhang-Nayar reaches T'/a") {
    const std::size_t h = 12, w = 10;
    const Image sigma(h, w, 0.0f);
    const Image t = textured_target(h, w);
    SUBCASE("a = 1: P = T' at once") {
        const ForwardModel model(sigma, Image(h, w, 1.0f));
        const BaselineResult r = zhang_nayar(t, model);
        CHECK(r.iterations == 0);
        CHECK(r.stop == StopReason::optimal);
        CHECK(r.objective == 0.0);
        CHECK(max_abs_diff(r.projector, as_vec(t)) == 0.0);
    }
    SUBCASE("uniform a = 0.8: one step, P = T'/a") {
        const ForwardModel model(sigma, Image(h, w, 0.8f));
        const BaselineResult r = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 2});
        CHECK(r.iterations <= 2);
        std::vector<double> q = as_vec(t);
        for (double& v : q) v /= 0.8f;
        CHECK(max_abs_diff(r.projector, q) < 1e-6);
        CHECK(r.objective < 1e-10);
        CHECK(r.bounds.attainable);
    }
    SUBCASE("a varying in [1/1.15^2, 1]: within 2 iterations to 5e-3, converges with more") {
        const Image a = ramp_attenuation(h, w);
        const ForwardModel model(sigma, a);
        const BaselineResult r2 = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 2});
        const Image fp = model.apply(r2.projector);
        double worst = 0;
        for (std::size_t i = 0; i < t.size(); ++i) worst = std::max(worst, std::fabs(double(fp[i]) - double(t[i])));
        CHECK(worst < 5e-3);
        CHECK(r2.objective < 1e-3 * r2.objective_history.front());
        const BaselineResult r10 = zhang_nayar(t, model);
        CHECK(r10.objective < 1e-9);
        CHECK(r10.bounds.attainable);
        CHECK(r10.bounds.unattainable_fraction == 0.0);
    }
}

TEST_CASE("baselines: sigma = 20 px (ill-conditioned) -- finite, bounded, objective never increases") {
    const std::size_t h = 24, w = 27;  // every 121x121 window covers the whole image
    const Image sigma(h, w, 20.0f), atten = ramp_attenuation(h, w);
    const ForwardModel model(sigma, atten);
    const float s = static_cast<float>(1.0 / (1.15 * 1.15));
    Image checker(h, w), edge(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            checker(i, j) = ((i / 4 + j / 4) % 2) ? 1.0f : 0.0f;  // saturated checkerboard (T' = T: s = 1)
            edge(i, j) = j < w / 2 ? s : 0.0f;
        }
    const std::vector<Image> targets = {random_image(h, w, 5, 0.0f, s), Image(h, w, 0.0f), Image(h, w, s), Image(h, w, 1.0f), checker,
                                        scaled(checker, s), edge};
    for (std::size_t k = 0; k < targets.size(); ++k) {
        INFO("target " << k);
        const Image& t = targets[k];
        for (bool incremental : {true, false}) {
            if (!incremental && k % 2 == 1) continue;  // the direct path on every other target suffices
            const BaselineResult r = zhang_nayar(t, model, ZhangNayarOptions{.incremental_forward = incremental});
            check_in_unit_range(r.projector);
            REQUIRE(std::isfinite(r.objective));
            check_non_increasing(r.objective_history);
            CHECK(r.objective_history.size() == static_cast<std::size_t>(r.iterations) + 1);
            CHECK(r.objective == doctest::Approx(least_squares_objective(model, r.projector, t)).epsilon(1e-4));
            const BaselineResult none = run_baseline(Baseline::none, t, model);
            CHECK(r.objective <= none.objective);
        }
        // Without the safeguard the plain algorithm stays finite and bounded too.
        const BaselineResult plain = zhang_nayar(t, model, ZhangNayarOptions{.monotone = false});
        check_in_unit_range(plain.projector);
        CHECK(std::isfinite(plain.objective));
    }
    // All-zero target: P = 0 is optimal at once.
    const BaselineResult zero = zhang_nayar(targets[1], model);
    CHECK(zero.stop == StopReason::optimal);
    CHECK(zero.iterations == 0);
    CHECK(zero.objective == 0.0);
    CHECK(zero.bounds.at_zero_fraction == 1.0);
}

TEST_CASE("baselines: an unattainable target (a = 1e-3) is reported, not clipped silently") {
    const std::size_t h = 10, w = 13;
    const Image sigma = smooth_sigma(h, w, 0.0f, 2.0f);
    const ForwardModel model(sigma, Image(h, w, 1e-3f));
    const Image t = textured_target(h, w);
    for (Baseline m : {Baseline::none, Baseline::closed_form, Baseline::zhang_nayar, Baseline::upper_limit}) {
        INFO(baseline_name(m));
        const BaselineResult r = run_baseline(m, t, model);
        check_in_unit_range(r.projector);
        CHECK_FALSE(r.bounds.attainable);
        CHECK(r.bounds.unattainable_fraction == 1.0);
        CHECK(r.bounds.max_target_ratio > 100.0);
    }
    const BaselineResult zn = zhang_nayar(t, model);
    CHECK(zn.bounds.at_one_fraction == 1.0);  // full power everywhere is the best it can do
    CHECK(zn.bounds.saturated_fraction == 1.0);
    CHECK(zn.bounds.clipped_fraction == 1.0);
    CHECK(zn.stop == StopReason::optimal);
    // A partly unattainable target: only the pixels with T' > a are counted.
    Image a(h, w, 1.0f);
    for (std::size_t j = 0; j < w; ++j) a(0, j) = 1e-3f;
    const BaselineResult part = zhang_nayar(t, ForwardModel(sigma, a));
    CHECK_FALSE(part.bounds.attainable);
    CHECK(part.bounds.unattainable_fraction == doctest::Approx(double(w) / double(h * w)));
    // The scaled default target with the default attenuation is attainable.
    const BaselineResult ok = zhang_nayar(t, ForwardModel(sigma, ramp_attenuation(h, w)));
    CHECK(ok.bounds.attainable);
    CHECK(ok.bounds.max_target_ratio <= 1.0 + attainable_slack);
}

TEST_CASE("baselines: upper limit converges to the KKT point, and upper <= Zhang-Nayar-10 <= none") {
    const std::size_t h = 12, w = 16;
    const Image sigma = smooth_sigma(h, w, 0.3f, 1.5f), atten = ramp_attenuation(h, w);
    const ForwardModel model(sigma, atten);
    Image t = textured_target(h, w);
    for (std::size_t i = 0; i < h; ++i)  // smooth shading and one step edge on the right
        for (std::size_t j = w / 2 + 1; j < w; ++j) t(i, j) = i > h / 2 ? 0.7f : 0.08f;
    const BaselineResult ul = upper_limit(t, model, UpperLimitOptions{.max_iterations = 6000, .tolerance = 1e-6});
    check_in_unit_range(ul.projector);
    CHECK(ul.stop == StopReason::tolerance);
    CHECK(ul.iterations < 6000);
    // KKT: the projected gradient vanishes (reported and recomputed).
    CHECK(ul.kkt_residual < 1e-5);
    CHECK(projected_gradient_max(model, ul.projector, t) < 1e-5);
    CHECK(ul.bounds.saturated_fraction > 0.0);  // the edges do need the bounds here
    const BaselineResult zn = zhang_nayar(t, model);
    const BaselineResult none = uncompensated(t, model);
    const BaselineResult cf = closed_form(t, model);
    CHECK(ul.objective <= zn.objective);
    CHECK(zn.objective <= none.objective);
    CHECK(ul.objective <= cf.objective);
    CHECK(cf.objective < none.objective);
    // The quality ladder in PSNR of F(P) against T' too.
    CHECK(psnr(model.apply(ul.projector), t) >= psnr(model.apply(zn.projector), t));
    CHECK(psnr(model.apply(zn.projector), t) > psnr(model.apply(none.projector), t));
}

TEST_CASE("baselines: upper limit matches a double-precision optimum with a dense F") {
    const std::size_t h = 8, w = 9;
    const Image sigma = smooth_sigma(h, w, 0.0f, 1.8f), atten = ramp_attenuation(h, w);
    const ForwardModel model(sigma, atten);
    const Dense f = dense_forward(sigma, atten);
    const Image t = textured_target(h, w);
    // λmax of FᵀF by many double power iterations.
    std::vector<double> v(f.n, 1.0);
    double lmax = 0;
    for (int k = 0; k < 3000; ++k) {
        const std::vector<double> u = mul_t(f, mul(f, v));
        double nv = 0, uv = 0;
        for (std::size_t i = 0; i < v.size(); ++i) {
            nv += v[i] * v[i];
            uv += u[i] * v[i];
        }
        lmax = uv / nv;
        double m = 0;
        for (double x : u) m = std::max(m, std::fabs(x));
        for (std::size_t i = 0; i < v.size(); ++i) v[i] = u[i] / m;
    }
    const LipschitzEstimate le = lipschitz_estimate(model, 50, 1.1);
    CHECK(le.power <= lmax * (1 + 1e-5));
    CHECK(le.power >= 0.9 * lmax);
    CHECK(le.L >= lmax);
    CHECK(le.L <= le.bound);
    CHECK(le.bound >= lmax * (1 - 1e-6));
    const std::vector<double> ref = reference_optimum(f, as_vec(t), lmax * 1.01, 6000);
    const double ref_objective = sq_dist(mul(f, ref), as_vec(t));
    // Default tolerance (relative change 1e-7): the objective is converged.
    const BaselineResult ul = upper_limit(t, model, UpperLimitOptions{.max_iterations = 6000});
    CHECK(ul.stop == StopReason::tolerance);
    CHECK(ul.objective == doctest::Approx(ref_objective).epsilon(1e-6));
    // Tolerance 0: runs to the floating-point fixed point, which is the optimum pixel by pixel.
    const BaselineResult fixed = upper_limit(t, model, UpperLimitOptions{.max_iterations = 6000, .tolerance = 0.0});
    CHECK(fixed.stop == StopReason::tolerance);
    CHECK(max_abs_diff(fixed.projector, ref) < 1e-4);
    CHECK(fixed.objective == doctest::Approx(ref_objective).epsilon(1e-6));
}

TEST_CASE("baselines: Zhang-Nayar from a given start (warm start: network + refinement)") {
    const std::size_t h = 14, w = 18;
    const Image sigma = smooth_sigma(h, w, 0.3f, 2.0f), atten = ramp_attenuation(h, w);
    const ForwardModel model(sigma, atten);
    const Image t = textured_target(h, w);
    // Starting from clip(T') is the default run, bit for bit.
    const BaselineResult cold = zhang_nayar(t, model);
    Image t0 = t;
    for (std::size_t i = 0; i < t0.size(); ++i) t0[i] = std::min(1.0f, std::max(0.0f, t0[i]));
    const BaselineResult same = zhang_nayar(t, model, ZhangNayarOptions{.start = &t0});
    CHECK(std::equal(same.projector.data(), same.projector.data() + same.projector.size(), cold.projector.data()));
    // 10 iterations from Zhang-Nayar-10's result continue its path: Zhang-Nayar-20 up to rounding
    // (the continued run recomputes F p where the long one derives it by linearity).
    const BaselineResult twenty = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 20});
    const BaselineResult resumed = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 10, .start = &cold.projector});
    CHECK(resumed.objective == doctest::Approx(twenty.objective).epsilon(1e-4));
    CHECK(resumed.objective_history.front() == doctest::Approx(cold.objective).epsilon(1e-6));
    // A start near the optimum (the upper limit's P) needs no iteration to beat a cold start.
    const BaselineResult ul = upper_limit(t, model, UpperLimitOptions{.max_iterations = 3000, .tolerance = 1e-7});
    const BaselineResult warm = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 2, .start = &ul.projector});
    CHECK(warm.objective <= cold.objective);
    CHECK(warm.objective <= ul.objective * (1.0 + 1e-3) + 1e-9);
    // Bad starts are clear errors.
    const Image wrong(h, w + 1, 0.5f);
    CHECK_THROWS_WITH_AS(zhang_nayar(t, model, ZhangNayarOptions{.start = &wrong}), doctest::Contains("the start is"), std::invalid_argument);
    Image outside = t0;
    outside(2, 3) = 1.5f;
    CHECK_THROWS_WITH_AS(zhang_nayar(t, model, ZhangNayarOptions{.start = &outside}), doctest::Contains("row 2, column 3 is outside [0, 1]"),
                         std::domain_error);
    outside(2, 3) = std::nanf("");
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.start = &outside}), std::domain_error);
}

TEST_CASE("baselines: closed form equals plain loops") {
    const std::size_t h = 11, w = 13;
    const Image sigma = smooth_sigma(h, w, 0.0f, 2.2f);
    Image atten = ramp_attenuation(h, w);
    atten(3, 4) = 0.05f;  // forces a value above 1 (clipped and counted)
    const ForwardModel model(sigma, atten);
    Image t = textured_target(h, w);
    t(0, 0) = 0.0f;
    t(5, 5) = 0.0f;
    const Dense f = dense_forward(sigma, Image(h, w, 1.0f));  // A alone
    const std::vector<double> at = mul(f, as_vec(t));
    const BaselineResult r = closed_form(t, model);
    std::size_t over = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        double want = 0.0;
        if (t[i] > 0 && at[i] > 0) want = double(t[i]) * t[i] / at[i] / atten[i];
        over += want > 1.0;
        want = std::min(want, 1.0);
        INFO("pixel " << i);
        CHECK(std::fabs(r.projector[i] - want) < 2e-6);
    }
    CHECK(over >= 1);
    CHECK(r.projector(0, 0) == 0.0f);
    CHECK(r.projector(5, 5) == 0.0f);
    CHECK(r.projector(3, 4) == 1.0f);
    CHECK(r.bounds.clipped_fraction == doctest::Approx(double(over) / double(t.size())));
    CHECK(r.objective == doctest::Approx(least_squares_objective(model, r.projector, t)).epsilon(1e-6));
    CHECK(r.stop == StopReason::direct);
    // A zero target gives P = 0 (no division by zero).
    const BaselineResult z = closed_form(Image(h, w, 0.0f), model);
    for (std::size_t i = 0; i < z.projector.size(); ++i) REQUIRE(z.projector[i] == 0.0f);
}

TEST_CASE("baselines: any size (1x1, 5x7, 37x53) for every method") {
    for (const auto& size : std::vector<std::pair<std::size_t, std::size_t>>{{1, 1}, {5, 7}, {37, 53}, {1, 9}, {6, 1}}) {
        const std::size_t h = size.first, w = size.second;
        INFO(h << "x" << w);
        const Image sigma = smooth_sigma(h, w, 0.0f, 3.0f), atten = ramp_attenuation(h, w);
        const ForwardModel model(sigma, atten);
        const Image t = random_image(h, w, 11, 0.0f, 0.75f);
        const BaselineResult none = uncompensated(t, model);
        for (Baseline m : {Baseline::none, Baseline::closed_form, Baseline::zhang_nayar, Baseline::upper_limit}) {
            INFO(baseline_name(m));
            BaselineOptions o;
            o.upper_limit.max_iterations = 60;
            const BaselineResult r = run_baseline(m, t, model, o);
            REQUIRE(r.projector.height() == h);
            REQUIRE(r.projector.width() == w);
            check_in_unit_range(r.projector);
            CHECK(std::isfinite(r.objective));
            if (m == Baseline::zhang_nayar || m == Baseline::upper_limit) CHECK(r.objective <= none.objective);
        }
    }
    // 1x1: the blur is the identity (the window is the pixel), so P = T'/a exactly.
    const ForwardModel one(Image(1, 1, 5.0f), Image(1, 1, 0.9f));
    const BaselineResult r = zhang_nayar(Image(1, 1, 0.45f), one);
    CHECK(r.projector[0] == doctest::Approx(0.5).epsilon(1e-6));
}

TEST_CASE("baselines: NaN, negative and mis-sized targets are rejected") {
    const std::size_t h = 6, w = 7;
    const ForwardModel model(smooth_sigma(h, w, 0.0f, 1.0f), ramp_attenuation(h, w));
    Image nan_t = textured_target(h, w), inf_t = nan_t, neg_t = nan_t;
    nan_t(2, 3) = std::numeric_limits<float>::quiet_NaN();
    inf_t(1, 1) = std::numeric_limits<float>::infinity();
    neg_t(4, 0) = -0.1f;
    for (Baseline m : {Baseline::none, Baseline::closed_form, Baseline::zhang_nayar, Baseline::upper_limit}) {
        INFO(baseline_name(m));
        CHECK_THROWS_AS(run_baseline(m, nan_t, model), std::domain_error);
        CHECK_THROWS_AS(run_baseline(m, inf_t, model), std::domain_error);
        CHECK_THROWS_AS(run_baseline(m, neg_t, model), std::domain_error);
        CHECK_THROWS_AS(run_baseline(m, Image(h + 1, w), model), std::invalid_argument);
    }
}

TEST_CASE("baselines: invalid parameters are rejected") {
    const ForwardModel model(Image(4, 4, 1.0f), Image(4, 4, 1.0f));
    const Image t(4, 4, 0.5f);
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.iterations = -1}), std::invalid_argument);
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.tolerance = -1e-3}), std::invalid_argument);
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.tolerance = nan}), std::invalid_argument);
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.tolerance = inf}), std::invalid_argument);
    CHECK_THROWS_AS(zhang_nayar(t, model, ZhangNayarOptions{.max_backtracks = -1}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.max_iterations = -1}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.tolerance = nan}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.tolerance = -1.0}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.power_iterations = 0}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.lipschitz_safety = 0.5}), std::invalid_argument);
    CHECK_THROWS_AS(upper_limit(t, model, UpperLimitOptions{.lipschitz_safety = nan}), std::invalid_argument);
    CHECK_THROWS_AS(lipschitz_estimate(model, 0), std::invalid_argument);
    // 0 iterations is valid: P = clip(T').
    const BaselineResult r = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 0});
    CHECK(r.iterations == 0);
    CHECK(r.objective_history.size() == 1);
    CHECK(max_abs_diff(r.projector, as_vec(t)) == 0.0);
    const BaselineResult u = upper_limit(t, model, UpperLimitOptions{.max_iterations = 0});
    CHECK(u.iterations == 0);
    CHECK(max_abs_diff(u.projector, as_vec(t)) == 0.0);
}

TEST_CASE("baselines: Zhang-Nayar tolerance stops early and reports it") {
    const std::size_t h = 16, w = 18;
    const ForwardModel model(smooth_sigma(h, w, 0.5f, 2.0f), ramp_attenuation(h, w));
    const Image t = textured_target(h, w);
    const BaselineResult r = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 300, .tolerance = 1e-2});
    CHECK(r.stop == StopReason::tolerance);
    CHECK(r.iterations < 300);
    CHECK(r.objective_history.size() == static_cast<std::size_t>(r.iterations) + 1);
    check_non_increasing(r.objective_history);
    const BaselineResult longer = zhang_nayar(t, model, ZhangNayarOptions{.iterations = 300, .tolerance = 1e-3});
    CHECK(longer.iterations > r.iterations);
    CHECK(longer.objective <= r.objective);
}

TEST_CASE("baselines: results do not depend on the thread count") {
    // Large enough (> detail::serial_pixel_limit) for the elementwise passes to be threaded too.
    const std::size_t h = 184, w = 180;
    static_assert(184 * 180 > detail::serial_pixel_limit);
    const ForwardModel model(smooth_sigma(h, w, 0.0f, 0.6f), ramp_attenuation(h, w));  // small windows: cheap
    const Image t = textured_target(h, w);
    std::vector<BaselineResult> runs;
    for (std::size_t threads : {1, 2, 3}) {
        set_num_threads(threads);
        runs.push_back(zhang_nayar(t, model, ZhangNayarOptions{.iterations = 3}));
        runs.push_back(upper_limit(t, model, UpperLimitOptions{.max_iterations = 3, .power_iterations = 2}));
    }
    set_num_threads(0);
    for (std::size_t k = 2; k < runs.size(); ++k) {
        const BaselineResult &a = runs[k % 2], &b = runs[k];
        CHECK(a.objective == b.objective);
        CHECK(max_abs_diff(a.projector, as_vec(b.projector)) == 0.0);
    }
}

TEST_CASE("baselines: method names and dispatch") {
    for (Baseline m : all_baselines) {
        CHECK(parse_baseline(baseline_name(m)) == m);
        CHECK(find_baseline(baseline_name(m)).value() == m);
    }
    CHECK(parse_baseline("zhang-nayar") == Baseline::zhang_nayar);
    CHECK(parse_baseline("closed-form") == Baseline::closed_form);
    CHECK_FALSE(find_baseline("Zhang-Nayar").has_value());
    CHECK_FALSE(find_baseline("").has_value());
    CHECK_THROWS_AS(parse_baseline("zhang_nayar"), std::invalid_argument);
    CHECK(baseline_names() == "none|closed-form|zhang-nayar|upper-limit|wiener");
    const std::size_t h = 20, w = 24;
    const ForwardModel model(smooth_sigma(h, w, 0.5f, 2.0f), ramp_attenuation(h, w));
    const Image t = textured_target(h, w);
    BaselineOptions o;
    o.zhang_nayar.iterations = 4;
    const BaselineResult a = run_baseline(Baseline::zhang_nayar, t, model, o), b = zhang_nayar(t, model, o.zhang_nayar);
    CHECK(a.iterations == 4);
    CHECK(max_abs_diff(a.projector, as_vec(b.projector)) == 0.0);
    // Wiener through the common interface: P in [0, 1], objective and report filled in.
    const BaselineResult wr = run_baseline(Baseline::wiener, t, model);
    check_in_unit_range(wr.projector);
    CHECK(wr.objective == doctest::Approx(least_squares_objective(model, wr.projector, t)));
    CHECK(wr.bounds.attainable);
    // The fast forward model works through the same templates.
    const FastForwardModel fast(smooth_sigma(h, w, 0.5f, 2.0f), ramp_attenuation(h, w), 6);
    const BaselineResult fz = zhang_nayar(t, fast);
    check_in_unit_range(fz.projector);
    CHECK(fz.objective < uncompensated(t, fast).objective);
}
}  // namespace test_baselines
