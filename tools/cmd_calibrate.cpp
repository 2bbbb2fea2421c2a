// SPDX-License-Identifier: MIT
// prodeb calibrate — the classical methods' calibration step, simulated (docs/design.md §4 last bullet, §7):
// dot pattern → captured through F (+ noise) → fitted dots → σ-map.
#include "command.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmd_calibrate {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

const std::string usage =
    std::string("usage: prodeb calibrate (--depth D [--focus H] [--blur-gain G] [--atten-gain L] | --sigma-map S --atten-map A)\n"
    "                        [--noise S] [--seed N] [--dot-size N] [--spacing N] [--grid N] [--target-scale S]\n"
    "                        [--allow-partial [--min-usable F]] [--atten-out A.pfm] [--threads N] --out S.pfm\n\n"
    "Simulates the calibration capture of the classical methods and recovers the sigma map from it: a\n"
    "grid of small square dots is projected through the scene's forward model F (docs/design.md §3) with\n"
    "camera noise N(0, S^2), each dot's blur sigma is fitted (least squares against the forward model's\n"
    "own sampled Gaussian, background subtracted, neighbouring dots' tails removed), and the dots are\n"
    "interpolated to every pixel (bilinear between dots, linear beyond the outer ones).\n\n"
    "  --out S.pfm        the recovered sigma map in px (.pfm, float32), written atomically\n"
    "  --atten-out A.pfm  also write the attenuation map a = 1/Ri^2 recovered from the dots' brightness\n"
    "  --noise S          camera noise sigma >= 0 (default 0: none)\n"
    "  --seed N           noise seed, an integer >= 0 (default 0; needs --noise)\n"
    "  --dot-size N       side of a dot in px (default 3)\n"
    "  --spacing N        dot spacing in px for both axes (default 0: image size / grid per axis,\n"
    "                     so that the grid covers the image with a margin of about half a spacing)\n"
    "  --grid N           dots per row and column (default 17, the paper's 17x17 pattern)\n"
    "  --allow-partial    fill unusable dots (missing, merged, at the border, displaced, poorly fitted)\n"
    "                     from their neighbours instead of failing\n"
    "  --min-usable F     with --allow-partial: the smallest usable fraction of the dots (default 0.5)\n") +
    prodeb_cli::target_scale_help(21) +
    "                     accepted (and checked) like every command that builds F (docs/design.md §7);\n"
    "                     the calibration does not depend on it\n" +
    prodeb_cli::threads_option_help(21) +
    "\n"
    "Prints a summary to stdout: the dots used and why others were not, the time of each stage, and the\n"
    "error against the true sigma map (known here because the capture is simulated).\n"
    "A dot is merged when its blur is too large for the spacing (sqrt(sigma^2 + (size^2-1)/12) > spacing/4):\n"
    "use a larger --spacing (or a smaller --grid) for strongly blurred scenes.\n";

