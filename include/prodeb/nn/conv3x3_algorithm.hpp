// SPDX-License-Identifier: MIT
// prodeb — which algorithm a Conv3x3 layer uses: the direct kernel, Winograd F(4×1, 3×3) or
// Winograd F(4×4, 3×3).
//
// The automatic rule was measured with benchmarks/bench_conv_algorithms (docs/benchmarks.md):
// F(4×4) is the fastest wherever at least 16 input channels feed at least 16 output channels
// (every ProDebNet layer of width C ≥ 16 but the first and the heads), 1.1–1.6× F(4×1), where
// its 4-way column gathers are permutes in registers (AVX-512); elsewhere they go through
// memory and F(4×1) keeps those layers. F(4×1) is 1.3–2.6× faster than the direct kernel with
// at least 16 input channels; F(2×1) saves too little arithmetic to win and F(6×1) is level
// with F(4×1) with the larger error. The direct kernel keeps the thin layers: 1–2 input
// channels (nothing to transform against), 8 → 8 (C = 8: the transforms cost what they save)
// and a single output channel fed by fewer than 32.
// The process-wide setting exists to compare the paths end to end (benchmarks, tests); results
// differ between them by rounding only (tests/test_winograd.cpp states the bounds).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/simd.hpp"

#include <atomic>
#include <cstddef>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// winograd: F(4×1, 3×3) (kernels/conv3x3_winograd.hpp); winograd_2d: F(4×4, 3×3)
/// (kernels/conv3x3_winograd2d.hpp).
enum class Conv3x3Algorithm { automatic, direct, winograd, winograd_2d };

/// The measured rule for a layer with `in` input and `out` output channels of type T.
template <class T = float>
constexpr Conv3x3Algorithm conv3x3_rule(std::size_t in, std::size_t out) {
    if (in >= 16 && out >= 16 && simd::fast_interleave4<T>) return Conv3x3Algorithm::winograd_2d;
    return in >= 16 && (out >= 8 || in >= 32) ? Conv3x3Algorithm::winograd : Conv3x3Algorithm::direct;
}

namespace detail {
inline std::atomic<Conv3x3Algorithm>& conv3x3_algorithm_setting() {
    static std::atomic<Conv3x3Algorithm> a{Conv3x3Algorithm::automatic};
    return a;
}
}  // namespace detail

/// Forces one algorithm for every Conv3x3 (automatic: the rule above, the default).
inline void set_conv3x3_algorithm(Conv3x3Algorithm a) { detail::conv3x3_algorithm_setting().store(a); }
inline Conv3x3Algorithm conv3x3_algorithm() { return detail::conv3x3_algorithm_setting().load(); }

/// The algorithm a layer of this shape uses now.
template <class T = float>
inline Conv3x3Algorithm conv3x3_algorithm_for(std::size_t in, std::size_t out) {
    const Conv3x3Algorithm a = conv3x3_algorithm();
    return a == Conv3x3Algorithm::automatic ? conv3x3_rule<T>(in, out) : a;
}

}  // namespace nn
PRODEB_END_NAMESPACE
