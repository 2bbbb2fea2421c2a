// SPDX-License-Identifier: MIT
// Tests of the σ-map calibration from a projected dot pattern (docs/design.md §4, last bullet): pattern
// geometry and option checks, the dot model against the forward model, recovery accuracy on smooth
// depth maps, compensation with the recovered map, and the reporting of missing, merged, border and
// displaced dots.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace test_calibration {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

// Depth of a tilted plane from lo (top-left) to hi (bottom-right).
Image tilted_plane(std::size_t h, std::size_t w, double lo, double hi) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j)
            d(i, j) = static_cast<float>(lo + (hi - lo) * (0.6 * static_cast<double>(j) / static_cast<double>(w - 1) +
                                                           0.4 * static_cast<double>(i) / static_cast<double>(h - 1)));
    return d;
}

// A smooth Gaussian bump on a base level.
Image smooth_bump(std::size_t h, std::size_t w, double base, double amp) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = (static_cast<double>(i) - 0.45 * static_cast<double>(h)) / (0.3 * static_cast<double>(h));
            const double x = (static_cast<double>(j) - 0.55 * static_cast<double>(w)) / (0.3 * static_cast<double>(w));
            d(i, j) = static_cast<float>(base + amp * std::exp(-0.5 * (x * x + y * y)));
        }
    return d;
}

// A scene with constant σ: depth 255, focus 0, blur gain σ (a = 1/1.15² everywhere).
struct ConstantScene {
    Image depth;
    SceneParams params;
};
ConstantScene constant_sigma(std::size_t h, std::size_t w, double sigma) {
    ConstantScene s{Image(h, w, 255.0f), SceneParams{}};
    s.params.blur_gain = sigma;
    return s;
}

// A test target in [0, 1]: gratings, a bright square and smooth shading.
Image test_target(std::size_t h, std::size_t w) {
    Image t(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = static_cast<double>(i), x = static_cast<double>(j);
            double v = 0.5 + 0.25 * std::sin(x * 0.35) * std::cos(y * 0.21) + 0.15 * std::sin((x + y) * 0.05);
            if (i > h / 4 && i < h / 2 && j > w / 5 && j < w / 2) v = 0.95;
            if (((i / 8) + (j / 8)) % 2 == 0 && i > 3 * h / 5 && j > 3 * w / 5) v = 0.1;
            t(i, j) = static_cast<float>(std::clamp(v, 0.0, 1.0));
        }
    return t;
}

double truth_at(const Image& truth, const DotFit& d) {
    return truth(static_cast<std::size_t>(std::lround(d.y)), static_cast<std::size_t>(std::lround(d.x)));
}

CalibrationOptions partial_options(double min_fraction = 0.0) {
    CalibrationOptions o;
    o.allow_partial = true;
    o.min_usable_fraction = min_fraction;
    return o;
}

// Runs f, expects std::runtime_error whose message contains every word.
template <class F>
void require_runtime_error_with(F&& f, std::initializer_list<const char*> words) {
    bool thrown = false;
    try {
        f();
    } catch (const std::runtime_error& e) {
        thrown = true;
        const std::string msg = e.what();
        INFO(msg);
        CHECK(msg.rfind("prodeb: ", 0) == 0);
        for (const char* w : words) CHECK(msg.find(w) != std::string::npos);
    }
    CHECK(thrown);
}

}  // namespace

