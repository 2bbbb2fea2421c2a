// SPDX-License-Identifier: MIT
// Benchmark of the FFT plans (1-D and 2-D, float and double) and of the Wiener pre-conditioning
// baseline (docs/design.md §4) at 256×256 and 1024×768 with 64×64 tiles, on 1 and 2 threads.
//
// FFT times are per transform (median of repeated batches, wall and process CPU time; plan
// construction excluded, reported separately); "GFLOP/s" uses the usual 5·N·log2(N) nominal count
// of a complex FFT of N points.
// Wiener: σ from a smooth synthetic depth quantised to 8 bits (σ = (3/255)·|D − 128|, σ ∈ [0, 1.5]),
// a = 1/Ri² with Ri = 0.15·D/255 + 1, T' = 0.7561·(a textured image); time includes everything
// (validation, plan, filters, tiles, blend).
//
// Usage: bench_fft [--quick]
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <functional>
#include <vector>

using namespace prodeb;

namespace {

// Median wall time and median process CPU time (std::clock: all threads) of `reps` runs, in ms.
// On a loaded machine the CPU time of a 1-thread run is the steadier number.
struct Timing {
    double wall_ms, cpu_ms;
};

Timing median_ms(int reps, const std::function<void()>& f) {
    std::vector<double> t, c;
    f();  // warm-up
    for (int i = 0; i < reps; ++i) {
        const std::clock_t c0 = std::clock();
        const auto a = std::chrono::steady_clock::now();
        f();
        const auto b = std::chrono::steady_clock::now();
        const std::clock_t c1 = std::clock();
        t.push_back(std::chrono::duration<double, std::milli>(b - a).count());
        c.push_back(1e3 * static_cast<double>(c1 - c0) / CLOCKS_PER_SEC);
    }
    std::sort(t.begin(), t.end());
    std::sort(c.begin(), c.end());
    return {t[t.size() / 2], c[c.size() / 2]};
}

template <class T>
std::vector<std::complex<T>> signal(std::size_t n) {
    std::vector<std::complex<T>> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = {static_cast<T>(std::sin(0.37 * double(i))), static_cast<T>(std::cos(1.91 * double(i)))};
    return x;
}

double nominal_flops(double points) { return 5.0 * points * std::log2(std::max(points, 2.0)); }

template <class T>
void bench_1d(std::size_t n, int reps, const char* type) {
    const double build_ms = median_ms(3, [&] { FftPlan<T> p(n); (void)p; }).wall_ms;
    const FftPlan<T> plan(n);
    auto x = signal<T>(n);
    std::vector<std::complex<T>> s(plan.scratch_size());
    const int batch = static_cast<int>(std::max<std::size_t>(1, 200000 / (n + 1)));
    const Timing t = median_ms(reps, [&] { for (int i = 0; i < batch; ++i) plan.forward(x.data(), s.data()); });
    const double us = 1e3 * t.wall_ms / batch, cpu_us = 1e3 * t.cpu_ms / batch;
    std::printf("  1-D %-6s n=%-5zu %-10s %10.3f us %10.3f us  %6.2f GFLOP/s   (plan %.3f ms)\n", type, n,
                plan.uses_bluestein() ? "bluestein" : "radix", us, cpu_us, nominal_flops(double(n)) / (us * 1e3), build_ms);
}

template <class T>
void bench_2d(std::size_t n, int reps, const char* type) {
    const FftPlan2D<T> plan(n, n);
    auto x = signal<T>(n * n);
    std::vector<std::complex<T>> s(plan.scratch_size());
    const int batch = static_cast<int>(std::max<std::size_t>(1, 2000000 / (n * n)));
    const Timing t = median_ms(reps, [&] { for (int i = 0; i < batch; ++i) plan.forward(x.data(), s.data()); });
    const double ms = t.wall_ms / batch;
    std::printf("  2-D %-6s %4zux%-4zu          %10.3f ms %10.3f ms  %6.2f GFLOP/s\n", type, n, n, ms, t.cpu_ms / batch,
                nominal_flops(double(n * n)) / (ms * 1e6));
}

struct WienerInputs {
    Image target_scaled, sigma, atten;
};

WienerInputs make_inputs(std::size_t h, std::size_t w) {
    WienerInputs s{Image(h, w), Image(h, w), Image(h, w)};
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double y = double(i) / double(h), x = double(j) / double(w);
            const double d = std::round(255.0 * (0.5 + 0.3 * std::sin(5.0 * x + 1.0) * std::cos(3.0 * y) + 0.2 * std::sin(2.0 * (x + y))));
            const double D = std::clamp(d, 0.0, 255.0);
            const double ri = 0.15 * D / 255.0 + 1.0;
            s.sigma(i, j) = static_cast<float>(3.0 / 255.0 * std::fabs(D - 128.0));
            s.atten(i, j) = static_cast<float>(1.0 / (ri * ri));
            const double t = 0.5 + 0.25 * std::sin(0.21 * double(j) + 0.13 * double(i)) + 0.2 * std::sin(0.9 * double(j) - 1.7 * double(i));
            s.target_scaled(i, j) = static_cast<float>(std::clamp(t, 0.0, 1.0) / (1.15 * 1.15));
        }
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    const int reps = quick ? 3 : 9;
    std::printf("prodeb FFT / Wiener benchmark (isa %s, median of %d runs)\n\n", isa_name, reps);

    const std::size_t sizes[] = {64, 128, 256, 243, 1000};
    std::printf("FFT, one transform (1 thread; GFLOP/s from the wall time)\n");
    std::printf("  %-40s %13s %13s\n", "", "wall", "cpu");
    for (std::size_t n : sizes) bench_1d<float>(n, reps, "float");
    for (std::size_t n : sizes) bench_1d<double>(n, reps, "double");
    for (std::size_t n : {97u, 1009u}) bench_1d<double>(n, reps, "double");
    for (std::size_t n : sizes) bench_2d<float>(n, reps, "float");
    for (std::size_t n : sizes) bench_2d<double>(n, reps, "double");

    std::printf("\nWiener pre-conditioning, tile 64, K 0.01 (whole call)\n");
    std::printf("  %-10s %8s %12s %16s\n", "size", "threads", "wall ms", "cpu ms (all)");
    const std::size_t dims[][2] = {{256, 256}, {768, 1024}};
    for (const auto& d : dims) {
        const WienerInputs s = make_inputs(d[0], d[1]);
        double first = 0;
        for (std::size_t th : {1u, 2u}) {
            set_num_threads(th);
            Image p;
            const Timing t = median_ms(reps, [&] { p = wiener_precondition(s.target_scaled, s.sigma, s.atten); });
            if (th == 1) first = t.wall_ms;
            std::printf("  %4zux%-5zu %8zu %12.2f %16.2f", d[1], d[0], th, t.wall_ms, t.cpu_ms);
            if (th == 1) std::printf("\n");
            else std::printf("   (wall speed-up %.2fx)\n", first / t.wall_ms);
        }
    }
    set_num_threads(0);
    return 0;
}
