// SPDX-License-Identifier: MIT
// prodeb compensate — ProDebNet: P from the target T and the observed projection R = F(T) + n.
#include "colour_args.hpp"
#include "command.hpp"
#include "intensity_check.hpp"
#include "projection_score.hpp"
#include "prodebnet_models.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

namespace cmd_compensate {  // named, not anonymous: the tool is built as a unity build

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(argv,
                          prodeb_cli::with_colour_options(prodeb_cli::with_target_scale_option(
                              prodeb_cli::with_scene_options(prodeb_cli::with_precision_option(
                              prodeb_cli::with_threads_option({"target", "observed", "model", "out", "refine"}))))),
                          {"report"});
    const std::string target_path = args.required("target"), observed_path = args.required("observed"), out = args.required("out");
    prodeb_cli::require_picture_extension(out, "out");
    prodeb_cli::apply_threads_option(args);
    const prodeb::nn::PrecisionRequest precision_request = prodeb_cli::parse_precision_option(args);
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);
    // The scene (σ-map) is needed exactly when --refine (network + refinement) or --report (the
    // simulated projection's scores) is given.
    const bool report = args.flag("report");
    const bool needs_scene = args.has("refine") || report;
    if (args.has("channel-blur") && !needs_scene)
        throw prodeb_cli::UsageError("option --channel-blur goes with --refine N or --report (the network alone does not use the blur)");
    const int refine = static_cast<int>(args.integer("refine", 0, 1, 100000000));
    std::optional<prodeb_cli::SceneOptions> scene;
    double target_scale = prodeb::SceneParams{}.target_scale;
    if (needs_scene) {
        scene = prodeb_cli::parse_scene_options(args);
        target_scale = prodeb_cli::parse_target_scale(args);
    } else {
        for (const std::string& n : prodeb_cli::with_target_scale_option(prodeb_cli::scene_option_names()))
            if (args.has(n)) throw prodeb_cli::UsageError("option --" + n + " goes with --refine N or --report (the network alone needs no scene)");
    }
    const prodeb::nn::Precision precision = prodeb::nn::resolve(precision_request);
    const prodeb::prodebnet::Model model = prodeb_cli::load_model(prodeb_cli::model_bytes_from(args.get("model")));
    const prodeb::ImagePlanes target = prodeb::read_image_planes(target_path, prodeb_cli::resource_limits().read);
    const prodeb::ImagePlanes observed = prodeb::read_image_planes(observed_path, prodeb_cli::resource_limits().read);
    prodeb_cli::check_intensities(target, prodeb_cli::IntensityKind::picture, "the target '" + target_path + "'");
    prodeb_cli::check_intensities(observed, prodeb_cli::IntensityKind::capture, "the observation '" + observed_path + "'");
    const prodeb::Extent extent = target.rgb[0].extent();
    if (extent != observed.rgb[0].extent())
        throw std::runtime_error("target " + target_path + " is " + prodeb::to_string(extent) + " but observed " + observed_path + " is " +
                                 prodeb::to_string(observed.rgb[0].extent()));
    const prodeb::ColourMode mode = colour_choice.resolve(target.colour || observed.colour);
    if (mode != prodeb::ColourMode::grey && target.colour != observed.colour)
        throw std::runtime_error(std::string(target.colour ? "the target is colour but the observation is grey" : "the observation is colour but the target is grey") +
                                 ": colour compensation needs both in colour (or pass --colour grey)");
    const bool colour = mode != prodeb::ColourMode::grey;
    prodeb_cli::check_picture_extension(out, colour, "out");
    std::string models_description;
    std::optional<prodeb::ChannelForwardModels> models;  // the scene's F per channel blur scale (with --refine or --report)
    if (scene) {
        prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(*scene, extent, "target '" + target_path + "'");
        models_description = maps.description;
        models.emplace(std::move(maps.sigma), std::move(maps.attenuation));
    }

    // One grey pass per plane (three per-channel, one in luma or grey mode); the network's feature
    // maps are allocated once and reused by every pass.
    prodeb::prodebnet::Model::Context ctx;
    double ms = 0.0, zms = 0.0, objective_before = 0.0, objective_after = 0.0;
    int iterations = 0;
    auto method = [&](const prodeb::Image& t, const prodeb::Image* r, double blur_scale) {
        const auto t0 = std::chrono::steady_clock::now();
        prodeb::Image p = model.compensate(t, *r, ctx, precision);
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (refine > 0) {
            const prodeb::ForwardModel& F = models->at(blur_scale);
            const prodeb::Image ts = prodeb::scaled_target(t, target_scale);
            const auto t2 = std::chrono::steady_clock::now();
            prodeb::ZhangNayarOptions zo;
            zo.iterations = refine;
            zo.start = &p;
            const prodeb::BaselineResult z = prodeb::zhang_nayar(ts, F, zo);
            zms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t2).count();
            objective_before += z.objective_history.front();
            objective_after += z.objective;
            iterations = z.iterations;
            p = z.projector;
        }
        return p;
    };
    const prodeb::ColourResult result = prodeb::compensate_colour(mode, target.rgb, &observed.rgb, colour_choice.setup, target_scale, method);
    std::string refined;
    if (refine > 0) {
        char buf[200];
        std::snprintf(buf, sizeof buf, " + %d Zhang-Nayar iterations in %.3g ms (||F P - T'||^2 %.4g -> %.4g)", iterations, zms, objective_before,
                      objective_after);
        refined = buf;
    }
    prodeb_cli::write_picture(out, result.projector, colour);
    std::cerr << "prodeb compensate: " << prodeb::to_string(extent) << " " << prodeb::to_string(mode) << " " << prodeb::nn::to_string(precision) << " in " << ms << " ms" << refined;
    std::cerr << " -> " << out << "\n";
    for (const std::string& n : prodeb_cli::colour_result_notes(result.clamped, result.out_of_gamut)) std::cerr << "prodeb compensate: note: " << n << "\n";
    if (report) {  // the lines of `prodeb score --projector P`
        const prodeb::RgbImage ts = prodeb_cli::scored_target(target.rgb, colour, target_scale);
        const prodeb::RgbImage seen = prodeb_cli::simulated_projection(result.projector, *models, colour_choice.setup, colour);
        const prodeb::RgbImage uncompensated = prodeb_cli::simulated_projection(ts, *models, colour_choice.setup, colour);
        std::printf("prodeb compensate: report against T' = %.4g*T (%s)\n", target_scale, models_description.c_str());
        std::printf("  F(P) of '%s' (simulated): %s\n", out.c_str(), prodeb_cli::score_text(prodeb_cli::score_projection(seen, ts, colour)).c_str());
        std::printf("  uncompensated F(T'): %s\n", prodeb_cli::score_text(prodeb_cli::score_projection(uncompensated, ts, colour)).c_str());
    }
    return 0;
}

