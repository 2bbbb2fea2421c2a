// SPDX-License-Identifier: MIT
// Benchmark of the classical methods (docs/design.md §4): Zhang–Nayar with 10 iterations against the time of
// one application of F, at 256×256 and 1024×768 on 1 and 2 threads; the least-squares upper limit
// (time, iterations) and the direct methods at 256×256.
//
// Cost model: a Zhang–Nayar iteration needs Fᵀ(F p − T'), F g and F p_new, i.e. 10 iterations are
// about 30 applications of F (+1 for F p0): "direct" computes every one. The default
// ("incremental") derives F p_new = F p − α F g + F δ by linearity, where δ is non-zero only at the
// pixels the step clipped, so F δ costs in proportion to the clipped pixels: about 20 full
// applications plus 10 sparse ones. The table prints both, the counts, and time(ZN-10)/time(F).
//
// Scene: σ = (3/255)·|D − median(D)| on a smooth synthetic depth D (σ in [0, 3] px, the default
// scene), a = 1/Ri² from D, T' = T/1.15² for a synthetic target with smooth shading, step edges and
// fine stripes. Times: median of repeated runs (the first run is a warm-up).
//
// Usage: bench_zhang_nayar [--quick]
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace prodeb;

namespace {

// Median wall and process-CPU times (ms) of `reps` runs. On a busy shared machine the CPU time of a
// 1-thread run is the steadier number (it does not count time the process waits for a core).
struct Times {
    double wall = 0.0, cpu = 0.0;
};
Times median_ms(int reps, const std::function<void()>& f, bool warm_up = true) {
    std::vector<double> wall, cpu;
    if (warm_up) f();
    for (int i = 0; i < reps; ++i) {
        const std::clock_t c0 = std::clock();
        const auto a = std::chrono::steady_clock::now();
        f();
        wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
        cpu.push_back(1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    }
    return {median(wall), median(cpu)};
}

Image smooth_depth(std::size_t h, std::size_t w) {
    Image d(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = static_cast<double>(i) / static_cast<double>(h), x = static_cast<double>(j) / static_cast<double>(w);
            const double f = 0.5 + 0.3 * std::sin(5.0 * x + 1.0) * std::cos(3.0 * y) + 0.2 * std::sin(2.0 * (x + y));
            d(i, j) = static_cast<float>(255.0 * std::clamp(f, 0.0, 1.0));
        }
    return d;
}

Image target_image(std::size_t h, std::size_t w, double s) {
    std::mt19937 g(3);
    Image t(h, w);
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            double v = 0.5 + 0.25 * std::sin(0.05 * static_cast<double>(i)) * std::cos(0.07 * static_cast<double>(j));
            if ((i / 48 + j / 48) % 3 == 0) v = ((i / 3) % 2) ? 0.9 : 0.15;  // fine stripes
            if ((i / 64 + j / 64) % 4 == 1) v = (j % 64) < 32 ? 1.0 : 0.0;    // step edges
            v += 0.02 * (static_cast<double>(g() >> 8) / 16777216.0 - 0.5);
            t(i, j) = static_cast<float>(s * std::clamp(v, 0.0, 1.0));
        }
    return t;
}

double psnr_of(const BaselineResult& r) {
    const double mse = r.objective / static_cast<double>(r.projector.size());
    return mse > 0.0 ? 10.0 * std::log10(1.0 / mse) : INFINITY;
}

void row(const std::string& size, std::size_t threads, const char* method, Times t, Times f, const BaselineResult& r, const std::string& note) {
    std::printf("%-9s %3zu %-13s %9.2f %9.2f %7.2f %7.2f %5d %6d %7.1f %7.1f %6d %11.6g %6.2f  %s\n", size.c_str(), threads, method, t.wall, t.cpu, f.wall,
                f.cpu, r.forward_applications, r.sparse_applications, t.wall / f.wall, t.cpu / f.cpu, r.iterations, r.objective, psnr_of(r), note.c_str());
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    std::printf("prodeb bench_zhang_nayar (ISA %s)\n", isa_name);
    std::printf("wall/cpu: median wall and process-CPU ms; F: one application of F; apps: full applications of F or F^T;\n"
                "sparse: applications of F to a sparse correction; xF: time / time(F) (10 direct Zhang-Nayar iterations are\n"
                "31 applications, 3 per iteration + F p0); PSNR of F(P) against T'.\n\n");
    std::printf("%-9s %3s %-13s %9s %9s %7s %7s %5s %6s %7s %7s %6s %11s %6s\n", "size", "thr", "method", "wall", "cpu", "F_wall", "F_cpu", "apps", "sparse",
                "xF_wall", "xF_cpu", "iters", "objective", "PSNR");
    const double s = SceneParams{}.target_scale;
    struct Size { std::size_t h, w; int reps; };
    for (Size sz : {Size{256, 256, quick ? 3 : 15}, Size{768, 1024, quick ? 1 : 5}}) {
        const Image depth = smooth_depth(sz.h, sz.w);
        const ForwardModel model = forward_model_from_depth(depth, median(depth));
        const Image t = target_image(sz.h, sz.w, s);
        Image dense(t.extent());
        for (std::size_t i = 0; i < t.size(); ++i) dense[i] = 0.05f + 0.9f * t[i];
        const std::string size = std::to_string(sz.w) + "x" + std::to_string(sz.h);
        for (std::size_t threads : {1, 2}) {
            set_num_threads(threads);
            Image out;
            // F and Fᵀ timed on a dense image (no zero pixels for the scatter to skip), like the gradients.
            const Times f = median_ms(sz.reps * 2, [&] { model.apply(dense, out); });
            const Times ft = median_ms(sz.reps * 2, [&] { model.adjoint(dense, out); });
            BaselineResult r;
            char note[160];
            const Times inc = median_ms(sz.reps, [&] { r = zhang_nayar(t, model); });
            std::snprintf(note, sizeof note, "F^T wall %.2f cpu %.2f ms; %d backtracks", ft.wall, ft.cpu, r.backtracks);
            row(size, threads, "ZN-10 incr.", inc, f, r, note);
            const Times dir = median_ms(sz.reps, [&] { r = zhang_nayar(t, model, ZhangNayarOptions{.incremental_forward = false}); });
            // 21 F + 10 Fᵀ: the time the applications alone explain, in units of F.
            const double model_xf = 21.0 + 10.0 * ft.cpu / f.cpu;
            std::snprintf(note, sizeof note, "vs nominal 31: %.0f%% (wall), %.0f%% (cpu); 21 F + 10 F^T = %.1f F", 100.0 * dir.wall / f.wall / 31.0,
                          100.0 * dir.cpu / f.cpu / 31.0, model_xf);
            row(size, threads, "ZN-10 direct", dir, f, r, note);
            if (sz.h == 256) {
                row(size, threads, "closed-form", median_ms(sz.reps, [&] { r = closed_form(t, model); }), f, r, "");
                row(size, threads, "wiener", median_ms(sz.reps, [&] { r = run_baseline(Baseline::wiener, t, model); }), f, r, "incl. 1 F for the objective");
                row(size, threads, "none", median_ms(sz.reps, [&] { r = uncompensated(t, model); }), f, r, "");
                const int ul_reps = quick ? 1 : 3;
                const Times ul = median_ms(ul_reps, [&] { r = upper_limit(t, model); }, false);
                std::snprintf(note, sizeof note, "%s, L %.4f, %d restarts, KKT %.2g; %d run%s", to_string(r.stop), r.lipschitz, r.restarts, r.kkt_residual,
                              ul_reps, ul_reps == 1 ? "" : "s");
                row(size, threads, "upper-limit", ul, f, r, note);
            }
        }
    }
    return 0;
}