TEST_CASE("calibration: dot pattern geometry and rendering") {
    const DotPattern p = make_dot_pattern(Extent{256, 256});
    CHECK(p.grid == 17);
    CHECK(p.dot_size == 3);
    CHECK(p.spacing_y == 15);
    CHECK(p.spacing_x == 15);
    // Boxes start at 6, 21, …, 246: centres 7 … 247, margins 7 and 8 px.
    CHECK(p.box_rows.front() == 6);
    CHECK(p.box_rows.back() == 246);
    CHECK(p.centre_x(0) == doctest::Approx(7.0));
    CHECK(p.centre_x(16) == doctest::Approx(247.0));
    const Image img = render_dot_pattern(p);
    std::size_t on = 0, other = 0;
    for (std::size_t i = 0; i < img.size(); ++i) {
        on += img[i] == 1.0f;
        other += img[i] != 1.0f && img[i] != 0.0f;
    }
    CHECK(on == 289u * 9u);
    CHECK(other == 0u);
    CHECK(img(7, 7) == 1.0f);
    CHECK(img(6, 6) == 1.0f);
    CHECK(img(5, 7) == 0.0f);
    CHECK(img(9, 7) == 0.0f);

    // Per-axis automatic spacing for a wide image; an explicit spacing for both axes.
    const DotPattern q = make_dot_pattern(Extent{768, 1024});
    CHECK(q.spacing_y == 45);
    CHECK(q.spacing_x == 60);
    // Centred to within a pixel (the leftover pixel of an odd margin goes to the far side).
    CHECK(std::fabs(q.centre_y(0) + q.centre_y(16) - 767.0) <= 1.0);
    CHECK(std::fabs(q.centre_x(0) + q.centre_x(16) - 1023.0) <= 1.0);
    CHECK(q.centre_y(0) >= 22.0);
    CHECK(q.centre_x(0) >= 30.0);
    DotPatternOptions o;
    o.spacing = 20;
    o.dot_size = 4;
    o.grid = 5;
    o.background_level = 0.25;
    const DotPattern r = make_dot_pattern(Extent{100, 120}, o);
    CHECK(r.spacing_y == 20);
    CHECK(r.spacing_x == 20);
    CHECK(r.centre_y(0) == doctest::Approx(static_cast<double>(r.box_rows[0]) + 1.5));  // even dot: sub-pixel centre
    const Image ri = render_dot_pattern(r);
    CHECK(ri(0, 0) == 0.25f);
    CHECK(ri(r.box_rows[2] + 3, r.box_cols[4]) == 1.0f);
}

TEST_CASE("calibration: absurd pattern, fit and calibration options are rejected") {
    const Extent e{256, 256};
    auto bad_pattern = [&](auto edit) {
        DotPatternOptions o;
        edit(o);
        CHECK_THROWS_AS((void)make_dot_pattern(e, o), std::invalid_argument);
    };
    bad_pattern([](DotPatternOptions& o) { o.grid = 1; });
    bad_pattern([](DotPatternOptions& o) { o.grid = -3; });
    bad_pattern([](DotPatternOptions& o) { o.dot_size = 0; });
    bad_pattern([](DotPatternOptions& o) { o.dot_size = -2; });
    bad_pattern([](DotPatternOptions& o) { o.spacing = -1; });
    bad_pattern([](DotPatternOptions& o) { o.spacing = 9; });                  // < 2·3 + 4
    bad_pattern([](DotPatternOptions& o) { o.spacing = 16; });                 // 16·16 + 3 > 256
    bad_pattern([](DotPatternOptions& o) { o.dot_size = 8; });                 // automatic spacing 15 < 20
    bad_pattern([](DotPatternOptions& o) { o.dot_level = 1.5; });
    bad_pattern([](DotPatternOptions& o) { o.background_level = 1.0; });       // not below the dots
    bad_pattern([](DotPatternOptions& o) { o.background_level = -0.1; });
    bad_pattern([](DotPatternOptions& o) { o.dot_level = std::nan(""); });
    CHECK_THROWS_AS((void)make_dot_pattern(Extent{64, 64}), std::invalid_argument);  // too small for 17×17
    CHECK_NOTHROW((void)make_dot_pattern(Extent{170, 170}));                          // exactly 10 px spacing

    const Image img(256, 256, 0.0f);
    const DotPattern p = make_dot_pattern(e);
    auto bad_fit = [&](auto edit) {
        CalibrationOptions o;
        edit(o.fit);
        CHECK_THROWS_AS((void)estimate_sigma_map(img, p, o), std::invalid_argument);
    };
    bad_fit([](DotFitOptions& o) { o.passes = 0; });
    bad_fit([](DotFitOptions& o) { o.min_snr = std::nan(""); });
    bad_fit([](DotFitOptions& o) { o.min_peak = -1.0; });
    bad_fit([](DotFitOptions& o) { o.max_sigma_per_spacing = 0.0; });
    bad_fit([](DotFitOptions& o) { o.max_sigma_per_spacing = 0.8; });
    bad_fit([](DotFitOptions& o) { o.max_offset = std::numeric_limits<double>::infinity(); });
    CalibrationOptions o;
    o.noise_sigma = -0.01;
    CHECK_THROWS_AS((void)calibrate_sigma_map(Image(256, 256, 100.0f), 0.0, {}, o), std::invalid_argument);
    o.noise_sigma = std::nan("");
    CHECK_THROWS_AS((void)calibrate_sigma_map(Image(256, 256, 100.0f), 0.0, {}, o), std::invalid_argument);
    o = {};
    o.min_usable_fraction = 1.5;
    CHECK_THROWS_AS((void)estimate_sigma_map(img, p, o), std::invalid_argument);
    // A capture of the wrong size, or an uninitialised pattern.
    CHECK_THROWS_AS((void)estimate_sigma_map(Image(200, 256), p), std::invalid_argument);
    CHECK_THROWS_AS((void)fit_dots(img, DotPattern{}), std::invalid_argument);
    CHECK_THROWS_AS((void)render_dot_pattern(DotPattern{}), std::invalid_argument);
}

