// SPDX-License-Identifier: MIT
// Benchmark of the forward-model blur (docs/design.md §3): the exact operator A, Aᵀ against the K-level
// fast approximation (K = 4, 8, 13, 25), as an error-against-run-time table, on 1 and 2 threads.
// "fast" rows use the default scheme (warped levels, variance-matched weights), "lin" rows the plain
// one (uniform levels, weights linear in σ) for comparison.
//
// σ-map: σ = (3/255)·|D − 0| from a smooth synthetic depth D in [0, 255] (σ in [0, 3], float, so
// no two neighbouring pixels share σ). Errors: max |fast − exact| for a uniform-noise image in
// [0, 1] (the hard case) and for a 16-px checkerboard; error_bound() is the fast blur's own
// worst-case estimate. Times: median and best of repeated runs (build = constructor, median); the
// best is the better estimate on a machine shared with other work.
//
// "pillbox", "ellipse" and "mixture" rows: the exact blur with those PSF shapes (ShapedSpatialBlur)
// on the same σ-map, for their cost against the Gaussian's (their error column is their
// difference from the Gaussian, which is the point of them, not an error).
//
// Usage: bench_blur [--quick] [--image FILE]   (FILE, e.g. a natural image, replaces the
// checkerboard of the errA_check column: it is read as luma and tiled or cropped to each size)
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace prodeb;

namespace {

struct Timing {
    double median, best;  // ms
};

Timing time_ms(int reps, const std::function<void()>& f) {
    std::vector<double> t;
    f();  // warm-up
    for (int i = 0; i < reps; ++i) {
        const auto a = std::chrono::steady_clock::now();
        f();
        const auto b = std::chrono::steady_clock::now();
        t.push_back(std::chrono::duration<double, std::milli>(b - a).count());
    }
    const double best = *std::min_element(t.begin(), t.end());
    return {median_in_place(t), best};
}

Image smooth_depth(std::size_t h, std::size_t w) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = static_cast<double>(i) / static_cast<double>(h), x = static_cast<double>(j) / static_cast<double>(w);
            const double f = 0.5 + 0.3 * std::sin(5.0 * x + 1.0) * std::cos(3.0 * y) + 0.2 * std::sin(2.0 * (x + y));
            d(i, j) = static_cast<float>(f);
        }
    // Stretch to exactly [0, 255], so that σ spans [0, 3] with the focus at 0.
    float lo = d[0], hi = d[0];
    for (std::size_t i = 0; i < d.size(); ++i) { lo = std::min(lo, d[i]); hi = std::max(hi, d[i]); }
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = std::min(255.0f, 255.0f * (d[i] - lo) / (hi - lo));
    return d;
}

Image noise_image(std::size_t h, std::size_t w) {
    std::mt19937 g(1);
    Image x(h, w);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(g() >> 8) * (1.0f / 16777216.0f);
    return x;
}

Image checker_image(std::size_t h, std::size_t w) {
    Image x(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) x(i, j) = ((i / 16 + j / 16) % 2) ? 1.0f : 0.0f;
    return x;
}

double max_abs_diff(const Image& a, const Image& b) {
    double m = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(static_cast<double>(a[i]) - b[i]));
    return m;
}

}  // namespace

// The image tiled (mirrored) or cropped to h×w.
Image fit_image(const Image& src, std::size_t h, std::size_t w) {
    Image x(h, w);
    auto fold = [](std::size_t i, std::size_t n) { const std::size_t p = i % (2 * n); return p < n ? p : 2 * n - 1 - p; };
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) x(i, j) = src(fold(i, src.height()), fold(j, src.width()));
    return x;
}

