// SPDX-License-Identifier: MIT
// prodeb — colour compensation around any grey method (docs/design.md §8).
//
// The projector's channel k reaches the camera blurred by its own F_k (σ_k = s_k·σ: chromatic
// defocus, s = (1, 1, 1) by default) and mixed by M (colour_mixing.hpp):
//     R_camera = M · [F_0 P_0, F_1 P_1, F_2 P_2].
// Per channel: the camera-space target T is taken to the projector's colours, U = clip(M⁻¹T, 0, 1)
// (values outside [0,1] are colours the projector's primaries cannot mix at full power or less:
// clipped and counted), and channel k is compensated on its own, P_k = method(U_k, O_k, s_k): exact
// for the classical methods (F_k known). The network also needs O_k = F_k U_k, the observation of U
// projected. The observation R the caller has is the capture of T itself (R = M [F_j T_j]), so
// O = M⁻¹(M⁻¹R): with equal channel blurs F_k U_k = Σ_j (M⁻¹)_kj F T_j = (M⁻¹ [F T_j])_k exactly
// (where U was not clipped); with per-channel blur it is an approximation.
// Luma: P_Y = method(Y(U), Y(O), s_Y) with s_Y the luma-weighted mean of s, and the target's
// chroma scaled by the target scale S (the camera should see S·T): P = RGB(P_Y, S·Cb(U), S·Cr(U)),
// one pass instead of three. Its chroma is not deblurred, and P leaves [0,1] where the target's
// chroma does not fit around P_Y: those values are clamped to [0,1] (what a projector shows) and
// counted in the result.
// Grey: the luma of T and R, one grey P (as for a grey picture); no mixing or per-channel blur.
#pragma once

#include "prodeb/colour/colour_mixing.hpp"
#include "prodeb/colour/colour_mode.hpp"
#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/colour/ycbcr.hpp"
#include "prodeb/config.hpp"
#include "prodeb/scene/forward_model.hpp"

#include <array>
#include <cmath>
#include <concepts>
#include <map>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE

/// How the projector's colours reach the camera.
struct ColourSetup {
    ColourMixing mixing;                       ///< M, identity by default
    std::array<double, 3> blur_scale{1, 1, 1}; ///< s_k: σ_k = s_k·σ (chromatic defocus)

    /// The blur scale luma mode uses: Σ w_k s_k with the Rec. 601 weights.
    double luma_blur_scale() const noexcept { return luma_r * blur_scale[0] + luma_g * blur_scale[1] + luma_b * blur_scale[2]; }
    bool is_trivial() const noexcept { return mixing.is_identity() && blur_scale == std::array<double, 3>{1, 1, 1}; }

    /// std::invalid_argument unless every s_k is finite and in [0, max_blur_scale].
    void validate() const {
        for (std::size_t k = 0; k < 3; ++k)
            if (!(blur_scale[k] >= 0.0 && blur_scale[k] <= max_blur_scale))
                throw std::invalid_argument("prodeb: channel blur scale " + std::to_string(blur_scale[k]) + " (channel " + "RGB"[k] +
                                            ") is outside [0, " + std::to_string(max_blur_scale) + "]");
    }
    static constexpr double max_blur_scale = 16.0;
};

/// A grey method: P for the unscaled target plane `target`, the observation plane `observed`
/// (nullptr when the caller has none) and the channel's blur scale.
template <class M>
concept GreyMethod = requires(M m, const Image& t, const Image* o, double s) {
    { m(t, o, s) } -> std::convertible_to<Image>;
};

struct ColourResult {
    RgbImage projector;            ///< P (grey mode: three equal planes)
    std::size_t clamped = 0;       ///< luma mode: values of P clamped into [0,1]
    std::size_t out_of_gamut = 0;  ///< values of M⁻¹T outside [0,1] (colours the projector cannot mix), clipped
};