TEST_CASE("calibration: NaN depth, focus and capture are rejected") {
    Image depth = tilted_plane(256, 256, 0, 255);
    depth(100, 31) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS((void)calibrate_sigma_map(depth, 128.0), std::domain_error);
    const Image good = tilted_plane(256, 256, 0, 255);
    CHECK_THROWS_AS((void)calibrate_sigma_map(good, std::nan("")), std::invalid_argument);
    CHECK_THROWS_AS((void)calibrate_sigma_map(good, 300.0), std::invalid_argument);
    SceneParams bad;
    bad.blur_gain = std::nan("");
    CHECK_THROWS_AS((void)calibrate_sigma_map(good, 128.0, bad), std::invalid_argument);
    Image capture(256, 256, 0.1f);
    capture(3, 4) = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS((void)estimate_sigma_map(capture, make_dot_pattern(capture.extent())), std::domain_error);
}

TEST_CASE("calibration: the dot model is the forward model's blurred dot") {
    // One 3×3 dot at constant σ through the exact forward model (a = 1) against the separable model
    // u(y)·u(x) the fit uses.
    for (double sigma : {0.0, 0.3, 0.8, 1.7, 3.0}) {
        DotPatternOptions po;
        po.grid = 2;
        po.spacing = 40;
        const DotPattern p = make_dot_pattern(Extent{64, 64}, po);
        const ForwardModel F(Image(64, 64, static_cast<float>(sigma)), Image(64, 64, 1.0f));
        const Image cap = F.apply(render_dot_pattern(p));
        detail::DotProfile prof;
        prof.set_sigma(sigma);
        std::vector<double> uy(64), ux(64);
        prof.profile(0, 64, static_cast<long>(p.box_rows[0]), 3, uy.data());
        prof.profile(0, 64, static_cast<long>(p.box_cols[0]), 3, ux.data());
        // Only the first dot's neighbourhood (the second is 40 px away).
        double worst = 0.0;
        for (std::size_t i = 0; i < 30; ++i)
            for (std::size_t j = 0; j < 30; ++j) worst = std::max(worst, std::fabs(cap(i, j) - uy[i] * ux[j]));
        INFO("sigma " << sigma);
        CHECK(worst < 2e-6);
    }
}

TEST_CASE("calibration: constant sigma is recovered accurately") {
    for (double sigma : {0.3, 0.5, 1.0, 2.0, 3.0}) {
        const ConstantScene s = constant_sigma(256, 256, sigma);
        const CalibrationResult r = calibrate_sigma_map(s.depth, 0.0, s.params);
        INFO("sigma " << sigma << ": " << r.summary());
        CHECK(r.counts.ok == 289);
        double worst = 0.0, worst_a = 0.0, worst_a_edge = 0.0;
        for (const DotFit& d : r.dots) {
            worst = std::max(worst, std::fabs(d.sigma - sigma));
            // The outer ring keeps the energy the image edge cuts off (§3: Z over the in-image
            // window), so it looks up to ~1.5 % brighter there.
            const bool edge = d.grid_row == 0 || d.grid_col == 0 || d.grid_row == 16 || d.grid_col == 16;
            double& w = edge ? worst_a_edge : worst_a;
            w = std::max(w, std::fabs(d.attenuation / (1.0 / (1.15 * 1.15)) - 1.0));
            CHECK(d.sigma_stderr >= 0.0);
        }
        CHECK(worst < 0.01);
        CHECK(worst_a < 2e-3);
        CHECK(worst_a_edge < 2e-2);
        const Image truth(256, 256, static_cast<float>(sigma));
        CHECK(sigma_map_rms_error(r.sigma_map, truth) < 0.01);
        CHECK(r.sigma_clamped == 0);
    }
}

