// SPDX-License-Identifier: MIT
// prodeb baseline — the classical methods (docs/design.md §4, §7): P from the target T and a known scene.
#include "colour_args.hpp"
#include "command.hpp"
#include "intensity_check.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace cmd_baseline {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

const std::string usage =
    std::string("usage: prodeb baseline none|closed-form|zhang-nayar|upper-limit|wiener --target T\n"
                "                       (--depth D [--focus H] [--blur-gain G] [--atten-gain L] | --sigma-map S --atten-map A)\n"
                "                       [--target-scale S] [--iters N] [--tol X] [--tile 64] [--wiener-k 0.01]\n"
                "                       [--threads N] [--colour MODE] [--colour-mixing M] [--channel-blur R,G,B] --out P\n\n"
                "Computes the projector image P in [0,1] whose projection F(P) comes closest to T' = S*T (T scaled\n"
                "into the achievable range, default S = 1/1.15^2) with the scene's forward model F known:\n"
                "  none          P = T' (no compensation: the reference)\n"
                "  closed-form   edge intensification P = clip(T'^2 / (A T') / a)\n"
                "  zhang-nayar   projected steepest descent on |F P - T'|^2 from P = T' (Zhang & Nayar), N iterations\n"
                "  upper-limit   the same problem solved to convergence (FISTA with restart): the least-squares ceiling\n"
                "  wiener        tiled Wiener deconvolution of T'/a with the OTF of each tile's centre sigma\n\n"
                "In colour (docs/design.md §8) the method runs on each channel of M^-1 T with sigma_k = s_k*sigma\n"
                "(per-channel), or once on Y with the target's chroma kept (luma); grey compensates the luma.\n\n"
                "  --target T        the unscaled target (any readable image)\n") +
    prodeb_cli::target_scale_help(20) +
    "  --out P           .png (8-bit), .pgm (16-bit grey), .ppm (16-bit colour) or .pfm (float32), atomically\n"
    "  --iters N         zhang-nayar: iterations (default 10); upper-limit: iteration cap (default 2000)\n"
    "  --tol X           zhang-nayar: stop early when the relative change or gradient norm is below X\n"
    "                    (default 0: run all N); upper-limit: relative change to stop at (default 1e-7)\n"
    "  --tile T          wiener: tile side, even, in [4, 4096] (default 64; tiles overlap by half)\n"
    "  --wiener-k K      wiener: noise-to-signal constant K >= 0 (default 0.01)\n" +
    prodeb_cli::threads_option_help(20) + prodeb_cli::colour_options_help(20) +
    "\n"
    "Prints one line to stdout: the method, iterations, ||F P - T'||^2 and the PSNR of F(P) against T'\n"
    "(in colour: summed, and pooled, over the channels compensated, in the projector's colours).\n"
    "When T' asks for more light than the projector has at some pixel (T' > a), the target is\n"
    "unattainable there: P is still written, and a warning on stderr says how much of it is affected.\n";

std::string percent(double fraction) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g%%", 100.0 * fraction);
    return buf;
}

