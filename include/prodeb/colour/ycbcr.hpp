// SPDX-License-Identifier: MIT
// prodeb — Rec. 601 luma and zero-centred chroma of RGB planes, and back.
//
// Y = 0.299 R + 0.587 G + 0.114 B (the luma every grey read uses), Cb = (B − Y) / 1.772,
// Cr = (R − Y) / 1.402 (full range, no offset: chroma is 0 for grey and scales with the image,
// so S·RGB has Y, Cb, Cr all scaled by S). Computed in double, stored as float.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/image.hpp"

#include <array>

PRODEB_BEGIN_NAMESPACE

/// Y, Cb, Cr planes (index 0, 1, 2).
using YCbCrImage = std::array<Image, 3>;

inline constexpr double luma_r = 0.299, luma_g = 0.587, luma_b = 0.114;

/// Rec. 601 luma, as grey reads compute it.
inline Image luma_of(const RgbImage& rgb) {
    require_rgb_planes(rgb, "luma");
    Image y(rgb[0].extent());
    for (std::size_t i = 0; i < y.size(); ++i)
        y[i] = static_cast<float>(luma_r * rgb[0][i] + luma_g * rgb[1][i] + luma_b * rgb[2][i]);
    return y;
}

inline YCbCrImage to_ycbcr(const RgbImage& rgb) {
    require_rgb_planes(rgb, "to_ycbcr");
    const Extent e = rgb[0].extent();
    YCbCrImage out{Image(e), Image(e), Image(e)};
    for (std::size_t i = 0; i < out[0].size(); ++i) {
        const double r = rgb[0][i], g = rgb[1][i], b = rgb[2][i];
        const double y = luma_r * r + luma_g * g + luma_b * b;
        out[0][i] = static_cast<float>(y);
        out[1][i] = static_cast<float>((b - y) / (2.0 * (1.0 - luma_b)));
        out[2][i] = static_cast<float>((r - y) / (2.0 * (1.0 - luma_r)));
    }
    return out;
}

inline RgbImage from_ycbcr(const YCbCrImage& ycc) {
    require_rgb_planes(ycc, "from_ycbcr");
    const Extent e = ycc[0].extent();
    RgbImage out{Image(e), Image(e), Image(e)};
    for (std::size_t i = 0; i < out[0].size(); ++i) {
        const double y = ycc[0][i], cb = ycc[1][i], cr = ycc[2][i];
        const double r = y + 2.0 * (1.0 - luma_r) * cr;
        const double b = y + 2.0 * (1.0 - luma_b) * cb;
        const double g = (y - luma_r * r - luma_b * b) / luma_g;
        out[0][i] = static_cast<float>(r);
        out[1][i] = static_cast<float>(g);
        out[2][i] = static_cast<float>(b);
    }
    return out;
}

PRODEB_END_NAMESPACE