TEST_CASE("calibration: smooth depth maps give a sigma map within 0.15 px RMS") {
    struct Case {
        const char* name;
        Image depth;
        double focus;
        double noise;
    };
    const Image plane = tilted_plane(256, 256, 0, 255), bump = smooth_bump(256, 256, 25, 210);
    const std::vector<Case> cases = {{"plane, focus 0", plane, 0.0, 0.0},     {"plane, focus 128", plane, 128.0, 0.0},
                                     {"plane, focus 255", plane, 255.0, 0.005}, {"bump, focus 0", bump, 0.0, 0.005},
                                     {"bump, focus 130", bump, 130.0, 0.0},   {"bump, focus 255", bump, 255.0, 0.0}};
    for (const Case& c : cases) {
        CalibrationOptions o;
        o.noise_sigma = c.noise;
        o.seed = 11;
        const CalibrationResult r = calibrate_sigma_map(c.depth, c.focus, {}, o);
        const Image truth = sigma_map_from_depth(c.depth, c.focus);
        const double rms_band = sigma_map_rms_error(r.sigma_map, truth, 0.3, 3.0);
        const double rms_all = sigma_map_rms_error(r.sigma_map, truth);
        double dot_worst = 0.0;
        for (const DotFit& d : r.dots)
            if (truth_at(truth, d) >= 0.3) dot_worst = std::max(dot_worst, std::fabs(d.sigma - truth_at(truth, d)));
        MESSAGE(std::string(c.name) << ", noise " << c.noise << ": RMS (sigma in [0.3, 3]) " << rms_band << ", RMS (all) " << rms_all << ", worst dot " << dot_worst
                       << "; " << r.summary());
        CHECK(r.counts.ok == 289);
        CHECK(rms_band < 0.15);
        CHECK(rms_all < 0.15);
        CHECK(dot_worst < (c.noise > 0.0 ? 0.2 : 0.02));
        const Image atten = attenuation_from_depth(c.depth);
        CHECK(sigma_map_rms_error(r.attenuation_map, atten) < 0.01);
    }
}

TEST_CASE("calibration: robust to small camera noise, and the noise is estimated") {
    const ConstantScene s = constant_sigma(256, 256, 1.5);
    for (double noise : {0.002, 0.01}) {
        CalibrationOptions o;
        o.noise_sigma = noise;
        o.seed = 5;
        const CalibrationResult r = calibrate_sigma_map(s.depth, 0.0, s.params, o);
        const Image truth(256, 256, 1.5f);
        const double rms = sigma_map_rms_error(r.sigma_map, truth);
        INFO("noise " << noise << ": RMS " << rms << "; " << r.summary());
        CHECK(r.counts.ok == 289);
        CHECK(rms < (noise < 0.005 ? 0.01 : 0.05));
        CHECK(r.noise_estimate == doctest::Approx(noise).epsilon(0.15));
    }
}

