// prodeb compensate — ProDebNet: P from the target T and the observed projection R = F(T) + n.
#include "command.hpp"
#include "prodebnet_models.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <iostream>

namespace cmd_compensate {  // named, not anonymous: the tool is built as a unity build

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(
        argv, prodeb_cli::with_target_scale_option(prodeb_cli::with_scene_options(prodeb_cli::with_threads_option({"target", "observed", "model", "out", "refine"}))),
        {});
    const std::string target_path = args.required("target"), observed_path = args.required("observed"), out = args.required("out");
    prodeb_cli::apply_threads_option(args);
    // Network + refinement: the scene (σ-map) is needed exactly when --refine is given.
    const int refine = static_cast<int>(args.integer("refine", 0, 1, 100000000));
    std::optional<prodeb_cli::SceneOptions> scene;
    double target_scale = prodeb::SceneParams{}.target_scale;
    if (args.has("refine")) {
        scene = prodeb_cli::parse_scene_options(args);
        target_scale = prodeb_cli::parse_target_scale(args);
    } else {
        for (const std::string& n : prodeb_cli::with_target_scale_option(prodeb_cli::scene_option_names()))
            if (args.has(n)) throw prodeb_cli::UsageError("option --" + n + " goes with --refine N (the network alone needs no scene)");
    }
    const prodeb::prodebnet::Model model = prodeb_cli::load_model(prodeb_cli::model_bytes_from(args.get("model")));
    const prodeb::Image target = prodeb::read_image(target_path);
    const prodeb::Image observed = prodeb::read_image(observed_path);
    if (target.extent() != observed.extent())
        throw std::runtime_error("target " + target_path + " is " + prodeb::to_string(target.extent()) + " but observed " + observed_path +
                                 " is " + prodeb::to_string(observed.extent()));
    const auto t0 = std::chrono::steady_clock::now();
    prodeb::Image p = model.compensate(target, observed);
    const auto t1 = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    std::string refined;
    if (scene) {
        const prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(*scene, target.extent(), "target '" + target_path + "'");
        const prodeb::ForwardModel F = maps.forward_model();
        const prodeb::Image ts = prodeb::scaled_target(target, target_scale);
        const auto t2 = std::chrono::steady_clock::now();
        prodeb::ZhangNayarOptions zo;
        zo.iterations = refine;
        zo.start = &p;
        const prodeb::BaselineResult r = prodeb::zhang_nayar(ts, F, zo);
        const double zms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t2).count();
        char buf[200];
        std::snprintf(buf, sizeof buf, " + %d Zhang-Nayar iterations in %.3g ms (||F P - T'||^2 %.4g -> %.4g)", r.iterations, zms,
                      r.objective_history.front(), r.objective);
        refined = buf;
        p = r.projector;
    }
    prodeb::write_image(out, p);
    std::cerr << "prodeb compensate: " << prodeb::to_string(p.extent()) << " in " << ms << " ms" << refined << " -> " << out << "\n";
    return 0;
}

const prodeb_cli::Registrar reg({"compensate", "ProDebNet: compute P from the target and its observed projection",
                                 std::string("usage: prodeb compensate --target T --observed R [--model FILE] [--threads N] --out P\n"
                                             "                         [--refine N (--depth D [--focus H] ... | --sigma-map S --atten-map A)]\n\n"
                                             "T is the target, R = F(T) + n the captured projection of the unscaled target (any size >= 4x4,\n"
                                             "same size as T). Writes the compensation image P. What a viewer then sees is\n"
                                             "`prodeb project --image P ...`.\n\n"
                                             "  --target T     the unscaled target (any readable image; colour becomes luma)\n"
                                             "  --observed R   the camera's capture of T projected on the scene, same size as T\n"
                                             "  --model FILE   a ProDebNet model file (default: the built-in model, when this build has one)\n"
                                             "  --out P        by extension: .png (8-bit), .pgm (16-bit) or .pfm (float32)\n"
                                             "  --refine N     network + refinement: N >= 1 Zhang-Nayar iterations warm-started from the\n"
                                             "                 network's P, against T' = S*T with the scene's F (needs the scene options\n"
                                             "                 below; without --refine they are refused)\n") +
                                     prodeb_cli::threads_option_help(17) + prodeb_cli::target_scale_help(17) + "\n" + prodeb_cli::scene_options_help(),
                                 run});
}  // namespace cmd_compensate
