// Shared helpers for prodeb's benchmarks: medians of repeated runs and the machine's FMA peak.
#pragma once

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <vector>

namespace bench {

/// Median wall time in seconds of `reps` runs of f (after one warm-up run).
template <class F>
double median_seconds(F&& f, int reps = 7) {
    f();
    std::vector<double> t;
    for (int i = 0; i < reps; ++i) {
        const auto a = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    }
    return prodeb::median_in_place(t);
}

/// Measured float FMA peak in GFLOP/s on `threads` threads: independent FMA chains in
/// registers, 2 FLOPs per lane per FMA.
inline double fma_peak_gflops(std::size_t threads) {
    using V = prodeb::simd::vec<float>;
    constexpr int chains = prodeb::simd::registers >= 32 ? 24 : 12;
    constexpr long iters = 4'000'000;
    prodeb::ThreadPool pool(threads);
    std::vector<float> sink(threads * 64, 0.0f);
    auto body = [&](std::size_t b, std::size_t e) {
        for (std::size_t t = b; t < e; ++t) {
            V acc[chains];
            for (int c = 0; c < chains; ++c) acc[c] = prodeb::simd::broadcast(1.0f + 1e-7f * float(c));
            const V m = prodeb::simd::broadcast(0.999999f), a = prodeb::simd::broadcast(1e-7f);
            for (long i = 0; i < iters; ++i) {
                // Fully unrolled so the chains stay in registers.
#pragma GCC unroll 32
                for (int c = 0; c < chains; ++c) acc[c] = prodeb::simd::fma(acc[c], m, a);
            }
            V s = acc[0];
            for (int c = 1; c < chains; ++c) s = s + acc[c];
            sink[t * 64] = prodeb::simd::hsum(s);
        }
    };
    const double sec = median_seconds([&] { pool.parallel_for(threads, body); }, 5);
    volatile float keep = sink[0];
    (void)keep;
    const double flops = double(threads) * double(iters) * chains * double(prodeb::simd::width<float>) * 2.0;
    return flops / sec / 1e9;
}

}  // namespace bench