TEST_CASE("calibration: a projector black level is removed (dark frame, or the fitted background)") {
    const Image plane = tilted_plane(256, 256, 0, 255);
    const Image truth = sigma_map_from_depth(plane, 0.0);
    CalibrationOptions o;
    o.pattern.background_level = 0.2;
    o.pattern.dot_level = 0.9;
    o.noise_sigma = 0.003;
    o.seed = 8;
    // With the dark frame (the default in simulation) every dot is usable and accurate.
    {
        const CalibrationResult r = calibrate_sigma_map(plane, 0.0, {}, o);
        INFO(r.summary());
        CHECK(r.counts.ok == 289);
        CHECK(sigma_map_rms_error(r.sigma_map, truth, 0.3, 3.0) < 0.05);
        CHECK(sigma_map_rms_error(r.attenuation_map, attenuation_from_depth(plane)) < 0.01);
    }
    // Without it the background is fitted per window. Where the blurred black level is not flat
    // (the forward model's edge normalisation brightens it along the image border) the misfit is
    // reported as a poor fit; the dots kept are accurate.
    o.dark_frame = false;
    o.allow_partial = true;
    const CalibrationResult r = calibrate_sigma_map(plane, 0.0, {}, o);
    INFO(r.summary());
    CHECK(r.counts.poor_fit > 0);
    CHECK(r.counts.ok > 250);
    for (const DotFit& d : r.dots)
        if (d.usable() && truth_at(truth, d) >= 0.3) CHECK(std::fabs(d.sigma - truth_at(truth, d)) < 0.25);
    CHECK(sigma_map_rms_error(r.sigma_map, truth, 0.3, 3.0) < 0.1);
    // The fitted background is the black level times the attenuation.
    const DotFit& centre = r.dots[8 * 17 + 8];
    const double a = attenuation_from_depth(plane)(static_cast<std::size_t>(centre.y), static_cast<std::size_t>(centre.x));
    CHECK(centre.background == doctest::Approx(0.2 * a).epsilon(0.02));
    // A dark frame of the wrong size is refused.
    const DotPattern p = make_dot_pattern(plane.extent(), o.pattern);
    const Image dark(128, 128, 0.1f);
    CHECK_THROWS_AS((void)estimate_sigma_map(Image(256, 256, 0.1f), p, o, &dark), std::invalid_argument);
}

TEST_CASE("calibration: compensating with the recovered map loses less than 0.5 dB") {
    // Zhang–Nayar (baselines/zhang_nayar.hpp, 10 iterations) with the recovered σ-map against the
    // same method with the true one, both judged through the true forward model.
    const Image target = test_target(256, 256);
    Image ts = target;
    const double s = SceneParams{}.target_scale;
    for (std::size_t i = 0; i < ts.size(); ++i) ts[i] = static_cast<float>(s * ts[i]);
    struct Case {
        const char* name;
        Image depth;
        double focus;
    };
    const std::vector<Case> cases = {{"plane, focus 60", tilted_plane(256, 256, 0, 255), 60.0}, {"bump, focus 0", smooth_bump(256, 256, 25, 210), 0.0}};
    for (const Case& c : cases) {
        CalibrationOptions o;
        o.noise_sigma = 0.005;
        o.seed = 2;
        const CalibrationResult r = calibrate_sigma_map(c.depth, c.focus, {}, o);
        const ForwardModel truth = forward_model_from_depth(c.depth, c.focus);
        const ForwardModel recovered(r.sigma_map, truth.attenuation());
        const Image p_true = zhang_nayar(ts, truth).projector;
        const Image p_rec = zhang_nayar(ts, recovered).projector;
        const double q_true = psnr(truth.apply(p_true), ts), q_rec = psnr(truth.apply(p_rec), ts);
        const double q_none = psnr(truth.apply(ts), ts);
        MESSAGE(std::string(c.name) << ": PSNR uncompensated " << q_none << " dB, true map " << q_true << " dB, recovered map " << q_rec << " dB; " << r.summary());
        CHECK(q_true > q_none + 1.0);  // the compensation matters here
        CHECK(q_rec > q_true - 0.5);
    }
}

TEST_CASE("calibration: merged dots (sigma too large for the spacing) are reported, not fitted") {
    // Constant σ = 6 at spacing 15: every dot is merged.
    {
        const ConstantScene s = constant_sigma(256, 256, 6.0);
        CalibrationResult r;
        require_runtime_error_with([&] { r = calibrate_sigma_map(s.depth, 0.0, s.params); }, {"merged", "289 of 289", "spacing"});
        const ForwardModel F = forward_model_from_depth(s.depth, 0.0, s.params);
        const DotPattern p = make_dot_pattern(s.depth.extent());
        const DotFitReport rep = fit_dots(simulate_dot_capture(F, p, 0.0, 0), p);
        CHECK(rep.counts.ok == 0);
        CHECK(rep.counts.merged > 200);
    }
    // A tilted plane with σ from 0 to 12: the dots beyond the bound are merged; the others are
    // fitted correctly; none of the merged ones is passed off as usable.
    {
        const Image plane = tilted_plane(256, 256, 0, 255);
        SceneParams sp;
        sp.blur_gain = 12.0;
        require_runtime_error_with([&] { (void)calibrate_sigma_map(plane, 0.0, sp); }, {"merged", "(allow_partial fills them from their neighbours)"});
        const CalibrationResult r = calibrate_sigma_map(plane, 0.0, sp, partial_options());
        const Image truth = sigma_map_from_depth(plane, 0.0, sp);
        INFO(r.summary());
        CHECK(r.counts.merged > 100);
        CHECK(r.counts.ok > 40);
        for (const DotFit& d : r.dots) {
            const double t = truth_at(truth, d);
            if (t > 4.0) CHECK_MESSAGE(!d.usable(), "dot at true sigma " << t << " fitted " << d.sigma << " marked ok");
            if (d.usable()) CHECK(std::fabs(d.sigma - t) < 0.15);
        }
    }
    // A larger spacing makes the same blur measurable.
    {
        const ConstantScene s = constant_sigma(256, 256, 4.5);
        CalibrationOptions o;
        o.pattern.grid = 9;  // spacing 28: bound 7 px
        const CalibrationResult r = calibrate_sigma_map(s.depth, 0.0, s.params, o);
        CHECK(r.counts.ok == 81);
        CHECK(sigma_map_rms_error(r.sigma_map, Image(256, 256, 4.5f)) < 0.02);
    }
}

