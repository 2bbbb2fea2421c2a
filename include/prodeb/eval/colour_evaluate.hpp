// SPDX-License-Identifier: MIT
// prodeb — the colour comparison behind `prodeb eval --colour MODES` (docs/design.md §8):
// every method in every colour mode on every scene, scored in colour.
//
// Per scene (colour target T, depth map D, focus h): σ and a from D and h (Gaussian blur; channel k
// blurs with σ_k = s_k·σ), the camera's observation R = M·[F_k T_k] (no noise), T' = S·T.
//   P          compensate_colour(mode, T, R, setup, S, method) (colour_compensation.hpp): per-channel
//              runs the method three times (on M⁻¹T), luma once (on Y), grey once (on the luma)
//   quality    what the camera sees, M·[F_k P_k], against T': colour PSNR (all channels' pixels),
//              SSIM (mean over channels) and mean CIEDE2000 ΔE (the planes read as sRGB), mean over
//              scenes; grey mode shows a grey P, so its error includes the colour it cannot show
//   time       wall time of producing P (unmixing, colour conversions and every pass), `repeats`
//              runs per scene on the calling thread count, median over all runs of all scenes
//   clamped    luma mode's values of P clamped into [0, 1] (the target's chroma around P_Y), in
//              percent of P's values, mean over scenes
//   gamut      with colour mixing: values of M⁻¹T outside [0,1] (outside the projector's gamut), clipped
// Everything except the times is deterministic.
#pragma once

#include "prodeb/colour/colour_compensation.hpp"
#include "prodeb/colour/colour_metrics.hpp"
#include "prodeb/config.hpp"
#include "prodeb/eval/methods.hpp"
#include "prodeb/eval/scene_list.hpp"
#include "prodeb/median.hpp"
#include "prodeb/scene/forward_model.hpp"
#include "prodeb/scene/maps.hpp"

#include <chrono>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

struct ColourEvalOptions {
    std::vector<ColourMode> modes{ColourMode::luma, ColourMode::per_channel};
    ColourSetup setup;    ///< mixing M and per-channel blur scales
    SceneParams params;   ///< blur gain, attenuation, target scale S
    int repeats = 1;      ///< timed runs per scene (≥ 1)
    std::function<void(std::size_t scene, std::size_t scenes, const std::string& name)> progress;
};

struct ColourRow {
    std::string method;
    ColourMode mode = ColourMode::per_channel;
    double psnr = 0.0, ssim = 0.0, delta_e = 0.0;  ///< means over scenes
    double ms = 0.0;                               ///< median
    double clamped_percent = 0.0;                  ///< mean over scenes
    double out_of_gamut_percent = 0.0;             ///< values of M⁻¹T clipped into [0,1], mean over scenes
};

struct ColourEvalResult {
    std::vector<ColourRow> rows;  ///< method-major: every mode of the first method, then the next
    std::size_t scenes = 0;
    std::size_t threads = 1;
    ColourSetup setup;
    double target_scale = 0.0;
};

/// Runs the comparison. std::invalid_argument for a scene set without colour targets, no modes or
/// repeats < 1; std::runtime_error from a method that returns a bad P.
inline ColourEvalResult evaluate_colour(const SceneSet& set, const std::vector<MethodSpec>& methods, const std::vector<NetworkModel>& networks,
                                        const ColourEvalOptions& o) {
    if (set.colour_targets.size() != set.targets.size())
        throw std::invalid_argument("prodeb: colour evaluation: the scene set has no colour targets (load it with colour = true)");
    if (o.modes.empty()) throw std::invalid_argument("prodeb: colour evaluation: no colour mode");
    if (o.repeats < 1) throw std::invalid_argument("prodeb: colour evaluation: repeats must be >= 1");
    o.setup.validate();
    const double S = o.params.target_scale;
    struct Acc {
        double psnr = 0, ssim = 0, delta_e = 0, clamped = 0, gamut = 0;
        std::vector<double> ms;
    };
    std::vector<Acc> acc(methods.size() * o.modes.size());
    for (std::size_t si = 0; si < set.scenes.size(); ++si) {
        const SceneRef& sc = set.scenes[si];
        if (o.progress) o.progress(si, set.scenes.size(), set.describe(sc));
        const RgbImage& T = set.colour_targets.at(sc.target);
        const Image& D = set.depths.at(sc.depth).image;
        ChannelForwardModels models(sigma_map_from_depth(D, sc.focus, o.params), attenuation_from_depth(D, o.params));
        auto model = [&](double s) -> const ForwardModel& { return models.at(s); };
        auto project = [&](const Image& x, double s) { return models.project(x, s); };
        const RgbImage R = project_colour(T, o.setup, project);  // the capture of T itself
        const RgbImage Ts = scaled_target(T, S);
        for (std::size_t mi = 0; mi < methods.size(); ++mi)
            for (std::size_t k = 0; k < o.modes.size(); ++k) {
                auto plane_method = [&](const Image& t, const Image* r, double s) {
                    const Image ts = scaled_target(t, S);
                    return run_method(methods[mi], MethodInputs{t, ts, model(s), *r}, networks);
                };
                Acc& a = acc[mi * o.modes.size() + k];
                ColourResult res;
                for (int rep = 0; rep < o.repeats; ++rep) {
                    const auto t0 = std::chrono::steady_clock::now();
                    res = compensate_colour(o.modes[k], T, &R, o.setup, S, plane_method);
                    a.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                }
                const RgbImage seen = project_colour(res.projector, o.setup, project);
                a.psnr += psnr_rgb(seen, Ts);
                a.ssim += ssim_rgb(seen, Ts);
                a.delta_e += delta_e_mean(seen, Ts);
                a.clamped += 100.0 * static_cast<double>(res.clamped) / static_cast<double>(3 * T[0].size());
                a.gamut += 100.0 * static_cast<double>(res.out_of_gamut) / static_cast<double>(3 * T[0].size());
            }
    }
    ColourEvalResult out;
    out.scenes = set.scenes.size();
    out.threads = num_threads();
    out.setup = o.setup;
    out.target_scale = S;
    const double n = static_cast<double>(set.scenes.size());
    for (std::size_t mi = 0; mi < methods.size(); ++mi)
        for (std::size_t k = 0; k < o.modes.size(); ++k) {
            Acc& a = acc[mi * o.modes.size() + k];
            out.rows.push_back({methods[mi].name, o.modes[k], a.psnr / n, a.ssim / n, a.delta_e / n,
                                median_in_place(std::span<double>(a.ms), "colour evaluation time"), a.clamped / n, a.gamut / n});
        }
    return out;
}

}  // namespace eval
PRODEB_END_NAMESPACE
