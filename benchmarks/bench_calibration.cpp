// SPDX-License-Identifier: MIT
// Benchmark of the σ-map calibration (docs/design.md §4, last bullet): the whole calibrate_sigma_map —
// render the 17×17 dot pattern, project it through the exact forward model (+ noise), fit every
// dot, interpolate the σ-map — at 256×256 and 1024×768 on 1 and 2 threads, with the time of each
// stage and the accuracy against the true σ-map. The evaluation reports this time as the classical
// methods' calibration cost (ProDebNet needs none).
//
// Scene: a smooth synthetic depth (tilted plane plus a bump) in [0, 255], focus 128 → σ in
// [0, 1.5]; and the same depth with focus 0 → σ up to 3 (the default blur gain). Noise σn = 0.005.
// "model" is building the forward model from the depth (precomputing the blur's normalisers), part
// of the project stage. Times: median of repeats, in ms.
//
// Usage: bench_calibration [--quick]
#include "bench_common.hpp"

#include <prodeb/prodeb.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

using namespace prodeb;

namespace {

Image smooth_depth(std::size_t h, std::size_t w) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = static_cast<double>(i) / static_cast<double>(h), x = static_cast<double>(j) / static_cast<double>(w);
            const double bump = std::exp(-((x - 0.6) * (x - 0.6) + (y - 0.4) * (y - 0.4)) / 0.05);
            d(i, j) = static_cast<float>(std::clamp(255.0 * (0.15 + 0.45 * x + 0.15 * y + 0.25 * bump), 0.0, 255.0));
        }
    return d;
}

struct Row {
    CalibrationTimes median;  // per-stage medians
    double total_ms = 0.0;    // median of the whole call
    double rms = 0.0;
    std::size_t ok = 0;
};

Row measure(const Image& depth, double focus, int reps) {
    CalibrationOptions o;
    o.noise_sigma = 0.005;
    o.seed = 1;
    std::vector<CalibrationTimes> t;
    CalibrationResult last;
    const double total = bench::median_seconds(
        [&] {
            last = calibrate_sigma_map(depth, focus, {}, o);
            t.push_back(last.times);
        },
        reps);
    auto med = [&](double CalibrationTimes::*m) {
        std::vector<double> v;
        for (const auto& x : t) v.push_back(x.*m);
        return median(v);
    };
    Row r;
    r.median.render = med(&CalibrationTimes::render);
    r.median.project = med(&CalibrationTimes::project);
    r.median.fit = med(&CalibrationTimes::fit);
    r.median.interpolate = med(&CalibrationTimes::interpolate);
    r.total_ms = 1e3 * total;
    r.rms = sigma_map_rms_error(last.sigma_map, sigma_map_from_depth(depth, focus));
    r.ok = last.counts.ok;
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    const int reps = quick ? 3 : 9;
    std::printf("bench_calibration (%s kernels): calibrate_sigma_map = render + project (F + noise) + fit + interpolate\n", isa_name);
    std::printf("17x17 dots of 3 px, automatic spacing, noise 0.005; median of %d runs, ms\n\n", reps);
    std::printf("%-10s %6s %7s %8s %9s %9s %8s %8s %10s %6s\n", "size", "focus", "threads", "total", "render", "project", "fit", "interp",
                "rms sigma", "dots");
    struct Size {
        std::size_t h, w;
    };
    for (Size s : {Size{256, 256}, Size{768, 1024}}) {
        const Image depth = smooth_depth(s.h, s.w);
        for (double focus : {128.0, 0.0})
            for (std::size_t threads : {std::size_t(1), std::size_t(2)}) {
                set_num_threads(threads);
                const Row r = measure(depth, focus, reps);
                char size[32];
                std::snprintf(size, sizeof size, "%zux%zu", s.w, s.h);
                std::printf("%-10s %6.0f %7zu %8.2f %9.3f %9.2f %8.2f %8.2f %10.4f %6zu\n", size, focus, threads, r.total_ms, 1e3 * r.median.render,
                            1e3 * r.median.project, 1e3 * r.median.fit, 1e3 * r.median.interpolate, r.rms, r.ok);
            }
    }
    set_num_threads(0);
    return 0;
}