TEST_CASE("calibration: missing dots are reported, and filled only when asked to") {
    const Image plane = tilted_plane(256, 256, 0, 255);
    const ForwardModel F = forward_model_from_depth(plane, 0.0);
    const DotPattern p = make_dot_pattern(plane.extent());
    Image cap = simulate_dot_capture(F, p, 0.002, 9);
    // An occluder hides a 3×2 block of dots (grid rows 5–7, columns 9–10).
    for (std::size_t i = 5 * 15 + 2; i < 8 * 15 + 2; ++i)
        for (std::size_t j = 9 * 15 + 2; j < 11 * 15 + 2; ++j) cap(i, j) = 0.0f;
    require_runtime_error_with([&] { (void)estimate_sigma_map(cap, p); }, {"6 of 289", "6 missing"});
    const CalibrationResult r = estimate_sigma_map(cap, p, partial_options(0.9));
    CHECK(r.counts.missing == 6);
    CHECK(r.counts.ok == 283);
    for (const DotFit& d : r.dots) {
        const bool hidden = d.grid_row >= 5 && d.grid_row <= 7 && d.grid_col >= 9 && d.grid_col <= 10;
        CHECK(d.usable() == !hidden);
    }
    // σ is linear here (focus 0), and the harmonic fill reproduces a linear surface.
    const Image truth = sigma_map_from_depth(plane, 0.0);
    CHECK(sigma_map_rms_error(r.sigma_map, truth) < 0.05);
    CHECK(std::fabs(r.sigma_map(6 * 15 + 7, 9 * 15 + 7) - truth(6 * 15 + 7, 9 * 15 + 7)) < 0.05);
    // The partial-fit threshold is honoured.
    require_runtime_error_with([&] { (void)estimate_sigma_map(cap, p, partial_options(0.99)); }, {"below min_usable_fraction 99.0%"});
    // Noise far above the dots' contrast: nothing to fit.
    CalibrationOptions loud = partial_options();
    loud.noise_sigma = 0.5;
    require_runtime_error_with([&] { (void)calibrate_sigma_map(plane, 0.0, {}, loud); }, {"no usable dot", "missing"});
}

TEST_CASE("calibration: dots at the border and displaced dots are reported") {
    // 250 px with an explicit spacing of 15: margins of 4 px, so the outer ring's windows leave the image.
    {
        const ConstantScene s = constant_sigma(250, 250, 1.2);
        CalibrationOptions o;
        o.pattern.spacing = 15;
        require_runtime_error_with([&] { (void)calibrate_sigma_map(s.depth, 0.0, s.params, o); }, {"64 border"});
        o.allow_partial = true;
        const CalibrationResult r = calibrate_sigma_map(s.depth, 0.0, s.params, o);
        CHECK(r.counts.border == 64);
        CHECK(r.counts.ok == 225);
        CHECK(sigma_map_rms_error(r.sigma_map, Image(250, 250, 1.2f)) < 0.01);
    }
    // A capture shifted by 3 px (misregistration): the dots are not where they were projected.
    {
        const ConstantScene s = constant_sigma(256, 256, 1.0);
        const ForwardModel F = forward_model_from_depth(s.depth, 0.0, s.params);
        const DotPattern p = make_dot_pattern(s.depth.extent());
        const Image cap = simulate_dot_capture(F, p, 0.0, 0);
        Image shifted(256, 256, 0.0f);
        for (std::size_t i = 0; i < 256; ++i)
            for (std::size_t j = 3; j < 256; ++j) shifted(i, j) = cap(i, j - 3);
        require_runtime_error_with([&] { (void)estimate_sigma_map(shifted, p); }, {"displaced"});
        const DotFitReport rep = fit_dots(shifted, p);
        CHECK(rep.counts.ok == 0);
        CHECK(rep.counts.displaced + rep.counts.merged == 289);
        CHECK(rep.counts.displaced > 200);
    }
}

