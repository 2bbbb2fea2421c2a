// SPDX-License-Identifier: MIT
// prodeb score — how good a compensation is: PSNR, SSIM (and ΔE00 in colour) of a projection
// against T' = S·T, for a captured or simulated F(P) or for a P projected through the scene's F.
#include "colour_args.hpp"
#include "command.hpp"
#include "intensity_check.hpp"
#include "projection_score.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>

#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmd_score {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

const std::string usage =
    std::string("usage: prodeb score --target T (--projected FP | --projector P) [--target-scale S]\n"
                "                    [--depth D [--focus H] [--blur-gain G] [--atten-gain L] | --sigma-map S --atten-map A]\n"
                "                    [--colour MODE] [--colour-mixing M] [--channel-blur R,G,B]\n\n"
                "Scores a compensation: PSNR and SSIM (in colour also the mean CIEDE2000 colour difference, dE00)\n"
                "of what the viewer sees, F(P), against the scaled target T' = S*T it should look like (the metrics\n"
                "of `prodeb demo` and `prodeb eval`, docs/design.md §5). In colour PSNR is over all channels and SSIM\n"
                "the mean over them; SSIM needs images of at least 11x11.\n\n"
                "  --target T       the unscaled target (any readable image)\n"
                "  --projected FP   the projection F(P) as seen: a camera capture, or `prodeb project --image P`'s\n"
                "                   output (.pfm keeps values above 1); same size as T\n"
                "  --projector P    the compensation image P instead: F(P) is simulated with the scene's forward\n"
                "                   model (needs the scene options below)\n"
                "  with the scene, the uncompensated projection F(T') is scored too, for reference\n") +
    prodeb_cli::target_scale_help(19) + prodeb_cli::colour_options_help(19) +
    "                   (--colour-mixing and --channel-blur matter when F is simulated)\n"
    "\nPrints to stdout one line per projection scored: `<what>: PSNR <dB> dB, SSIM <s>[, dE00 <d>]`.\n";

int run_score(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv,
                                prodeb_cli::with_colour_options(
                                    prodeb_cli::with_target_scale_option(prodeb_cli::with_scene_options({"target", "projected", "projector"}))),
                                {});
    const std::string target_path = args.required("target");
    if (args.has("projected") == args.has("projector")) throw prodeb_cli::UsageError("give one of --projected FP and --projector P");
    const bool simulate = args.has("projector");
    const std::string input_path = simulate ? *args.get("projector") : *args.get("projected");
    const double target_scale = prodeb_cli::parse_target_scale(args);
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);
    std::optional<prodeb_cli::SceneOptions> scene;
    bool scene_given = false;
    for (const std::string& n : prodeb_cli::scene_option_names()) scene_given = scene_given || args.has(n);
    if (scene_given) scene = prodeb_cli::parse_scene_options(args);
    if (simulate && !scene) throw prodeb_cli::UsageError("--projector P needs the scene (--depth D, or --sigma-map S --atten-map A) to simulate F(P)");

    // Usage is valid; from here on errors are runtime errors (exit 1).
    const ImagePlanes target = read_image_planes(target_path, prodeb_cli::resource_limits().read);
    prodeb_cli::check_intensities(target, prodeb_cli::IntensityKind::picture, "the target '" + target_path + "'");
    const ImagePlanes input = read_image_planes(input_path, prodeb_cli::resource_limits().read);
    const std::string input_what = simulate ? "the projector image '" + input_path + "'" : "the projection '" + input_path + "'";
    prodeb_cli::check_intensities(input, simulate ? prodeb_cli::IntensityKind::picture : prodeb_cli::IntensityKind::capture, input_what);
    const Extent extent = target.rgb[0].extent();
    if (input.rgb[0].extent() != extent)
        throw std::runtime_error(input_what + " is " + to_string(input.rgb[0].extent()) + " but the target '" + target_path + "' is " + to_string(extent));
    const ColourMode mode = colour_choice.resolve(target.colour || input.colour);
    const bool colour = mode != ColourMode::grey;
    if (colour && target.colour != input.colour)
        throw std::runtime_error(std::string(target.colour ? "the target is colour but " : "the target is grey but ") + input_what + " is " +
                                 (input.colour ? "colour" : "grey") + ": a colour score needs both in colour (or pass --colour grey to score the luma)");
    std::optional<prodeb::ChannelForwardModels> models;
    std::string scene_description;
    if (scene) {
        prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(*scene, extent, "target '" + target_path + "'");
        scene_description = maps.description;
        models.emplace(std::move(maps.sigma), std::move(maps.attenuation));
    }

    const RgbImage ts = prodeb_cli::scored_target(target.rgb, colour, target_scale);
    const RgbImage seen = simulate ? prodeb_cli::simulated_projection(input.rgb, *models, colour_choice.setup, colour)
                                   : (colour ? input.rgb : grey_to_rgb(luma_of(input.rgb)));
    std::printf("prodeb score: %s %s, against T' = %.4g*T of '%s'%s%s\n", to_string(extent).c_str(), std::string(to_string(mode)).c_str(), target_scale,
                target_path.c_str(), scene ? "; scene: " : "", scene_description.c_str());
    std::printf("  %s: %s\n", simulate ? ("F(P) of '" + input_path + "' (simulated)").c_str() : ("F(P) '" + input_path + "'").c_str(),
                prodeb_cli::score_text(prodeb_cli::score_projection(seen, ts, colour)).c_str());
    if (models) {
        const RgbImage uncompensated = prodeb_cli::simulated_projection(ts, *models, colour_choice.setup, colour);
        std::printf("  uncompensated F(T'): %s\n", prodeb_cli::score_text(prodeb_cli::score_projection(uncompensated, ts, colour)).c_str());
    }
    return 0;
}

const prodeb_cli::Registrar reg({"score", "score a projection: PSNR, SSIM (dE00 in colour) of F(P) against T' = S*T",
                                 usage + "\n" + prodeb_cli::scene_options_help() +
                                     "\nExit codes: 0 success, 1 runtime error (unreadable file, size or colour mismatch, values far\n"
                                     "outside [0,1]), 2 usage error.\n",
                                 run_score});
}  // namespace cmd_score