/// P for target T (and observation R, or nullptr) in `mode`; `target_scale` is S (used by luma mode
/// for the chroma). std::invalid_argument for planes of different sizes, and for mixing or per-channel
/// blur in grey mode (a grey P cannot undo them).
template <GreyMethod Method>
ColourResult compensate_colour(ColourMode mode, const RgbImage& target, const RgbImage* observed, const ColourSetup& setup, double target_scale,
                               Method&& method) {
    require_rgb_planes(target, "colour target");
    if (observed) {
        require_rgb_planes(*observed, "colour observation");
        require_same_size(target[0], (*observed)[0], "colour compensation (target vs observed)");
    }
    setup.validate();
    ColourResult out;
    if (mode == ColourMode::grey) {
        if (!setup.is_trivial())
            throw std::invalid_argument("prodeb: colour mixing and per-channel blur need colour mode luma or per-channel, not grey");
        const Image y = luma_of(target);
        const Image yo = observed ? luma_of(*observed) : Image();
        const Image p = method(y, observed ? &yo : nullptr, 1.0);
        out.projector = grey_to_rgb(p);
        return out;
    }
    // The target in the projector's colours; where M⁻¹T leaves [0,1] the colour lies outside what
    // the projector's primaries can mix to: it is clipped there (the nearest colour it can show,
    // channel by channel) and counted. The observation: see the header comment.
    RgbImage u = setup.mixing.undo(target);
    if (!setup.mixing.is_identity())
        for (Image& plane : u)
            for (std::size_t i = 0; i < plane.size(); ++i)
                if (plane[i] < 0.0f || plane[i] > 1.0f) {
                    plane[i] = plane[i] < 0.0f ? 0.0f : 1.0f;
                    ++out.out_of_gamut;
                }
    const RgbImage o = observed ? setup.mixing.undo(setup.mixing.undo(*observed)) : RgbImage{};
    if (mode == ColourMode::per_channel) {
        for (std::size_t k = 0; k < 3; ++k) out.projector[k] = method(u[k], observed ? &o[k] : nullptr, setup.blur_scale[k]);
        return out;
    }
    YCbCrImage ycc = to_ycbcr(u);
    const Image yo = observed ? luma_of(o) : Image();
    ycc[0] = method(ycc[0], observed ? &yo : nullptr, setup.luma_blur_scale());
    for (std::size_t c = 1; c < 3; ++c)
        for (std::size_t i = 0; i < ycc[c].size(); ++i) ycc[c][i] = static_cast<float>(target_scale * ycc[c][i]);
    out.projector = from_ycbcr(ycc);
    for (Image& plane : out.projector)
        for (std::size_t i = 0; i < plane.size(); ++i)
            if (plane[i] < 0.0f || plane[i] > 1.0f) {
                plane[i] = plane[i] < 0.0f ? 0.0f : 1.0f;
                ++out.clamped;
            }
    return out;
}

/// s·σ, the σ-map of a channel blurred s times as much (the map itself when s = 1).
inline Image blur_scaled_sigma(const Image& sigma, double s) { return s == 1.0 ? sigma : scaled_target(sigma, s); }

/// The forward models of the channels of one scene: F with σ scaled by s (a channel's blur scale),
/// each built once, at its first use (σ-map, attenuation and blur taps depend only on the scene).
/// Not thread-safe: one per thread, or built before threads share it.
class ChannelForwardModels {
public:
    ChannelForwardModels(Image sigma, Image attenuation) : sigma_(std::move(sigma)), atten_(std::move(attenuation)) {}
    const ForwardModel& at(double blur_scale) {
        auto it = models_.find(blur_scale);
        if (it == models_.end())
            it = models_.emplace(blur_scale, ForwardModel(blur_scaled_sigma(sigma_, blur_scale), atten_)).first;
        return it->second;
    }
    /// F_s x.
    Image project(const Image& x, double blur_scale) { return at(blur_scale).apply(x); }

private:
    Image sigma_, atten_;
    std::map<double, ForwardModel> models_;
};

/// What the camera sees when the projector shows x: M·[project(x_k, s_k)]; `project` applies the
/// grey forward model with the blur scaled by s_k.
template <class Project>
    requires requires(Project p, const Image& x, double s) {
        { p(x, s) } -> std::convertible_to<Image>;
    }
RgbImage project_colour(const RgbImage& x, const ColourSetup& setup, Project&& project) {
    require_rgb_planes(x, "colour projection");
    setup.validate();
    RgbImage y;
    for (std::size_t k = 0; k < 3; ++k) y[k] = project(x[k], setup.blur_scale[k]);
    return setup.mixing.apply(y);
}

PRODEB_END_NAMESPACE
