// SPDX-License-Identifier: MIT
// prodeb — the calibration step of the classical methods (docs/design.md §4, last bullet; §7 `prodeb
// calibrate`): dot pattern → captured through F → σ-map.
//
//   estimate_sigma_map(captured, pattern, options)   the real-world step: fit the dots of a capture
//                                                    (dot_fit.hpp) and interpolate them to every
//                                                    pixel (grid_interpolation.hpp);
//   simulate_dot_capture(F, pattern, σn, seed)       what the camera sees: F(pattern) + N(0, σn²)
//                                                    (scene/noise.hpp's counter-based noise);
//   calibrate_sigma_map(depth, focus, params, o)     both, for a simulated scene (also from a
//                                                    ForwardModel): the function the evaluation times.
//
// Policy for unusable dots: by default every dot must be usable, otherwise std::runtime_error names
// how many dots failed and why (per status). With allow_partial the unusable dots are filled from the
// usable ones (harmonic fill, grid_interpolation.hpp) as long as at least min_usable_fraction of the
// dots are usable. The result always lists every dot's status, so a caller can see what was filled.
//
// Besides the σ-map the result holds the attenuation map a recovered from the dots' brightness
// (A/(dot − background level), interpolated the same way); σ is clamped at 0 after extrapolation
// beyond the outer dots (a negative σ is meaningless; the clamped pixel count is reported).
//
// Dark frame: with a projector black level (the pattern's background level > 0) the camera also
// sees the blurred black level, which the forward model's edge normalisation makes non-flat along
// the image border; estimate_sigma_map subtracts a dark frame (a capture of the projector showing
// only the background level) when given one, and the simulation captures one by default
// (CalibrationOptions::dark_frame). With a background level of 0 there is nothing to subtract.
//
// Cost at the default 17×17 grid: rendering and projection are one application of F; the fit is
// about 25 evaluations of the dot model per dot and pass on a spacing×spacing window (see
// benchmarks/bench_calibration.cpp); the interpolation is one pass over the image per map.
#pragma once

#include "prodeb/calibration/dot_fit.hpp"
#include "prodeb/calibration/dot_pattern.hpp"
#include "prodeb/calibration/grid_interpolation.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/forward_model.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/noise.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

struct CalibrationOptions {
    DotPatternOptions pattern;
    DotFitOptions fit;
    double noise_sigma = 0.0;          ///< simulated camera noise σn (image units; simulation only)
    std::uint64_t seed = 0;            ///< noise seed (simulation only)
    bool allow_partial = false;        ///< fill unusable dots from usable ones instead of throwing
    double min_usable_fraction = 0.5;  ///< with allow_partial: fewer usable dots than this fraction throws
    bool keep_capture = false;         ///< keep the (simulated) captured image in the result
    bool dark_frame = true;            ///< simulation: also capture the projector's black level and subtract it
                                       ///< (only when the pattern's background level is > 0)
};

/// Throws std::invalid_argument naming the first invalid option.
inline void validate(const CalibrationOptions& o) {
    validate(o.pattern);
    validate(o.fit);
    if (!std::isfinite(o.noise_sigma) || o.noise_sigma < 0.0)
        throw std::invalid_argument("prodeb: calibration: noise sigma = " + std::to_string(o.noise_sigma) + " must be finite and >= 0");
    if (!std::isfinite(o.min_usable_fraction) || o.min_usable_fraction < 0.0 || o.min_usable_fraction > 1.0)
        throw std::invalid_argument("prodeb: calibration: min_usable_fraction = " + std::to_string(o.min_usable_fraction) + " must be in [0, 1]");
}

/// Wall time of each stage in seconds (simulation stages are 0 for estimate_sigma_map).
struct CalibrationTimes {
    double render = 0.0, project = 0.0, fit = 0.0, interpolate = 0.0, total = 0.0;
};

struct CalibrationResult {
    DotPattern pattern;
    std::vector<DotFit> dots;       ///< every dot, row-major over the grid
    DotCounts counts;
    double noise_estimate = 0.0;    ///< robust noise σ of the fit residuals
    Image sigma_map;                ///< σ (px) at every pixel
    Image attenuation_map;          ///< a = 1/Ri² at every pixel, from the dots' brightness
    std::size_t sigma_clamped = 0;  ///< pixels whose extrapolated σ was negative and set to 0
    CalibrationTimes times;
    Image captured;                 ///< the capture, when CalibrationOptions::keep_capture

