// SPDX-License-Identifier: MIT
// prodeb CLI — how good a projection is: PSNR and SSIM (and in colour the mean CIEDE2000) of what
// the viewer sees, F(P), against the scaled target T' = S·T, the metrics of docs/design.md §5 as
// `prodeb demo` and `prodeb eval` report them. Shared by score, compensate --report and demo.
#pragma once

#include <prodeb/colour/colour_compensation.hpp>
#include <prodeb/colour/colour_metrics.hpp>
#include <prodeb/colour/rgb_image.hpp>
#include <prodeb/colour/ycbcr.hpp>
#include <prodeb/report/markdown_table.hpp>
#include <prodeb/metrics/psnr.hpp>
#include <prodeb/metrics/ssim.hpp>

#include <cmath>
#include <string>

namespace prodeb_cli {

/// A projection's scores against T'. In grey only plane 0 counts and delta_e is unset (NaN); SSIM
/// is NaN for images smaller than its 11×11 window.
struct ProjectionScore {
    double psnr = NAN, ssim = NAN, delta_e = NAN;
};

/// The scores of `seen` against `ts` (T'), both as RGB planes: in colour PSNR over all channels,
/// SSIM the mean over them and the mean CIEDE2000; in grey PSNR and SSIM of plane 0.
inline ProjectionScore score_projection(const prodeb::RgbImage& seen, const prodeb::RgbImage& ts, bool colour) {
    ProjectionScore s;
    const bool ssim_fits = ts[0].height() >= prodeb::ssim_detail::min_size && ts[0].width() >= prodeb::ssim_detail::min_size;
    if (colour) {
        s.psnr = prodeb::psnr_rgb(seen, ts);
        if (ssim_fits) s.ssim = prodeb::ssim_rgb(seen, ts);
        s.delta_e = prodeb::delta_e_mean(seen, ts);
    } else {
        s.psnr = prodeb::psnr(seen[0], ts[0]);
        if (ssim_fits) s.ssim = prodeb::ssim(seen[0], ts[0]);
    }
    return s;
}

/// "PSNR 28.31 dB, SSIM 0.9123, dE00 2.31" (dE00 only in colour; SSIM "n/a" below 11×11).
inline std::string score_text(const ProjectionScore& s) {
    std::string t = "PSNR " + (std::isfinite(s.psnr) ? prodeb::report::fixed(s.psnr, 2) + " dB" : std::string("inf (identical)"));
    t += ", SSIM " + (std::isnan(s.ssim) ? std::string("n/a (the image is smaller than its 11x11 window)") : prodeb::report::fixed(s.ssim, 4));
    if (!std::isnan(s.delta_e)) t += ", dE00 " + prodeb::report::fixed(s.delta_e, 2);
    return t;
}

/// T' = S·T as the projections are scored against it: the target's planes in colour, its luma
/// (three equal planes) in grey.
inline prodeb::RgbImage scored_target(const prodeb::RgbImage& target, bool colour, double target_scale) {
    return prodeb::scaled_target(colour ? target : prodeb::grey_to_rgb(prodeb::luma_of(target)), target_scale);
}

/// What the viewer sees when the projector shows `p`: per channel through the scene's F (blur
/// scaled by the setup) and mixed by M in colour; F of plane 0 in grey.
inline prodeb::RgbImage simulated_projection(const prodeb::RgbImage& p, prodeb::ChannelForwardModels& models, const prodeb::ColourSetup& setup,
                                             bool colour) {
    if (!colour) return prodeb::grey_to_rgb(models.project(p[0], 1.0));
    return prodeb::project_colour(p, setup, [&](const prodeb::Image& plane, double s) { return models.project(plane, s); });
}

}  // namespace prodeb_cli
