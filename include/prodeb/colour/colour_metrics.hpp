// SPDX-License-Identifier: MIT
// prodeb — error measures for colour pictures (docs/design.md §5, §8).
//
//   psnr_rgb      10·log10(1/MSE) with the MSE over all three channels' pixels together
//   ssim_rgb      the mean of the three channels' SSIM (each as metrics/ssim.hpp)
//   delta_e_mean  the mean CIEDE2000 colour difference, the planes read as sRGB display values
//                 (D65 white; values outside [0,1] follow the sRGB curve's odd extension)
#pragma once

#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/config.hpp"
#include "prodeb/metrics/psnr.hpp"
#include "prodeb/metrics/ssim.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>

PRODEB_BEGIN_NAMESPACE

inline double psnr_rgb(const RgbImage& x, const RgbImage& y) {
    double e = 0.0;
    for (std::size_t k = 0; k < 3; ++k) e += mse(x[k], y[k]);  // equal pixel counts: the mean of the means
    e /= 3.0;
    if (e == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(1.0 / e);
}

inline double ssim_rgb(const RgbImage& x, const RgbImage& y) { return (ssim(x[0], y[0]) + ssim(x[1], y[1]) + ssim(x[2], y[2])) / 3.0; }

struct Lab {
    double l, a, b;
};

/// CIELAB (D65) of an sRGB display value (components nominally in [0,1]).
inline Lab srgb_to_lab(double r, double g, double b) {
    auto linear = [](double v) {
        const double m = std::abs(v);
        const double l = m <= 0.04045 ? m / 12.92 : std::pow((m + 0.055) / 1.055, 2.4);
        return v < 0 ? -l : l;
    };
    const double rl = linear(r), gl = linear(g), bl = linear(b);
    // sRGB → XYZ (IEC 61966-2-1), divided by the D65 white (0.95047, 1, 1.08883).
    const double x = (0.4124564 * rl + 0.3575761 * gl + 0.1804375 * bl) / 0.95047;
    const double y = 0.2126729 * rl + 0.7151522 * gl + 0.0721750 * bl;
    const double z = (0.0193339 * rl + 0.1191920 * gl + 0.9503041 * bl) / 1.08883;
    auto f = [](double t) {
        constexpr double d = 6.0 / 29.0;
        return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
    };
    const double fx = f(x), fy = f(y), fz = f(z);
    return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

/// CIEDE2000 ΔE between two CIELAB colours (Sharma, Wu and Dalal 2005; kL = kC = kH = 1).
inline double ciede2000(const Lab& c1, const Lab& c2) {
    constexpr double pi = std::numbers::pi;
    auto deg = [](double rad) { return rad * 180.0 / pi; };
    auto rad = [](double d) { return d * pi / 180.0; };
    const double cab = 0.5 * (std::hypot(c1.a, c1.b) + std::hypot(c2.a, c2.b));
    const double cab7 = std::pow(cab, 7.0);
    const double g = 0.5 * (1.0 - std::sqrt(cab7 / (cab7 + std::pow(25.0, 7.0))));
    const double a1 = (1.0 + g) * c1.a, a2 = (1.0 + g) * c2.a;
    const double cp1 = std::hypot(a1, c1.b), cp2 = std::hypot(a2, c2.b);
    auto hue = [&](double a, double b) {
        if (a == 0.0 && b == 0.0) return 0.0;
        double h = deg(std::atan2(b, a));
        return h < 0.0 ? h + 360.0 : h;
    };
    const double h1 = hue(a1, c1.b), h2 = hue(a2, c2.b);
    const double dl = c2.l - c1.l, dc = cp2 - cp1;
    double dh = 0.0;
    if (cp1 * cp2 != 0.0) {
        dh = h2 - h1;
        if (dh > 180.0) dh -= 360.0;
        else if (dh < -180.0) dh += 360.0;
    }
    const double dH = 2.0 * std::sqrt(cp1 * cp2) * std::sin(rad(dh / 2.0));
    const double lbar = 0.5 * (c1.l + c2.l), cbar = 0.5 * (cp1 + cp2);
    double hbar = h1 + h2;
    if (cp1 * cp2 != 0.0) {
        if (std::abs(h1 - h2) <= 180.0) hbar /= 2.0;
        else hbar = (h1 + h2 < 360.0) ? (h1 + h2 + 360.0) / 2.0 : (h1 + h2 - 360.0) / 2.0;
    }
    const double t = 1.0 - 0.17 * std::cos(rad(hbar - 30.0)) + 0.24 * std::cos(rad(2.0 * hbar)) + 0.32 * std::cos(rad(3.0 * hbar + 6.0)) -
                     0.20 * std::cos(rad(4.0 * hbar - 63.0));
    const double dtheta = 30.0 * std::exp(-((hbar - 275.0) / 25.0) * ((hbar - 275.0) / 25.0));
    const double cbar7 = std::pow(cbar, 7.0);
    const double rc = 2.0 * std::sqrt(cbar7 / (cbar7 + std::pow(25.0, 7.0)));
    const double sl = 1.0 + 0.015 * (lbar - 50.0) * (lbar - 50.0) / std::sqrt(20.0 + (lbar - 50.0) * (lbar - 50.0));
    const double sc = 1.0 + 0.045 * cbar, sh = 1.0 + 0.015 * cbar * t;
    const double rt = -std::sin(rad(2.0 * dtheta)) * rc;
    const double xl = dl / sl, xc = dc / sc, xh = dH / sh;
    return std::sqrt(xl * xl + xc * xc + xh * xh + rt * xc * xh);
}

/// Mean CIEDE2000 over the pixels (the planes as sRGB display values). std::invalid_argument for
/// different sizes, std::domain_error for NaN/Inf.
inline double delta_e_mean(const RgbImage& x, const RgbImage& y) {
    require_rgb_planes(x, "delta_e_mean (first image)");
    require_rgb_planes(y, "delta_e_mean (second image)");
    require_same_size(x[0], y[0], "delta_e_mean");
    for (std::size_t k = 0; k < 3; ++k) {
        check_finite(x[k], "delta_e_mean: first image");
        check_finite(y[k], "delta_e_mean: second image");
    }
    double sum = 0.0;
    for (std::size_t i = 0; i < x[0].size(); ++i)
        sum += ciede2000(srgb_to_lab(x[0][i], x[1][i], x[2][i]), srgb_to_lab(y[0][i], y[1][i], y[2][i]));
    return sum / static_cast<double>(x[0].size());
}

PRODEB_END_NAMESPACE