    /// One line: "289 dots: 289 used, 0 missing, ...; noise 0.0101; sigma 0.02..2.97 px".
    std::string summary() const {
        float lo = 0.0f, hi = 0.0f;
        if (!sigma_map.empty()) {
            const auto mm = std::minmax_element(sigma_map.data(), sigma_map.data() + sigma_map.size());
            lo = *mm.first;
            hi = *mm.second;
        }
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "%zu dots: %zu used, %zu missing, %zu merged, %zu border, %zu displaced, %zu poor fit; noise estimate %.4g; "
                      "sigma %.3g..%.3g px",
                      counts.total, counts.ok, counts.missing, counts.merged, counts.border, counts.displaced, counts.poor_fit, noise_estimate,
                      static_cast<double>(lo), static_cast<double>(hi));
        return buf;
    }
};

namespace detail {
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// "12 of 289 dots are unusable: 7 missing (why), 5 merged (why)".
inline std::string unusable_message(const DotCounts& c, const DotPattern& p, const DotFitOptions& fo) {
    std::string s = std::to_string(c.unusable()) + " of " + std::to_string(c.total) + " dots are unusable:";
    bool first = true;
    for (DotStatus st : {DotStatus::missing, DotStatus::merged, DotStatus::border, DotStatus::displaced, DotStatus::poor_fit}) {
        const std::size_t k = c.of(st);
        if (k == 0) continue;
        s += first ? " " : ", ";
        first = false;
        s += std::to_string(k) + " " + to_string(st) + " (" + explain(st);
        if (st == DotStatus::merged) {
            char buf[160];
            const double box_var = (static_cast<double>(p.dot_size) * p.dot_size - 1.0) / 12.0;
            const double lim = fo.max_sigma_per_spacing * static_cast<double>(p.min_spacing());
            std::snprintf(buf, sizeof buf, ": sigma above %.3g px at spacing %zu px; use a larger spacing", std::sqrt(std::max(0.0, lim * lim - box_var)),
                          p.min_spacing());
            s += buf;
        }
        s += ")";
    }
    return s;
}
}  // namespace detail

/// The σ-map (and attenuation map) from a captured image of `pattern` (same extent; finite). A
/// dark frame (a capture of the projector showing only the pattern's background level, same
/// extent) is subtracted first when given. Throws std::runtime_error when too many dots are
/// unusable (see the policy above), std::invalid_argument / std::domain_error for invalid options,
/// sizes or pixels.
inline CalibrationResult estimate_sigma_map(const Image& captured, const DotPattern& pattern, const CalibrationOptions& o = {},
                                            const Image* dark_frame = nullptr) {
    validate(o);
    const auto t0 = std::chrono::steady_clock::now();
    CalibrationResult res;
    res.pattern = pattern;
    Image diff;
    if (dark_frame) {
        require_same_size(captured, *dark_frame, "estimate_sigma_map: captured image and dark frame");
        check_finite(*dark_frame, "estimate_sigma_map: dark frame");
        diff = captured;
        for (std::size_t i = 0; i < diff.size(); ++i) diff[i] -= (*dark_frame)[i];
    }
    DotFitReport rep = fit_dots(dark_frame ? diff : captured, pattern, o.fit);
    res.dots = std::move(rep.dots);
    res.counts = rep.counts;
    res.noise_estimate = rep.noise_estimate;
    res.times.fit = detail::seconds_since(t0);

    const DotCounts& c = res.counts;
    if (c.ok == 0) throw std::runtime_error("prodeb: calibration failed: no usable dot; " + detail::unusable_message(c, pattern, o.fit));
    if (c.ok < c.total) {
        if (!o.allow_partial)
            throw std::runtime_error("prodeb: calibration failed: " + detail::unusable_message(c, pattern, o.fit) +
                                     " (allow_partial fills them from their neighbours)");
        const double frac = static_cast<double>(c.ok) / static_cast<double>(c.total);
        if (frac < o.min_usable_fraction) {
            char buf[96];
            std::snprintf(buf, sizeof buf, " (only %.1f%% usable, below min_usable_fraction %.1f%%)", 100.0 * frac, 100.0 * o.min_usable_fraction);
            throw std::runtime_error("prodeb: calibration failed: " + detail::unusable_message(c, pattern, o.fit) + buf);
        }
    }

    const auto t1 = std::chrono::steady_clock::now();
    const std::size_t n = res.dots.size();
    std::vector<double> sig(n, 0.0), att(n, 0.0);
    std::vector<char> valid(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
        valid[k] = res.dots[k].usable();
        if (valid[k]) {
            sig[k] = res.dots[k].sigma;
            att[k] = res.dots[k].attenuation;
        }
    }
    const std::size_t g = static_cast<std::size_t>(pattern.grid);
    res.sigma_map = interpolate_grid_nodes(pattern, fill_grid_nodes(std::move(sig), valid, g));
    res.attenuation_map = interpolate_grid_nodes(pattern, fill_grid_nodes(std::move(att), valid, g));
    for (std::size_t i = 0; i < res.sigma_map.size(); ++i)
        if (res.sigma_map[i] < 0.0f) {
            res.sigma_map[i] = 0.0f;
            ++res.sigma_clamped;
        }
    for (std::size_t i = 0; i < res.attenuation_map.size(); ++i)
        if (!(res.attenuation_map[i] > 0.0f))
            throw std::runtime_error("prodeb: calibration failed: the interpolated attenuation is not positive at " +
                                     detail::pixel_position(i, res.attenuation_map.width()) + " (the dots' brightness is inconsistent)");
    res.times.interpolate = detail::seconds_since(t1);
    res.times.total = detail::seconds_since(t0);
    if (o.keep_capture) res.captured = captured;
    return res;
}

