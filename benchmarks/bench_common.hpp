// SPDX-License-Identifier: MIT
// Shared helpers for prodeb's benchmarks: medians of repeated runs and the machine's FMA peak.
#pragma once

#include <prodeb/prodeb.hpp>

#include <array>
#include <chrono>
#include <vector>

namespace bench {

/// Medians of several functions timed in turn (f0, f1, …, f0, f1, …, `reps` rounds after
/// one warm-up round), so that a change in the machine's load during the run affects each of
/// them alike: what a ratio between them needs. With warm_each_turn, each turn starts with an
/// untimed call, so that what the previous function left behind (a pool resized by
/// set_num_threads, whose threads start anew; cold caches) is not charged to the next; use it
/// where a call is short against a thread start.
template <class... F>
std::array<double, sizeof...(F)> median_seconds_interleaved(int reps, bool warm_each_turn, F&&... f) {
    (f(), ...);
    std::array<std::vector<double>, sizeof...(F)> t;
    for (int i = 0; i < reps; ++i) {
        std::size_t k = 0;
        auto time_one = [&](auto& g) {
            if (warm_each_turn) g();
            const auto a = std::chrono::steady_clock::now();
            g();
            t[k++].push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
        };
        (time_one(f), ...);
    }
    std::array<double, sizeof...(F)> m{};
    for (std::size_t k = 0; k < m.size(); ++k) m[k] = prodeb::median_in_place(t[k]);
    return m;
}

/// Median wall time in seconds of `reps` runs of f (after one warm-up run).
template <class F>
double median_seconds(F&& f, int reps = 7) {
    return median_seconds_interleaved(reps, false, f)[0];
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
