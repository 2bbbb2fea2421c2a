// SPDX-License-Identifier: MIT
// prodeb — colour pictures as three planes (R, G, B), each a prodeb::Image.
//
// Planar, because every method works on one channel at a time; io/image_io.hpp reads and writes
// them (interleaved files), interop/opencv.hpp views cv::Mat data.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <array>
#include <string>

PRODEB_BEGIN_NAMESPACE

/// R, G, B planes (index 0, 1, 2) of one size.
using RgbImage = std::array<Image, 3>;

inline void require_rgb_planes(const RgbImage& rgb, const std::string& what) {
    require_same_size(rgb[0], rgb[1], what + " (R vs G plane)");
    require_same_size(rgb[0], rgb[2], what + " (R vs B plane)");
}

/// True when the three planes are equal pixel for pixel (a grey picture stored as RGB).
inline bool is_grey(const RgbImage& rgb) {
    require_rgb_planes(rgb, "is_grey");
    for (std::size_t i = 0; i < rgb[0].size(); ++i)
        if (rgb[0][i] != rgb[1][i] || rgb[0][i] != rgb[2][i]) return false;
    return true;
}

/// S·x, plane by plane (scaled_target of each: the colour target T' = S·T).
inline RgbImage scaled_target(const RgbImage& x, double s) { return {scaled_target(x[0], s), scaled_target(x[1], s), scaled_target(x[2], s)}; }

/// Three copies of a grey image.
inline RgbImage grey_to_rgb(const Image& g) { return {g, g, g}; }

PRODEB_END_NAMESPACE