int run_baseline_command(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv,
                                prodeb_cli::with_colour_options(prodeb_cli::with_threads_option(prodeb_cli::with_target_scale_option(
                                    prodeb_cli::with_scene_options({"target", "out", "iters", "tol", "tile", "wiener-k"})))),
                                {}, 1);
    if (args.positional().empty()) throw prodeb_cli::UsageError("missing the method: one of " + baseline_names(", "));
    const std::optional<Baseline> method = find_baseline(args.positional()[0]);
    if (!method) throw prodeb_cli::UsageError("unknown method '" + args.positional()[0] + "' (expected one of " + baseline_names(", ") + ")");
    const std::string name = baseline_name(*method);
    const std::string target_path = args.required("target"), out_path = args.required("out");
    prodeb_cli::require_picture_extension(out_path, "out");
    const bool iterative = *method == Baseline::zhang_nayar || *method == Baseline::upper_limit;
    for (const char* opt : {"iters", "tol"})
        if (args.has(opt) && !iterative)
            throw prodeb_cli::UsageError(std::string("option --") + opt + " goes with zhang-nayar or upper-limit, not " + name);
    for (const char* opt : {"tile", "wiener-k"})
        if (args.has(opt) && *method != Baseline::wiener) throw prodeb_cli::UsageError(std::string("option --") + opt + " goes with wiener, not " + name);

    BaselineOptions opt;
    const int iters = static_cast<int>(args.integer("iters", *method == Baseline::upper_limit ? opt.upper_limit.max_iterations : opt.zhang_nayar.iterations, 0,
                                                    1000000000));
    const double tol = args.number("tol", *method == Baseline::upper_limit ? opt.upper_limit.tolerance : opt.zhang_nayar.tolerance, 0.0, 1e300);
    opt.zhang_nayar.iterations = iters;
    opt.zhang_nayar.tolerance = tol;
    opt.upper_limit.max_iterations = iters;
    opt.upper_limit.tolerance = tol;
    opt.wiener.tile = static_cast<std::size_t>(args.integer("tile", static_cast<long long>(opt.wiener.tile), 4, static_cast<long long>(wiener_max_tile)));
    if (opt.wiener.tile % 2 != 0) throw prodeb_cli::UsageError("option --tile: '" + *args.get("tile") + "' must be even");
    opt.wiener.K = args.number("wiener-k", opt.wiener.K, 0.0, 1e300);
    const double scale = prodeb_cli::parse_target_scale(args);
    const std::size_t threads = prodeb_cli::parse_threads_option(args);
    const prodeb_cli::SceneOptions scene_opts = prodeb_cli::parse_scene_options(args);
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);

    // Usage is valid; from here on errors are runtime errors (exit 1).
    set_num_threads(threads);
    const ImagePlanes target = read_image_planes(target_path, prodeb_cli::resource_limits().read);
    prodeb_cli::check_intensities(target, prodeb_cli::IntensityKind::picture, "the target '" + target_path + "'");
    const ColourMode mode = colour_choice.resolve(target.colour);
    const bool colour = mode != ColourMode::grey;
    prodeb_cli::check_picture_extension(out_path, colour, "out");
    const prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(scene_opts, target.rgb[0].extent(), "target '" + target_path + "'");
    ChannelForwardModels models(maps.sigma, maps.attenuation);

    // One run per plane compensated (three per-channel, one in luma or grey mode), summed up.
    double ms = 0.0, objective = 0.0;
    std::size_t pixels = 0;
    std::string iterations, stops;
    BoundReport bounds;
    auto method_of_plane = [&](const Image& t, const Image*, double blur_scale) {
        const ForwardModel& model = models.at(blur_scale);
        const Image scaled = scaled_target(t, scale);
        const auto t0 = std::chrono::steady_clock::now();
        BaselineResult r = run_baseline(*method, scaled, model, opt);
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        objective += r.objective;
        pixels += r.projector.size();
        iterations += (iterations.empty() ? "" : "/") + std::to_string(r.iterations);
        stops += (stops.empty() ? "" : "/") + std::string(to_string(r.stop));
        const BoundReport& b = r.bounds;
        if (!b.attainable && (bounds.attainable || b.unattainable_fraction > bounds.unattainable_fraction)) bounds = b;  // the worst plane
        return std::move(r.projector);
    };
    const ColourResult result = compensate_colour(mode, target.rgb, nullptr, colour_choice.setup, scale, method_of_plane);
    prodeb_cli::write_picture(out_path, result.projector, colour);

    const double mse = objective / static_cast<double>(pixels);
    const bool one = iterations.find('/') == std::string::npos;
    char line[640];
    std::snprintf(line, sizeof line,
                  "prodeb baseline %s: wrote '%s' (%s, %s); %s iteration%s (%s); |F P - T'|^2 = %.6g, PSNR(F P, T') = %.2f dB; %.1f ms on %zu thread%s; %s\n",
                  name.c_str(), out_path.c_str(), to_string(target.rgb[0].extent()).c_str(), std::string(to_string(mode)).c_str(), iterations.c_str(),
                  one && iterations == "1" ? "" : "s", stops.c_str(), objective, mse > 0.0 ? 10.0 * std::log10(1.0 / mse) : INFINITY, ms,
                  num_threads(), num_threads() == 1 ? "" : "s", maps.description.c_str());
    std::fputs(line, stdout);
    for (const std::string& n : prodeb_cli::colour_result_notes(result.clamped, result.out_of_gamut))
        std::fprintf(stderr, "prodeb baseline %s: note: %s\n", name.c_str(), n.c_str());
    const BoundReport& b = bounds;
    if (!b.attainable) {
        std::fprintf(stderr,
                     "prodeb baseline %s: warning: the scaled target is unattainable on %s of the pixels%s: there T' = %g*T is brighter than "
                     "full projector power gives (T' > a; max T'/a = %.4g). P is at full power on %s of the pixels and clipped on %s; "
                     "lower --target-scale to fit the scene.\n",
                     name.c_str(), percent(b.unattainable_fraction).c_str(), colour ? " (of the worst channel)" : "", scale, b.max_target_ratio,
                     percent(b.at_one_fraction).c_str(), percent(b.clipped_fraction).c_str());
    }
    return 0;
}

const prodeb_cli::Registrar reg({"baseline", "classical compensation (Zhang-Nayar, upper limit, Wiener, closed form, none)",
                                 usage + "\n" + prodeb_cli::scene_options_help() +
                                     "\nExit codes: 0 success (also for an unattainable target, with the warning), 1 runtime error\n"
                                     "(unreadable file, size mismatch, invalid map values), 2 usage error.\n",
                                 run_baseline_command});
}  // namespace cmd_baseline