const prodeb_cli::Registrar reg({"compensate", "ProDebNet: compute P from the target and its observed projection",
                                 std::string("usage: prodeb compensate --target T --observed R [--model FILE] [--threads N] --out P\n"
                                             "                         [--precision fp32|int8|auto] [--colour MODE] [--colour-mixing M] [--channel-blur R,G,B]\n"
                                             "                         [--refine N] [--report] [--depth D [--focus H] ... | --sigma-map S --atten-map A]\n\n"
                                             "T is the target, R = F(T) + n the captured projection of the unscaled target (any size >= 4x4,\n"
                                             "same size as T). Writes the compensation image P. What a viewer then sees is\n"
                                             "`prodeb project --image P ...`; how close that comes to T': --report, or `prodeb score`.\n"
                                             "Colour (docs/design.md §8): per-channel runs the network on each channel of M^-1 T and M^-1 R\n"
                                             "(M: --colour-mixing); luma runs it once on Y and keeps the target's chroma (scaled by S); grey\n"
                                             "compensates the luma (a grey P).\n\n"
                                             "  --target T     the unscaled target (any readable image)\n"
                                             "  --observed R   the camera's capture of T projected on the scene, same size as T\n"
                                             "  --model FILE   a ProDebNet model file (default: the built-in model, when this build has one)\n"
                                             "  --out P        by extension: .png (8-bit), .pgm (16-bit grey), .ppm (16-bit colour) or .pfm\n"
                                             "  --refine N     network + refinement: N >= 1 Zhang-Nayar iterations warm-started from the\n"
                                             "                 network's P, against T' = S*T with the scene's F (needs the scene options\n"
                                             "                 below; without --refine or --report they are refused)\n"
                                             "  --report       also print to stdout the PSNR, SSIM (dE00 in colour) of the simulated projection\n"
                                             "                 F(P) against T' = S*T, and of the uncompensated F(T'), as `prodeb score` does\n"
                                             "                 (needs the scene options below)\n") +
                                     prodeb_cli::threads_option_help(17) + prodeb_cli::precision_option_help(17) + prodeb_cli::colour_options_help(17) +
                                     "                 (--channel-blur matters with --refine: it scales each channel's sigma)\n" +
                                     prodeb_cli::target_scale_help(17) + "\n" + prodeb_cli::scene_options_help() +
                                     "\nExit codes: 0 success, 1 runtime error (unreadable file or model, size or colour mismatch,\n"
                                     "values far outside [0,1]), 2 usage error.\n",
                                 run});
}  // namespace cmd_compensate
