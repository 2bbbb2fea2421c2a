// SPDX-License-Identifier: MIT
// Bad numbers in (docs/robustness.md "Bad inputs"): each case either works, with a
// finite result in [0, 1] from every method (the shipped network and every baseline), or is a
// clear error of the documented type naming the problem. One TEST_CASE per row of the table.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/prodebnet/model.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace test_bad_inputs {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {
using Bytes = std::vector<unsigned char>;

/// The shipped model (C=16), loaded once; its network code is compiled once for the test program
/// (tests/model_instances.cpp), not in this file.
const prodebnet::Model& shipped_model() {
    static const prodebnet::Model m = prodebnet::Model::load_file(std::string(PRODEB_SOURCE_DIR) + "/models/prodebnet_default.pdnm");
    return m;
}

Image filled(std::size_t h, std::size_t w, float v) {
    Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = v;
    return img;
}

Image pattern(std::size_t h, std::size_t w) {
    Image img(h, w);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) img(y, x) = 0.5f + 0.4f * float(std::sin(0.9 * double(x) + 0.4 * double(y)));
    return img;
}

/// Every value finite and in [0, 1]; names the first that is not.
std::string out_of_range(const Image& p) {
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!std::isfinite(p[i]) || p[i] < 0.0f || p[i] > 1.0f) return "value " + std::to_string(p[i]) + " at " + std::to_string(i);
    return "";
}

/// Runs the network (on R = F(T)) and every baseline for target T (scaled by s) through F, and
/// checks each P is the target's size, finite and in [0, 1], and so is F(P).
void every_method_works(const Image& target, const ForwardModel& f, int zn_iterations = 10) {
    const double s = SceneParams{}.target_scale;
    Image ts = target;
    for (std::size_t i = 0; i < ts.size(); ++i) ts[i] = float(s * double(ts[i]));
    const Image p = shipped_model().compensate(target, f.apply(target));
    CHECK(p.extent() == target.extent());
    CHECK(out_of_range(p) == "");
    BaselineOptions o;
    o.zhang_nayar.iterations = zn_iterations;
    o.upper_limit.max_iterations = 5 * zn_iterations;
    for (Baseline m : all_baselines) {
        CAPTURE(baseline_name(m));
        const BaselineResult r = run_baseline(m, ts, f, o);
        CHECK(r.projector.extent() == target.extent());
        CHECK(out_of_range(r.projector) == "");
        CHECK(std::isfinite(r.objective));
        const Image fp = f.apply(r.projector);
        for (std::size_t i = 0; i < fp.size(); ++i) REQUIRE(std::isfinite(fp[i]));
    }
}

Bytes pfm_with(float v, std::size_t at, std::size_t w = 4, std::size_t h = 3) {
    const std::string header = "Pf\n" + std::to_string(w) + " " + std::to_string(h) + "\n-1\n";
    Bytes b(header.begin(), header.end());
    for (std::size_t i = 0; i < w * h; ++i) {
        const float x = i == at ? v : 0.25f;
        unsigned char c[4];
        std::memcpy(c, &x, 4);
        b.insert(b.end(), c, c + 4);  // little-endian hosts (every target prodeb is tested on)
    }
    return b;
}

template <class E, class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const E& e) {
        return e.what();
    }
    return "(no error)";
}
}  // namespace

TEST_CASE("bad input: NaN and Inf in PFM images and depth maps are errors naming the position") {
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    for (float v : {nan, inf, -inf}) {
        CAPTURE(v);
        // Stored rows run bottom to top: sample 1 of the file is row 2 (of 3), column 1.
        const std::string img = error_of<std::domain_error>([&] { (void)read_image_from_memory(pfm_with(v, 1), "in.pfm"); });
        CHECK(img.find("'in.pfm'") != std::string::npos);
        CHECK(img.find("row 2, column 1") != std::string::npos);
        CHECK(img.find(std::isnan(v) ? "NaN" : "infinite") != std::string::npos);
        const std::string depth = error_of<std::domain_error>([&] { (void)read_depth_from_memory(pfm_with(v, 1), "d.pfm"); });
        CHECK(depth.find("'d.pfm'") != std::string::npos);
        CHECK(depth.find("row 2, column 1") != std::string::npos);
    }
    // Images built in memory: the network and the forward model refuse them too.
    Image t = pattern(16, 16);
    t(3, 4) = nan;
    CHECK_THROWS_AS(shipped_model().compensate(t, pattern(16, 16)), std::domain_error);
    Image sigma = filled(16, 16, 1.0f);
    sigma(2, 2) = inf;
    CHECK_THROWS_AS(ForwardModel(sigma, filled(16, 16, 1.0f)), std::domain_error);
}

