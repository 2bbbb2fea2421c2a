// SPDX-License-Identifier: MIT
// prodeb — the summary statistics of the evaluation (docs/design.md §5: "median of repeated runs", means
// over scenes) and the percentiles that choose the default focus values.
//
// All inputs must be non-empty and finite: a NaN in a timing or a metric is a bug upstream, and
// averaging it away would hide it.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/median.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

namespace detail {
inline void check_sample(std::span<const double> v, const char* what) {
    if (v.empty()) throw std::invalid_argument(std::string("prodeb: ") + what + " of an empty sample");
    for (std::size_t i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i]))
            throw std::domain_error(std::string("prodeb: ") + what + ": sample value " + std::to_string(i) + " is " + (std::isnan(v[i]) ? "NaN" : "infinite"));
}
}  // namespace detail

/// Arithmetic mean (accumulated in double, in order).
inline double mean(std::span<const double> v) {
    detail::check_sample(v, "mean");
    double s = 0.0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
}

/// The q-th percentile, q in [0, 100], with linear interpolation between the order statistics at
/// position q/100·(n − 1) (numpy's default "linear" method).
inline double percentile(std::span<const double> v, double q) {
    detail::check_sample(v, "percentile");
    if (!(q >= 0.0 && q <= 100.0)) throw std::invalid_argument("prodeb: percentile " + std::to_string(q) + " must be in [0, 100]");
    std::vector<double> s(v.begin(), v.end());
    std::sort(s.begin(), s.end());
    const double pos = q / 100.0 * static_cast<double>(s.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, s.size() - 1);
    const double t = pos - static_cast<double>(lo);
    return t == 0.0 ? s[lo] : s[lo] + t * (s[hi] - s[lo]);
}

/// The median (the middle value, or the mean of the two middle values for an even count):
/// prodeb::median of prodeb/median.hpp, the library's one definition.
using prodeb::median;

/// The q-th percentile of an image's pixels (e.g. of a depth map, for its focus values).
inline double percentile(const Image& img, double q) {
    if (img.empty()) throw std::invalid_argument("prodeb: percentile of an empty image");
    std::vector<double> v(img.data(), img.data() + img.size());
    return percentile(std::span<const double>(v), q);
}

}  // namespace eval
PRODEB_END_NAMESPACE
