// SPDX-License-Identifier: MIT
// prodeb — peak signal-to-noise ratio (docs/design.md §5): PSNR = 10·log10(1/MSE), data range 1.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE

/// Mean squared error between two same-sized images, accumulated in double.
/// Throws std::invalid_argument for empty or differently sized images and std::domain_error
/// for NaN/Inf pixels.
template <class T>
double mse(const BasicImage<T>& x, const BasicImage<T>& y) {
    static_assert(std::is_floating_point_v<T>, "prodeb: mse needs floating-point images");
    require_same_size(x, y, "mse");
    if (x.empty()) throw std::invalid_argument("prodeb: mse: images are empty");
    check_finite(x, "mse: first image");
    check_finite(y, "mse: second image");
    // Per-row partial sums, then rows in order: a fixed summation order.
    double total = 0.0;
    for (std::size_t r = 0; r < x.height(); ++r) {
        const T* a = x.row(r);
        const T* b = y.row(r);
        double s = 0.0;
        for (std::size_t c = 0; c < x.width(); ++c) {
            const double d = static_cast<double>(a[c]) - static_cast<double>(b[c]);
            s += d * d;
        }
        total += s;
    }
    return total / static_cast<double>(x.size());
}

/// PSNR in dB for data range 1: 10·log10(1/MSE). Identical images (MSE = 0) give +infinity,
/// the limit of the formula; code averaging PSNR over a set must handle that case itself.
template <class T>
double psnr(const BasicImage<T>& x, const BasicImage<T>& y) {
    const double e = mse(x, y);
    if (e == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(1.0 / e);
}

PRODEB_END_NAMESPACE