TEST_CASE("calibration: the result does not depend on the thread count") {
    const Image bump = smooth_bump(256, 256, 25, 210);
    CalibrationOptions o;
    o.noise_sigma = 0.01;
    o.seed = 4;
    set_num_threads(1);
    const CalibrationResult a = calibrate_sigma_map(bump, 40.0, {}, o);
    set_num_threads(2);
    const CalibrationResult b = calibrate_sigma_map(bump, 40.0, {}, o);
    set_num_threads(0);
    REQUIRE(a.dots.size() == b.dots.size());
    for (std::size_t k = 0; k < a.dots.size(); ++k) {
        CHECK(a.dots[k].sigma == b.dots[k].sigma);
        CHECK(a.dots[k].status == b.dots[k].status);
    }
    CHECK(a.noise_estimate == b.noise_estimate);
    CHECK(std::equal(a.sigma_map.data(), a.sigma_map.data() + a.sigma_map.size(), b.sigma_map.data()));
}

TEST_CASE("calibration: grid interpolation and hole filling") {
    const DotPattern p = make_dot_pattern(Extent{100, 130}, [] {
        DotPatternOptions o;
        o.grid = 5;
        return o;
    }());
    // A bilinear node function f(r, c) = 1 + 0.5 r − 0.25 c + 0.1 r c is reproduced exactly between
    // the dots and continued (linearly along each axis) beyond them.
    const std::size_t g = 5;
    std::vector<double> nodes(g * g);
    auto f = [](double r, double c) { return 1.0 + 0.5 * r - 0.25 * c + 0.1 * r * c; };
    for (std::size_t r = 0; r < g; ++r)
        for (std::size_t c = 0; c < g; ++c) nodes[r * g + c] = f(static_cast<double>(r), static_cast<double>(c));
    const Image m = interpolate_grid_nodes(p, nodes);
    double worst = 0.0;
    for (std::size_t i = 0; i < m.height(); ++i)
        for (std::size_t j = 0; j < m.width(); ++j) {
            const double r = (static_cast<double>(i) - p.centre_y(0)) / static_cast<double>(p.spacing_y);
            const double c = (static_cast<double>(j) - p.centre_x(0)) / static_cast<double>(p.spacing_x);
            worst = std::max(worst, std::fabs(m(i, j) - f(r, c)));
        }
    CHECK(worst < 1e-5);
    // Filling: a linear function is harmonic, so its missing interior nodes are recovered; the
    // valid nodes are kept; no valid node is an error.
    std::vector<double> lin(g * g), holes;
    std::vector<char> valid(g * g, 1);
    for (std::size_t k = 0; k < g * g; ++k) lin[k] = 2.0 + 0.3 * static_cast<double>(k / g) + 0.7 * static_cast<double>(k % g);
    holes = lin;
    for (std::size_t k : {6u, 7u, 12u, 18u}) {
        valid[k] = 0;
        holes[k] = -100.0;
    }
    const std::vector<double> filled = fill_grid_nodes(holes, valid, g);
    for (std::size_t k = 0; k < g * g; ++k) CHECK(filled[k] == doctest::Approx(lin[k]).epsilon(1e-8));
    CHECK_THROWS_AS((void)fill_grid_nodes(lin, std::vector<char>(g * g, 0), g), std::invalid_argument);
    CHECK_THROWS_AS((void)fill_grid_nodes(lin, valid, g + 1), std::invalid_argument);
    nodes[3] = std::nan("");
    CHECK_THROWS_AS((void)interpolate_grid_nodes(p, nodes), std::domain_error);
}
}  // namespace test_calibration
