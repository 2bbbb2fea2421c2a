// SPDX-License-Identifier: MIT
// prodeb — the random numbers of scene sampling: reproducible on every platform.
//
// SceneRng is SplitMix64 (a 64-bit counter passed through a bijective mixer; passes BigCrush)
// with its own uniform and normal conversions, because std::uniform_real_distribution and
// std::normal_distribution are implementation-defined: the same seed must give the same scene
// with every standard library. A sample's generator is made from (seed, stream, index), so any
// sample can be drawn on its own, in any order, on any thread.
#pragma once

#include "prodeb/config.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE

class SceneRng {
public:
    explicit SceneRng(std::uint64_t seed = 0) noexcept : state_(seed) {}

    /// The generator of one item of a stream: (seed, stream, index) → an independent sequence.
    static SceneRng for_item(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) noexcept {
        std::uint64_t s = mix(seed ^ 0x6A09E667F3BCC909ull);
        s = mix(s ^ (stream * 0xBB67AE8584CAA73Bull + 0x3C6EF372FE94F82Bull));
        s = mix(s ^ (index * 0xA54FF53A5F1D36F1ull + 0x510E527FADE682D1ull));
        return SceneRng(s);
    }

    /// Next 64 random bits.
    std::uint64_t next() noexcept {
        state_ += 0x9E3779B97F4A7C15ull;
        return mix(state_);
    }
    /// Uniform in [0, 1) with 53 random bits.
    double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    /// Uniform in [lo, hi) (lo when lo == hi).
    double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
    /// Uniform integer in [0, n), n > 0 (rejection sampling: no modulo bias).
    std::uint64_t below(std::uint64_t n) {
        if (n == 0) throw std::invalid_argument("prodeb: SceneRng::below(0)");
        const std::uint64_t limit = ~std::uint64_t(0) - (~std::uint64_t(0) % n);  // multiple of n
        for (;;) {
            const std::uint64_t r = next();
            if (r < limit) return r % n;
        }
    }
    /// True with probability p (p ≤ 0: never, p ≥ 1: always; one draw either way).
    bool bernoulli(double p) noexcept { return uniform() < p; }
    /// Standard normal deviate (Box–Muller, one deviate per two draws).
    double normal() noexcept {
        const double u1 = (static_cast<double>(next() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
        const double u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925286766559 * u2);
    }

private:
    static std::uint64_t mix(std::uint64_t z) noexcept {
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    std::uint64_t state_;
};

PRODEB_END_NAMESPACE