int main(int argc, char** argv) {
    bool quick = false;
    std::string image_path;
    for (int a = 1; a < argc; ++a) {
        if (std::strcmp(argv[a], "--quick") == 0) {
            quick = true;
        } else if (std::strcmp(argv[a], "--image") == 0 && a + 1 < argc) {
            image_path = argv[++a];
        } else {
            std::fprintf(stderr, "usage: bench_blur [--quick] [--image FILE]\n");
            return 2;
        }
    }
    Image user_image;
    if (!image_path.empty()) user_image = read_image(image_path);
    std::printf("prodeb bench_blur (ISA %s)\n", isa_name);
    std::printf("times: median (best) of repeated runs, ms\n");
    std::printf("%-9s %3s %-9s %8s %16s %16s %11s %11s %11s %11s\n", "size", "thr", "method", "build", "A", "At", "errA_noise",
                "errAt_noise", user_image.empty() ? "errA_check" : "errA_image", "err_bound");
    auto cell = [](Timing t) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%7.2f (%6.2f)", t.median, t.best);
        return std::string(buf);
    };
    struct Size { std::size_t h, w; int reps; };
    for (Size sz : {Size{256, 256, quick ? 5 : 31}, Size{768, 1024, quick ? 2 : 7}}) {
        const Image sigma = sigma_map_from_depth(smooth_depth(sz.h, sz.w), 0.0);
        const Image noise = noise_image(sz.h, sz.w);
        const Image checker = user_image.empty() ? checker_image(sz.h, sz.w) : fit_image(user_image, sz.h, sz.w);
        Image out;
        // Exact references (thread count does not change results).
        const SpatialBlur exact(sigma);
        const Image ref_a = exact.apply(noise), ref_at = exact.adjoint(noise), ref_check = exact.apply(checker);
        const std::string size = std::to_string(sz.w) + "x" + std::to_string(sz.h);
        for (std::size_t threads : {1, 2}) {
            set_num_threads(threads);
            {
                const Timing tb = time_ms(std::max(1, sz.reps / 4), [&] { SpatialBlur b(sigma); });
                const Timing ta = time_ms(sz.reps, [&] { exact.apply(noise, out); });
                const Timing tt = time_ms(sz.reps, [&] { exact.adjoint(noise, out); });
                std::printf("%-9s %3zu %-9s %8.2f %16s %16s %11s %11s %11s %11s\n", size.c_str(), threads, "exact", tb.median, cell(ta).c_str(),
                            cell(tt).c_str(), "0", "0", "0", "0");
            }
            for (auto shape : {std::pair{BlurShape{BlurKind::pillbox}, "pillbox"}, std::pair{BlurShape{BlurKind::elliptical, 0.5, 30.0}, "ellipse"},
                               std::pair{BlurShape{BlurKind::mixture}, "mixture"}}) {
                const ShapedSpatialBlur b(sigma, shape.first);
                const Timing tb = time_ms(std::max(1, sz.reps / 4), [&] { ShapedSpatialBlur c(sigma, shape.first); });
                const Timing ta = time_ms(sz.reps, [&] { b.apply(noise, out); });
                const Timing tt = time_ms(sz.reps, [&] { b.adjoint(noise, out); });
                const double ea = max_abs_diff(b.apply(noise), ref_a), et = max_abs_diff(b.adjoint(noise), ref_at);
                std::printf("%-9s %3zu %-9s %8.2f %16s %16s %11.3e %11.3e %11s %11s\n", size.c_str(), threads, shape.second, tb.median, cell(ta).c_str(),
                            cell(tt).c_str(), ea, et, "-", "-");
            }
            for (auto variant : {std::pair{FastBlurScheme::warped_variance, "fast"}, std::pair{FastBlurScheme::uniform_linear, "lin"}})
            for (int K : {4, 8, 13, 25}) {
                const FastBlurScheme scheme = variant.first;
                const char* tag = variant.second;
                const FastSpatialBlur fast(sigma, K, scheme);
                const Timing tb = time_ms(std::max(1, sz.reps / 4), [&] { FastSpatialBlur b(sigma, K, scheme); });
                const Timing ta = time_ms(sz.reps, [&] { fast.apply(noise, out); });
                const Timing tt = time_ms(sz.reps, [&] { fast.adjoint(noise, out); });
                const double ea = max_abs_diff(fast.apply(noise), ref_a), et = max_abs_diff(fast.adjoint(noise), ref_at);
                const double ec = max_abs_diff(fast.apply(checker), ref_check);
                const std::string name = std::string(tag) + " K=" + std::to_string(K);
                std::printf("%-9s %3zu %-9s %8.2f %16s %16s %11.3e %11.3e %11.3e %11.3e\n", size.c_str(), threads, name.c_str(), tb.median,
                            cell(ta).c_str(), cell(tt).c_str(), ea, et, ec, fast.error_bound());
            }
        }
    }
    return 0;
}
