// SPDX-License-Identifier: MIT
// prodeb — named blur families: the PSF a surface really has, for `prodeb project`, `eval` and
// `train` (`--blur`).
//
//   gauss        the Gaussian defocus of docs/design.md §3 (the classical methods' model)
//   pillbox      geometric defocus: a uniform disc of the same second moment (blur_shape.hpp)
//   anisotropic  an elliptical Gaussian: aspect 0.5, major axis at 30° (e.g. a surface tilted
//                against the projector's axis)
//   subsurface   Gaussian defocus, then a subsurface-scattering tail: 30 % of the light spread by
//                the default sum-of-Gaussians profile (subsurface.hpp)
//   mixture      a lens and a material together: half pillbox, half Gaussian, then a 15 % tail
//
// All of them are sized by the same σ-map, so the σ a dot-pattern calibration measures by moments
// is the same for every family: the classical methods get that Gaussian σ-map (what their user
// has); a network gets only T and R.
//
// SurfaceScene is the surface's forward model, F = a ⊙ K(A p) with A the family's defocus and K its
// scattering (the identity for the families without a tail). For gauss it is ForwardModel bit for bit.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/blur_shape.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/scene.hpp"
#include "prodeb/scene/stages.hpp"
#include "prodeb/scene/subsurface.hpp"

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

enum class BlurFamily { gauss, pillbox, anisotropic, subsurface, mixture };

/// Every family, in the order of the table above (the CLI's list and its help are derived from it).
inline constexpr std::array<BlurFamily, 5> blur_families = {BlurFamily::gauss, BlurFamily::pillbox, BlurFamily::anisotropic,
                                                            BlurFamily::subsurface, BlurFamily::mixture};

inline constexpr std::string_view to_string(BlurFamily f) noexcept {
    switch (f) {
        case BlurFamily::gauss: return "gauss";
        case BlurFamily::pillbox: return "pillbox";
        case BlurFamily::anisotropic: return "anisotropic";
        case BlurFamily::subsurface: return "subsurface";
        case BlurFamily::mixture: return "mixture";
    }
    return "?";
}

/// The family of a name; std::invalid_argument listing the names otherwise.
inline BlurFamily parse_blur_family(std::string_view name) {
    for (BlurFamily f : blur_families)
        if (name == to_string(f)) return f;
    std::string all;
    for (BlurFamily f : blur_families) {
        if (!all.empty()) all += ", ";
        all += to_string(f);
    }
    throw std::invalid_argument("prodeb: unknown blur family '" + std::string(name) + "' (one of: " + all + ")");
}

/// What a family is: the defocus PSF's shape and the scattering after it.
struct BlurModel {
    BlurShape shape{};
    SubsurfaceParams subsurface{};  ///< fraction 0: no scattering

    bool is_gaussian() const noexcept { return shape.kind == BlurKind::gaussian && subsurface.fraction == 0.0; }
};

/// A family's model with its default parameters (the table above).
inline BlurModel blur_model(BlurFamily f) {
    BlurModel m;
    switch (f) {
        case BlurFamily::gauss: break;
        case BlurFamily::pillbox: m.shape.kind = BlurKind::pillbox; break;
        case BlurFamily::anisotropic:
            m.shape.kind = BlurKind::elliptical;
            m.shape.aspect = 0.5;
            m.shape.angle_degrees = 30.0;
            break;
        case BlurFamily::subsurface: m.subsurface.fraction = 0.3; break;
        case BlurFamily::mixture:
            m.shape.kind = BlurKind::mixture;
            m.shape.pillbox_share = 0.5;
            m.subsurface.fraction = 0.15;
            break;
    }
    return m;
}

/// Throws std::invalid_argument for a bad shape or scattering profile.
inline void validate(const BlurModel& m) {
    validate(m.shape);
    Subsurface check(m.subsurface);
}

/// The surface's forward model F (linear; noise is added by the caller).
using SurfaceScene = Scene<Defocus, Subsurface, Attenuation>;

/// F of a scene from its maps (σ px, a = 1/Ri²) and a blur model.
inline SurfaceScene surface_scene(Image sigma, Image atten, const BlurModel& m) {
    validate(m);
    SurfaceScene s;
    s.stage<Defocus>().set_options({m.shape});
    s.stage<Defocus>().set_sigma(std::move(sigma));
    s.stage<Subsurface>().set(m.subsurface);
    s.stage<Attenuation>().set(std::move(atten));
    return s;
}

PRODEB_END_NAMESPACE
