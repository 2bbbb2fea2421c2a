// SPDX-License-Identifier: MIT
// prodeb — scene parameters and the per-pixel maps of the forward model (docs/design.md §3, paper Eqs. 4–6).
//
// σ-map (blur, pixels): σ = λg·|D − h| with D and the focus h in [0, 255] and λg = blur_gain/255.
// Attenuation (inverse-square law): Ri = λi·D/255 + α, a = 1/Ri².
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

/// What a scene's forward model depends on besides the depth map and the focus.
struct SceneParams {
    double blur_gain = 3.0;                      ///< λg·255: σ at |D − h| = 255 (pixels)
    double atten_gain = 0.15;                    ///< λi
    double atten_offset = 1.0;                   ///< α
    double target_scale = 1.0 / (1.15 * 1.15);   ///< s: the target T' = s·T
};

/// Throws std::invalid_argument naming the first parameter that is NaN, infinite or out of range
/// (blur_gain ≥ 0, atten_offset > 0, target_scale > 0; atten_gain any finite value).
inline void validate(const SceneParams& p) {
    auto need = [](bool ok, const char* name, double v, const char* rule) {
        if (!ok) throw std::invalid_argument(std::string("prodeb: scene parameter ") + name + " = " + std::to_string(v) + " must be " + rule);
    };
    need(std::isfinite(p.blur_gain) && p.blur_gain >= 0.0, "blur_gain", p.blur_gain, "finite and >= 0");
    need(std::isfinite(p.atten_gain), "atten_gain", p.atten_gain, "finite");
    need(std::isfinite(p.atten_offset) && p.atten_offset > 0.0, "atten_offset", p.atten_offset, "finite and > 0");
    need(std::isfinite(p.target_scale) && p.target_scale > 0.0, "target_scale", p.target_scale, "finite and > 0");
}

namespace detail {
/// Throws std::domain_error unless every depth value is finite and in [0, 255].
inline void validate_depth(const Image& depth, const std::string& what) {
    if (depth.empty()) throw std::invalid_argument("prodeb: " + what + ": the depth map is empty");
    check_finite(depth, what + ": depth map");
    for (std::size_t i = 0; i < depth.size(); ++i)
        if (depth[i] < 0.0f || depth[i] > 255.0f)
            throw std::domain_error("prodeb: " + what + ": depth value " + std::to_string(depth[i]) + " at row " + std::to_string(i / depth.width()) +
                                    ", column " + std::to_string(i % depth.width()) + " is outside [0, 255]");
}
}  // namespace detail

/// σ(i,j) = (blur_gain/255)·|D(i,j) − h| in pixels. D must be finite and in [0, 255]
/// (std::domain_error), h finite and in [0, 255] (std::invalid_argument).
inline Image sigma_map_from_depth(const Image& depth, double focus_h, const SceneParams& p = {}) {
    validate(p);
    if (!std::isfinite(focus_h) || focus_h < 0.0 || focus_h > 255.0)
        throw std::invalid_argument("prodeb: sigma_map_from_depth: focus " + std::to_string(focus_h) + " must be finite and in [0, 255]");
    detail::validate_depth(depth, "sigma_map_from_depth");
    const double gain = p.blur_gain / 255.0;
    Image sigma(depth.extent());
    for (std::size_t i = 0; i < depth.size(); ++i) sigma[i] = static_cast<float>(gain * std::fabs(static_cast<double>(depth[i]) - focus_h));
    return sigma;
}

/// a(i,j) = 1/Ri², Ri = atten_gain·D/255 + atten_offset. Throws std::invalid_argument when some
/// Ri ≤ 0 (a negative atten_gain can bring it there).
inline Image attenuation_from_depth(const Image& depth, const SceneParams& p = {}) {
    validate(p);
    detail::validate_depth(depth, "attenuation_from_depth");
    Image a(depth.extent());
    for (std::size_t i = 0; i < depth.size(); ++i) {
        const double ri = p.atten_gain * static_cast<double>(depth[i]) / 255.0 + p.atten_offset;
        if (!(ri > 0.0))
            throw std::invalid_argument("prodeb: attenuation_from_depth: distance factor Ri = " + std::to_string(ri) + " <= 0 at depth " +
                                        std::to_string(depth[i]) + " (atten_gain " + std::to_string(p.atten_gain) + ")");
        a[i] = static_cast<float>(1.0 / (ri * ri));
    }
    return a;
}

/// Median of all pixels (prodeb::median of prodeb/median.hpp: the mean of the two middle values
/// for an even count), e.g. the default focus of a depth map. Throws std::domain_error on NaN/Inf
/// (naming the pixel), std::invalid_argument when empty.
inline double median(const Image& img) {
    if (img.empty()) throw std::invalid_argument("prodeb: median of an empty image");
    check_finite(img, "median input");
    return median(std::span<const float>(img.data(), img.size()));
}

PRODEB_END_NAMESPACE