/// The simulated capture F(pattern) + N(0, σn²) for a forward model (ForwardModel or any type with
/// extent() and apply(p, out)).
template <class Model>
Image simulate_dot_capture(const Model& model, const DotPattern& pattern, double noise_sigma, std::uint64_t seed) {
    if (model.extent() != pattern.extent)
        throw std::invalid_argument("prodeb: simulate_dot_capture: the forward model is " + to_string(model.extent()) + " but the dot pattern is " +
                                    to_string(pattern.extent));
    Image r;
    model.apply(render_dot_pattern(pattern), r);
    add_gaussian_noise(r, noise_sigma, seed);
    return r;
}

/// The whole calibration for a simulated scene: render the pattern, project it through the model,
/// add noise, fit and interpolate (times of every stage in the result).
template <class Model>
CalibrationResult calibrate_sigma_map(const Model& model, const CalibrationOptions& o = {}) {
    validate(o);
    const auto t0 = std::chrono::steady_clock::now();
    const DotPattern pattern = make_dot_pattern(model.extent(), o.pattern);
    const Image shown = render_dot_pattern(pattern);
    const double t_render = detail::seconds_since(t0);
    const auto t1 = std::chrono::steady_clock::now();
    Image captured, dark;
    model.apply(shown, captured);
    add_gaussian_noise(captured, o.noise_sigma, o.seed);
    const bool use_dark = o.dark_frame && pattern.background_level > 0.0;
    if (use_dark) {
        // The black frame, with noise independent of the pattern capture's.
        model.apply(Image(pattern.extent, static_cast<float>(pattern.background_level)), dark);
        add_gaussian_noise(dark, o.noise_sigma, o.seed ^ 0x5DEECE66Dull);
    }
    const double t_project = detail::seconds_since(t1);
    CalibrationResult res = estimate_sigma_map(captured, pattern, o, use_dark ? &dark : nullptr);
    res.times.render = t_render;
    res.times.project = t_project;
    res.times.total = detail::seconds_since(t0);
    return res;
}

/// calibrate_sigma_map for the scene of a depth map in [0, 255] and focus h in [0, 255] (the exact
/// forward model of docs/design.md §3; std::domain_error for NaN or out-of-range depth, std::invalid_argument
/// for an invalid focus or parameters). The time to build the model counts as projection time.
inline CalibrationResult calibrate_sigma_map(const Image& depth, double focus_h, const SceneParams& params = {}, const CalibrationOptions& o = {}) {
    validate(o);
    const auto t0 = std::chrono::steady_clock::now();
    const ForwardModel model = forward_model_from_depth(depth, focus_h, params);
    const double t_model = detail::seconds_since(t0);
    CalibrationResult res = calibrate_sigma_map(model, o);
    res.times.project += t_model;
    res.times.total = detail::seconds_since(t0);
    return res;
}

/// RMS of (estimate − truth) over the pixels where mask_lo ≤ truth ≤ mask_hi (all pixels by
/// default); NaN when no pixel qualifies. For reporting a simulated calibration's accuracy.
inline double sigma_map_rms_error(const Image& estimate, const Image& truth, double mask_lo = -1e300, double mask_hi = 1e300) {
    require_same_size(estimate, truth, "sigma_map_rms_error");
    double s = 0.0;
    std::size_t m = 0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        const double t = truth[i];
        if (t < mask_lo || t > mask_hi) continue;
        const double d = static_cast<double>(estimate[i]) - t;
        s += d * d;
        ++m;
    }
    return m ? std::sqrt(s / static_cast<double>(m)) : std::nan("");
}

PRODEB_END_NAMESPACE