int run_calibrate(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv,
                                prodeb_cli::with_threads_option(prodeb_cli::with_target_scale_option(prodeb_cli::with_scene_options(
                                    {"out", "atten-out", "noise", "seed", "dot-size", "spacing", "grid", "min-usable"}))),
                                {"allow-partial"});
    (void)prodeb_cli::parse_target_scale(args);  // validated only: the calibration does not scale any target
    const std::string out_path = args.required("out");
    prodeb_cli::require_extension(out_path, ".pfm", "out", "the sigma map is written as .pfm (sigma is in pixels, not in [0,1])");
    const std::string atten_path = args.get("atten-out").value_or("");
    if (args.has("atten-out")) prodeb_cli::require_extension(atten_path, ".pfm", "atten-out", "the attenuation map is written as .pfm");
    CalibrationOptions o;
    o.noise_sigma = args.number("noise", 0.0, 0.0, 1e6);
    if (args.has("seed") && !args.has("noise")) throw prodeb_cli::UsageError("option --seed goes with --noise");
    o.seed = static_cast<std::uint64_t>(args.integer("seed", 0, 0, LLONG_MAX));
    o.pattern.dot_size = static_cast<int>(args.integer("dot-size", o.pattern.dot_size, 1, 4096));
    o.pattern.spacing = static_cast<int>(args.integer("spacing", 0, 0, 1 << 20));
    o.pattern.grid = static_cast<int>(args.integer("grid", o.pattern.grid, 2, 4096));
    o.allow_partial = args.flag("allow-partial");
    if (args.has("min-usable") && !o.allow_partial) throw prodeb_cli::UsageError("option --min-usable goes with --allow-partial");
    o.min_usable_fraction = args.number("min-usable", o.min_usable_fraction, 0.0, 1.0);
    const std::size_t threads = prodeb_cli::parse_threads_option(args);
    try {
        validate(o.pattern);
    } catch (const std::invalid_argument& e) {
        throw prodeb_cli::UsageError(prodeb_cli::bare(e));
    }
    const prodeb_cli::SceneOptions scene_opts = prodeb_cli::parse_scene_options(args);

    // Usage is valid; from here on errors are runtime errors (exit 1), also a pattern that does not
    // fit this image (known only once the image is read; the message names the options).
    set_num_threads(threads);
    const bool from_depth = scene_opts.source == prodeb_cli::SceneOptions::Source::depth;
    const std::string primary = from_depth ? scene_opts.depth_path : scene_opts.sigma_path;
    const Extent extent = (from_depth ? load_depth_map(primary, prodeb_cli::resource_limits().read, ColourDepth::refuse) : read_image(primary, prodeb_cli::resource_limits().read)).extent();
    const prodeb_cli::SceneMaps maps =
        prodeb_cli::load_scene_maps(scene_opts, extent, std::string(from_depth ? "depth map" : "sigma map") + " '" + primary + "'");
    DotPattern pattern;
    try {
        pattern = make_dot_pattern(extent, o.pattern);
    } catch (const std::invalid_argument& e) {
        throw std::runtime_error(prodeb_cli::bare(e) + " (image '" + primary + "' is " + to_string(extent) +
                                 "; --dot-size, --spacing and --grid set the pattern)");
    }
    const ForwardModel model = maps.forward_model();
    const CalibrationResult r = calibrate_sigma_map(model, o);
    write_image(out_path, r.sigma_map);
    if (!atten_path.empty()) write_image(atten_path, r.attenuation_map);

    const DotCounts& c = r.counts;
    std::printf("prodeb calibrate: wrote '%s' (%s)%s%s%s\n", out_path.c_str(), to_string(extent).c_str(), atten_path.empty() ? "" : " and '",
                atten_path.c_str(), atten_path.empty() ? "" : "'");
    std::printf("  pattern: %dx%d dots of %d px at spacing %zux%zu px; camera noise %g%s\n", pattern.grid, pattern.grid, pattern.dot_size,
                pattern.spacing_x, pattern.spacing_y, o.noise_sigma,
                o.noise_sigma > 0.0 ? (" (seed " + std::to_string(o.seed) + ")").c_str() : "");
    std::printf("  dots: %zu used, %zu missing, %zu merged, %zu border, %zu displaced, %zu poor fit (of %zu)%s\n", c.ok, c.missing, c.merged, c.border,
                c.displaced, c.poor_fit, c.total, c.ok < c.total ? "; the unusable ones were filled from their neighbours" : "");
    // The median standard error over the used dots whose error is determined (finite: a dot whose
    // residual has no curvature in sigma has an infinite one, counted separately).
    std::vector<double> se;
    std::size_t se_undetermined = 0;
    for (const DotFit& d : r.dots)
        if (d.usable()) {
            if (std::isfinite(d.sigma_stderr)) se.push_back(d.sigma_stderr);
            else ++se_undetermined;
        }
    const double se_median = !se.empty() ? median(se) : se_undetermined > 0 ? INFINITY : 0.0;
    const std::string se_note = se_undetermined > 0 && !se.empty() ? " (" + std::to_string(se_undetermined) + " dots with an undetermined error left out)" : "";
    const auto [lo, hi] = std::minmax_element(r.sigma_map.data(), r.sigma_map.data() + r.sigma_map.size());
    std::printf("  recovered sigma %.4g..%.4g px; noise estimate %.4g; median sigma standard error %.3g px%s%s\n", static_cast<double>(*lo),
                static_cast<double>(*hi), r.noise_estimate, se_median, se_note.c_str(),
                r.sigma_clamped ? (", " + std::to_string(r.sigma_clamped) + " extrapolated pixels clamped to sigma 0").c_str() : "");
    double max_err = 0.0;
    for (std::size_t i = 0; i < r.sigma_map.size(); ++i) max_err = std::max(max_err, std::fabs(static_cast<double>(r.sigma_map[i]) - maps.sigma[i]));
    const double rms = sigma_map_rms_error(r.sigma_map, maps.sigma), rms_band = sigma_map_rms_error(r.sigma_map, maps.sigma, 0.3, 3.0);
    char band[64] = "";
    if (std::isfinite(rms_band)) std::snprintf(band, sizeof band, " (%.4g px where sigma is in [0.3, 3])", rms_band);
    std::printf("  vs the true sigma map: RMS %.4g px%s, max |error| %.4g px; attenuation RMS %.4g\n", rms, band, max_err,
                sigma_map_rms_error(r.attenuation_map, maps.attenuation));
    const CalibrationTimes& t = r.times;
    std::printf("  time: %.1f ms (render %.2f, project %.1f, fit %.1f, interpolate %.1f) on %zu thread%s\n", 1e3 * t.total, 1e3 * t.render,
                1e3 * t.project, 1e3 * t.fit, 1e3 * t.interpolate, num_threads(), num_threads() == 1 ? "" : "s");
    std::printf("  scene: %s\n", maps.description.c_str());
    if (c.ok < c.total)
        std::fprintf(stderr, "prodeb calibrate: warning: %s; they were filled from the usable dots around them\n",
                     detail::unusable_message(c, pattern, o.fit).c_str());
    return 0;
}

const prodeb_cli::Registrar reg({"calibrate", "simulate the dot-pattern calibration: projected dots -> captured -> sigma map",
                                 usage + "\n" + prodeb_cli::scene_options_help() +
                                     "\nExit codes: 0 success, 1 runtime error (unreadable file, a pattern that does not fit the\n"
                                     "image, too many unusable dots: the message says how many and why, and that --allow-partial\n"
                                     "fills them), 2 usage error.\n",
                                 run_calibrate, false, {{"allow_partial", "allow-partial"}, {"min_usable_fraction", "min-usable"}}});
}  // namespace cmd_calibrate
