// SPDX-License-Identifier: MIT
// prodeb — the median, the one definition behind every median in the library, the CLI and the
// benchmarks: the middle value, or the mean of the two middle values for an even count.
//
// The input must be non-empty (std::invalid_argument) and finite (std::domain_error naming the
// first bad value): a NaN in a timing, a residual or a depth map is a bug upstream, and a median
// would hide it (std::nth_element on NaN does not even give a well-defined order).
#pragma once

#include "prodeb/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <ranges>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// A range of arithmetic values (std::vector<double>, std::span<const float>, ...).
template <class R>
concept ArithmeticRange = std::ranges::input_range<R> && std::is_arithmetic_v<std::ranges::range_value_t<R>>;

/// The median of `values`, reordering them (std::nth_element; no allocation). Throws
/// std::invalid_argument when empty, std::domain_error on a NaN or infinite value; `what` names
/// the sample in those messages ("prodeb: <what> of an empty sample").
template <class T>
    requires std::is_arithmetic_v<T>
double median_in_place(std::span<T> values, const char* what = "median") {
    if (values.empty()) throw std::invalid_argument(std::string("prodeb: ") + what + " of an empty sample");
    if constexpr (std::is_floating_point_v<T>)
        for (std::size_t i = 0; i < values.size(); ++i)
            if (!std::isfinite(values[i]))
                throw std::domain_error(std::string("prodeb: ") + what + ": sample value " + std::to_string(i) + " is " +
                                        (std::isnan(values[i]) ? "NaN" : "infinite"));
    const std::size_t mid = values.size() / 2;
    const auto m = values.begin() + static_cast<std::ptrdiff_t>(mid);
    std::nth_element(values.begin(), m, values.end());
    const double hi = static_cast<double>(*m);
    if (values.size() % 2 == 1) return hi;
    const double lo = static_cast<double>(*std::max_element(values.begin(), m));
    return 0.5 * (lo + hi);
}

template <class T>
    requires std::is_arithmetic_v<T>
double median_in_place(std::vector<T>& values, const char* what = "median") {
    return median_in_place(std::span<T>(values), what);
}

/// The median of a range of arithmetic values (copied: the input is left as it is); errors as
/// median_in_place.
template <ArithmeticRange R>
double median(const R& values, const char* what = "median") {
    using T = std::remove_cv_t<std::ranges::range_value_t<R>>;
    std::vector<T> copy;
    if constexpr (std::ranges::sized_range<const R>) copy.reserve(static_cast<std::size_t>(std::ranges::size(values)));
    for (const auto& v : values) copy.push_back(v);
    return median_in_place(std::span<T>(copy), what);
}

PRODEB_END_NAMESPACE
