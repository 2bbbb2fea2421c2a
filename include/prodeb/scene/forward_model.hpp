// SPDX-License-Identifier: MIT
// prodeb — the forward model F of a scene (docs/design.md §3): F p = a ⊙ (A p), Fᵀ u = Aᵀ (a ⊙ u).
//
// A is the spatially varying blur of the σ-map (exact: ShapedSpatialBlur, Gaussian by default — the
// separable SpatialBlur — or another PSF shape; or the K-level FastSpatialBlur of the Gaussian, for
// training), a = 1/Ri² the per-pixel attenuation. Noise is added
// separately (scene/noise.hpp), so F stays linear and Fᵀ is its exact adjoint.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/blur_exact.hpp"
#include "prodeb/scene/blur_fast.hpp"
#include "prodeb/scene/blur_shaped.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/noise.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE

namespace detail {
/// Throws std::invalid_argument unless the maps have the same size, std::domain_error unless
/// every attenuation is finite and > 0.
inline void validate_forward_maps(const Image& sigma, const Image& atten, const std::string& what) {
    require_same_size(sigma, atten, what + ": sigma map and attenuation map");
    check_finite(atten, what + ": attenuation map");
    for (std::size_t i = 0; i < atten.size(); ++i)
        if (!(atten[i] > 0.0f))
            throw std::domain_error("prodeb: " + what + ": attenuation map value " + std::to_string(atten[i]) + " at " + pixel_position(i, atten.width()) +
                                    " must be > 0");
}
}  // namespace detail

/// F = diag(a)·A for a blur operator type (ShapedSpatialBlur, SpatialBlur or FastSpatialBlur).
template <class Blur>
class BasicForwardModel {
public:
    Extent extent() const noexcept { return blur_.extent(); }
    const Image& sigma() const noexcept { return sigma_; }
    const Image& attenuation() const noexcept { return atten_; }
    const Blur& blur() const noexcept { return blur_; }

    /// out = a ⊙ (A p); out is resized if needed and may be p itself.
    void apply(const Image& p, Image& out) const { blur_.apply_and_scale(p, atten_, out); }
    /// out = Aᵀ (a ⊙ u); out is resized if needed and may be u itself.
    void adjoint(const Image& u, Image& out) const { blur_.scale_and_adjoint(u, atten_, out); }
    Image apply(const Image& p) const { Image out; apply(p, out); return out; }
    Image adjoint(const Image& u) const { Image out; adjoint(u, out); return out; }

protected:
    struct Maps {
        Image sigma, atten;
    };
    // Checks the maps (sizes, a > 0) before the blur is built from σ (which checks σ).
    static Maps validated(Image sigma, Image atten, const std::string& what) {
        detail::validate_forward_maps(sigma, atten, what);
        return {std::move(sigma), std::move(atten)};
    }
    template <class... BlurArgs>
    explicit BasicForwardModel(Maps maps, const BlurArgs&... blur_args)
        : sigma_(std::move(maps.sigma)), atten_(std::move(maps.atten)), blur_(sigma_, blur_args...) {}

    Image sigma_, atten_;
    Blur blur_;
};

/// The forward model with the exact blur (the reference; used by project, eval and the baselines),
/// Gaussian unless a shape is given. Throws std::invalid_argument when the maps differ in size or
/// the shape is invalid, std::domain_error for an attenuation that is not finite and > 0 or an
/// invalid σ (see ShapedSpatialBlur).
class ForwardModel : public BasicForwardModel<ShapedSpatialBlur> {
public:
    ForwardModel(Image sigma, Image atten, const BlurShape& shape = {})
        : BasicForwardModel(validated(std::move(sigma), std::move(atten), "ForwardModel"), shape) {}
    const BlurShape& shape() const noexcept { return blur_.shape(); }
};

/// The forward model with the K-level fast blur (an option for training).
class FastForwardModel : public BasicForwardModel<FastSpatialBlur> {
public:
    FastForwardModel(Image sigma, Image atten, int levels_K)
        : BasicForwardModel(validated(std::move(sigma), std::move(atten), "FastForwardModel"), levels_K) {}
};

/// The scene's exact forward model from a depth map in [0, 255] and a focus h in [0, 255].
inline ForwardModel forward_model_from_depth(const Image& depth, double focus_h, const SceneParams& p = {}, const BlurShape& shape = {}) {
    return ForwardModel(sigma_map_from_depth(depth, focus_h, p), attenuation_from_depth(depth, p), shape);
}

PRODEB_END_NAMESPACE
