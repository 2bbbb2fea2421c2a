// prodeb — which algorithm a Conv3x3 layer uses: the direct kernel or Winograd F(4×1, 3×3).
//
// The automatic rule was measured with benchmarks/bench_conv_algorithms (docs/benchmarks.md):
// F(4×1) is 1.3–2.6× faster than the direct kernel on the ProDebNet layers with at least 16
// input channels (C = 16 and 32). F(2×1) saves too little arithmetic to win; F(6×1) is level
// with F(4×1) within this machine's noise but has the larger error, so F(4×1) is the one
// used. The direct kernel keeps the thin layers: 1–2 input channels (nothing to transform
// against), 8 → 8 (C = 8: the transforms cost what they save) and a single output channel fed
// by fewer than 32.
// The process-wide setting exists to compare the paths end to end (benchmarks, tests); results
// differ between them by rounding only (tests/test_winograd.cpp states the bound).
#pragma once

#include "prodeb/config.hpp"

#include <atomic>
#include <cstddef>

PRODEB_BEGIN_NAMESPACE
namespace nn {

enum class Conv3x3Algorithm { automatic, direct, winograd };

/// The measured rule for a layer with `in` input and `out` output channels.
constexpr Conv3x3Algorithm conv3x3_rule(std::size_t in, std::size_t out) {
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
inline Conv3x3Algorithm conv3x3_algorithm_for(std::size_t in, std::size_t out) {
    const Conv3x3Algorithm a = conv3x3_algorithm();
    return a == Conv3x3Algorithm::automatic ? conv3x3_rule(in, out) : a;
}

}  // namespace nn
PRODEB_END_NAMESPACE