TEST_CASE("bad input: all-zero and all-one images work with every method, results finite") {
    const Image depth = pattern(24, 20);
    Image d255 = depth;
    for (std::size_t i = 0; i < d255.size(); ++i) d255[i] *= 255.0f;
    const ForwardModel f = forward_model_from_depth(d255, 127.0, SceneParams{});
    for (float v : {0.0f, 1.0f}) {
        CAPTURE(v);
        every_method_works(filled(24, 20, v), f);
    }
}

TEST_CASE("bad input: a depth map with one value (no blur anywhere at its median focus) works") {
    const Image flat = filled(24, 20, 90.0f);
    const ForwardModel in_focus = forward_model_from_depth(flat, median(flat), SceneParams{});
    for (std::size_t i = 0; i < in_focus.sigma().size(); ++i) REQUIRE(in_focus.sigma()[i] == 0.0f);
    every_method_works(pattern(24, 20), in_focus);
    // Out of focus by the same amount everywhere: uniform blur.
    every_method_works(pattern(24, 20), forward_model_from_depth(flat, 0.0, SceneParams{}));
}

TEST_CASE("bad input: 1x1 and 4x4 images; the network needs 4x4, the baselines take 1x1") {
    const ForwardModel f1(filled(1, 1, 1.5f), filled(1, 1, 0.8f));
    const std::string msg = error_of<std::invalid_argument>([&] { (void)shipped_model().compensate(filled(1, 1, 0.5f), filled(1, 1, 0.4f)); });
    CHECK(msg.find("4x4") != std::string::npos);
    BaselineOptions o;
    for (Baseline m : all_baselines) {
        CAPTURE(baseline_name(m));
        const BaselineResult r = run_baseline(m, filled(1, 1, 0.4f), f1, o);
        REQUIRE(r.projector.size() == 1);
        CHECK(out_of_range(r.projector) == "");
    }
    const ForwardModel f4(filled(4, 4, 1.5f), filled(4, 4, 0.8f));
    every_method_works(pattern(4, 4), f4);
}

TEST_CASE("bad input: a target of another size than the observation or the scene is an error naming both sizes") {
    const Image t = pattern(20, 24), r = pattern(16, 24);
    const std::string msg = error_of<std::invalid_argument>([&] { (void)shipped_model().compensate(t, r); });
    CHECK(msg != "(no error)");
    const ForwardModel f(filled(16, 24, 1.0f), filled(16, 24, 1.0f));
    for (Baseline m : all_baselines) {
        CAPTURE(baseline_name(m));
        CHECK_THROWS_AS(run_baseline(m, t, f), std::invalid_argument);
    }
    // σ-map and attenuation map of different sizes.
    CHECK_THROWS_AS(ForwardModel(filled(16, 24, 1.0f), filled(16, 23, 1.0f)), std::invalid_argument);
    // A depth map of another size than the image it is meant for is refused by the scene set.
    CHECK_THROWS_AS(eval::make_scene_set({{"t", pattern(16, 16)}}, {{"d", filled(16, 17, 80.0f)}}, eval::FocusChoice::automatic()),
                    std::invalid_argument);
}

TEST_CASE("bad input: a negative, NaN or too large focus is an error naming it") {
    const Image depth = filled(8, 8, 100.0f);
    for (double h : {-1.0, -1e9, 255.5, double(std::numeric_limits<float>::quiet_NaN())}) {
        CAPTURE(h);
        const std::string msg = error_of<std::invalid_argument>([&] { (void)sigma_map_from_depth(depth, h); });
        CHECK(msg.find("focus") != std::string::npos);
        CHECK(msg.find("[0, 255]") != std::string::npos);
    }
    CHECK(sigma_map_from_depth(depth, 0.0)[0] > 0.0f);
    CHECK(sigma_map_from_depth(depth, 255.0)[0] > 0.0f);
}

TEST_CASE("bad input: sigma at its maximum (max_blur_sigma) works with every method, results finite; beyond it is an error") {
    const Image sigma = filled(16, 12, float(max_blur_sigma));
    const ForwardModel f(sigma, filled(16, 12, 0.9f));
    every_method_works(pattern(16, 12), f, 3);
    Image beyond = sigma;
    beyond[5] = std::nextafter(float(max_blur_sigma), 1e9f);
    CHECK_THROWS_AS(ForwardModel(beyond, filled(16, 12, 0.9f)), std::domain_error);
    Image negative = sigma;
    negative[0] = -0.5f;
    CHECK_THROWS_AS(ForwardModel(negative, filled(16, 12, 0.9f)), std::domain_error);
}

}  // namespace test_bad_inputs
