// SPDX-License-Identifier: MIT
// prodeb eval — the comparison harness (docs/design.md §4, §5, §7): every method on every scene,
// a markdown table on stdout, optionally a CSV and an SVG plot of quality against run time.
#include "blur_args.hpp"
#include "colour_args.hpp"
#include "command.hpp"
#include "prodebnet_models.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/report.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#if defined(PRODEB_WITH_MPI)
#include <prodeb/interop/mpi.hpp>
#endif

namespace cmd_eval {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;
namespace ev = prodeb::eval;

const std::string usage_text =
    std::string("usage: prodeb eval --images DIR (--depths DIR | --depths procedural | --procedural N) [--methods LIST]\n"
    "                   [--csv F] [--plot F.svg] [--crop 256] [--random-crop] [--max-images N] [--max-depths N]\n"
    "                   [--focus-values auto|median|LIST] [--procedural N] [--noise S] [--seed N]\n"
    "                   [--threads-list 1,2] [--precision-list fp32] [--repeats 3] [--models FILE[,FILE...]] [--no-calibration]\n"
    "                   [--target-scale S] [--blur-gain G] [--atten-gain L] [--blur F[,F...]]\n"
    "                   [--split all|training|validation] [--validation-every 10]\n"
    "                   [--colour MODES [--colour-mixing M] [--channel-blur R,G,B]]\n\n"
    "Compares the compensation methods on scenes = images x depth maps x focus values and prints a\n"
    "markdown table: for every method the mean PSNR and SSIM of F(P) against T' = S*T, without and\n"
    "with camera noise, and the median milliseconds per image of computing P on each thread count.\n\n"
    "scenes:\n"
    "  --images DIR         image files of DIR (sorted by name; colour becomes luma unless --colour),\n"
    "                       each cut to its\n"
    "                       centre CROPxCROP window (scaled up first if smaller)\n"
    "  --crop N             scene size (default 256, >= 16)\n"
    "  --random-crop        a window drawn from --seed per image instead of the centre\n"
    "  --max-images N       only the first N images (default: all)\n"
    "  --split S            all files (default), or the training / validation split of `prodeb train`:\n"
    "                       with --validation-every K (default 10, as train's) the files at positions\n"
    "                       K-1, 2K-1, ... of each folder sorted by name are the validation split\n"
    "  --depths DIR         depth maps of DIR (8/16-bit: value/maxval*255), each scaled (bilinear) so\n"
    "                       that its shorter side is CROP, then centre-cropped; 'procedural': none\n"
    "  --max-depths N       only the first N depth maps of DIR (default: all)\n"
    "  --procedural N       add N procedural depth maps of every shape (tilted plane, two planes,\n"
    "                       sphere cap, cylinder, smooth random field), drawn from --seed\n"
    "                       (default 1 with --depths procedural, else 0)\n"
    "  --focus-values V     per depth map: 'auto' (default) = its 25th, 50th (median) and 75th\n"
    "                       percentile; 'median'; or a list of focus values in [0,255] such as 64,128\n"
    "the forward model (the same rules as every command's):\n") +
    prodeb_cli::target_scale_help(23) + prodeb_cli::blur_gain_help(23) + prodeb_cli::atten_gain_help(23) +
    prodeb_cli::blur_options_help(23, prodeb_cli::BlurUse::list) +
    "  The blur family is the surface's true F: it makes ProDebNet's observation R and scores every\n"
    "  method; the classical methods are given the Gaussian sigma-map (what they would calibrate: every\n"
    "  family has the same per-axis second moment). With several families, the CSV has a row set per\n"
    "  family (column blur) and --plot F.svg writes one plot per family, F.<family>.svg.\n"
    "\n"
    "methods (--methods, comma-separated; default none,closed-form,zhang-nayar,wiener,upper-limit,prodebnet):\n"
    "  none                 P = T' (uncompensated)\n"
    "  closed-form          edge intensification\n"
    "  zhang-nayar[:N]      N iterations (default 10)\n"
    "  upper-limit[:N]      FISTA to convergence (relative change 1e-6), at most N iterations (default 300)\n"
    "  wiener[:K]           tiled Wiener pre-conditioning, tile 64, constant K (default 0.01)\n"
    "  prodebnet            one row per model: the built-in default model (when this build has one) and\n"
    "                       every --models FILE; without any model it is skipped with a note\n"
    "  prodebnet+zn[:N]     network + refinement: each model's P, then N Zhang-Nayar iterations warm-started\n"
    "                       from it (default 10; it needs the sigma-map, like the classical methods)\n"
    "  --models F1,F2,...   ProDebNet model files to evaluate besides the built-in one\n"
    "  The classical methods get the true sigma-map; the time to calibrate it from the 17x17 dot\n"
    "  pattern (fit + interpolation, median per scene) is its own column.\n"
    "  --no-calibration     skip the calibration timing\n\n"
    "measurement:\n"
    "  --noise S            camera noise sigma of the \"+noise\" columns (default 0.01): ProDebNet gets\n"
    "                       R = F(T) + n1 instead of F(T), and every method is scored on F(P) + n2\n"
    "  --seed N             seeds noise, procedural depth maps and random crops (default 0): all\n"
    "                       numbers except the times are reproducible\n"
    "  --threads-list L     thread counts to time P on (default 1,2)\n"
    "  --precision-list L   the networks' arithmetic, one row per entry: fp32, int8, auto (default fp32;\n"
    "                       int8 needs AVX-512 VNNI; the precision is in the row's name unless L is fp32,\n"
    "                       and each precision is a series of the plot, its points by width)\n"
    "  --repeats N          timed runs per scene and thread count (default 3; a run over 1 s is not repeated)\n\n"
    "output:\n"
    "  --csv F              the table and the plot's points as CSV (written atomically)\n"
    "  --plot F.svg         SVG with two panels, SSIM and PSNR against run time (log axis, on the first\n"
    "                       thread count): Zhang-Nayar after 1,2,3,5,10,20,50,100,200 iterations, Wiener\n"
    "                       for K = 1e-4 ... 1e-1, with prodebnet+zn listed Zhang-Nayar warm-started from\n"
    "                       each model's P (network + refinement, same iteration counts), ProDebNet by width, and single\n"
    "                       points for closed form, upper limit and none (the sweeps run only with --plot);\n"
    "                       with upper-limit listed, a note gives the iterations each Zhang-Nayar curve needs\n"
    "                       to come within 0.5 dB of the upper limit's PSNR\n\n"
    "colour (docs/design.md §8):\n"
    "  --colour MODES       grey (default: the tables above, on the images' luma), or a list of colour\n"
    "                       modes such as luma,per-channel: then every method runs in every mode on the\n"
    "                       colour images, scored in colour (PSNR over all channels, mean SSIM over the\n"
    "                       channels, mean CIEDE2000), with each mode's difference from the first and\n"
    "                       the time ratio. Gaussian blur, no noise, one thread count; not with --plot,\n"
    "                       --noise, --blur, --no-calibration or several --threads-list entries\n" +
    prodeb_cli::colour_setup_help(23) +
    "\nUnder mpirun (a build with -DPRODEB_WITH_MPI=ON): `mpirun -np N prodeb eval ...` shares the scenes\n"
    "among the N processes in contiguous runs; process 0 gathers their measurements and prints and writes\n"
    "what one process would (the quality numbers bit for bit). Each process times its own scenes on its\n"
    "own cores (give each its own machine or socket, and --threads-list what it has); the medians are over\n"
    "all timed runs of all scenes, as in one process. The colour evaluation runs on process 0 alone.\n"
    "Every process reads the images, depth maps and models itself.\n"
    "\nProgress goes to stderr.\n"
    "Exit codes: 0 success, 1 runtime error (unreadable folder or file, no image in a folder), 2 usage\n"
    "error (unknown method or option, bad value).\n";

std::vector<std::size_t> parse_threads(const std::string& text) {
    std::vector<std::size_t> out;
    for (const std::string& s : prodeb_cli::split_list(text, "threads-list")) {
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (end != s.c_str() + s.size() || v < 1 || v > 1024)
            throw prodeb_cli::UsageError("option --threads-list: '" + s + "' is not a thread count in [1, 1024]");
        out.push_back(static_cast<std::size_t>(v));
    }
    return out;
}

// An output's folder must exist before hours of evaluation, not after.
void check_output_folder(const std::string& path, const char* option) {
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    std::error_code ec;
    if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
        throw std::runtime_error("prodeb: the folder of --" + std::string(option) + " '" + path + "' does not exist");
}

// A loaded model as an evaluation method: the network is loaded once; the evaluation calls it
// from one thread at a time, so one context serves every call.
/// One network row per precision; with `named` the precision is in the row's name.
std::vector<ev::NetworkModel> load_network(const prodeb_cli::ModelBytes& m, const std::string& label,
                                           const std::vector<prodeb::nn::Precision>& precisions, bool named) {
    const auto model = std::make_shared<prodeb::prodebnet::Model>(prodeb_cli::load_model(m));
    const std::size_t width = model->width();
    std::vector<ev::NetworkModel> out;
    for (const prodeb::nn::Precision p : precisions) {
        ev::NetworkModel nm;
        nm.width = width;
        nm.name = "prodebnet-C" + std::to_string(width) + (named ? std::string("-") + prodeb::nn::to_string(p) : "") + " (" + label + ")";
        if (named) nm.series = std::string("ProDebNet ") + prodeb::nn::to_string(p);
        nm.run = [model, p, ctx = std::make_shared<prodeb::prodebnet::Model::Context>()](const Image& t, const Image& r) {
            return model->compensate(t, r, *ctx, p);
        };
        out.push_back(std::move(nm));
    }
    return out;
}

/// evaluate(), with the scenes shared among the processes of an MPI job (see the usage text): the
/// full result on process 0, an empty one on the others.
ev::EvalResult evaluate_shared(const ev::SceneSet& set, const std::vector<ev::MethodSpec>& methods, const std::vector<ev::NetworkModel>& networks,
                               const ev::EvalOptions& eo) {
    const prodeb_cli::Processes procs = prodeb_cli::processes();
    if (procs.count == 1) return ev::evaluate(set, methods, networks, eo);
#if defined(PRODEB_WITH_MPI)
    // Contiguous runs of scenes, in rank order (the split of a training batch).
    const auto share = prodeb::prodebnet::batch_share(set.scenes.size(), procs.rank, procs.count);
    const auto parts = prodeb::mpi::gather_bytes(ev::to_bytes(ev::measure_scenes(set, methods, networks, eo, share.begin, share.end)));
    if (!procs.leader()) return {};
    ev::EvalSamples all = ev::from_bytes(parts.at(0));
    for (std::size_t p = 1; p < parts.size(); ++p) all.append(ev::from_bytes(parts[p]));
    return ev::summarise_evaluation(set, methods, networks, eo, all);
#else
    throw std::logic_error("prodeb eval: several processes without MPI");
#endif
}

int run_eval(const std::vector<std::string>& argv) {
    const prodeb_cli::Processes procs = prodeb_cli::processes();
    const bool leader = procs.leader();
    const prodeb_cli::Args args(argv,
                                {"images", "depths", "methods", "csv", "plot", "crop", "max-images", "max-depths", "focus-values", "procedural", "noise",
                                 "seed", "threads-list", "precision-list", "repeats", "models", "target-scale", "blur-gain", "atten-gain", "split", "validation-every",
                                 "blur", "blur-aspect", "blur-angle", "pillbox-share", "subsurface-fraction", "colour", "colour-mixing", "channel-blur"},
                                {"random-crop", "no-calibration"});
    // ---- usage checks (exit 2), before anything is read ----
    const std::string image_dir = args.required("images");
    const std::string depth_arg = args.get("depths").value_or("");
    const bool procedural_only = depth_arg == "procedural";
    ev::SceneListOptions so;
    so.read = prodeb_cli::resource_limits().read;
    so.crop = static_cast<std::size_t>(args.integer("crop", 256, 16, 8192));
    so.random_crop = args.flag("random-crop");
    so.max_images = static_cast<std::size_t>(args.integer("max-images", 0, 1, 1000000000));
    so.max_depths = static_cast<std::size_t>(args.integer("max-depths", 0, 1, 1000000000));
    so.procedural_per_shape = static_cast<std::size_t>(args.integer("procedural", procedural_only ? 1 : 0, 0, 100000));
    if (depth_arg.empty() && so.procedural_per_shape == 0)
        throw prodeb_cli::UsageError("missing the depth maps: give --depths DIR, --depths procedural or --procedural N");
    if (procedural_only && so.procedural_per_shape == 0) throw prodeb_cli::UsageError("--depths procedural needs --procedural N >= 1 (default 1)");
    if (args.has("max-depths") && (depth_arg.empty() || procedural_only)) throw prodeb_cli::UsageError("--max-depths goes with --depths DIR");
    try {
        so.focus = ev::parse_focus_choice(args.get("focus-values").value_or("auto"));
    } catch (const std::invalid_argument& e) {
        throw prodeb_cli::UsageError("option --focus-values: " + prodeb_cli::bare(e));
    }
    so.seed = static_cast<std::uint64_t>(args.integer("seed", 0, 0, 9223372036854775807LL));
    const std::string split = args.get("split").value_or("all");
    if (split == "all") so.split = ev::SceneListOptions::Split::all;
    else if (split == "training") so.split = ev::SceneListOptions::Split::training;
    else if (split == "validation") so.split = ev::SceneListOptions::Split::validation;
    else throw prodeb_cli::UsageError("option --split: '" + split + "' is not all, training or validation");
    so.validation_every = static_cast<std::size_t>(args.integer("validation-every", 10, 1, 1000000));
    if (args.has("validation-every") && so.split == ev::SceneListOptions::Split::all)
        throw prodeb_cli::UsageError("--validation-every goes with --split training|validation");

    ev::EvalOptions eo;
    eo.seed = so.seed;
    eo.noise_sigma = args.number("noise", 0.01, 0.0, 1e6);
    eo.repeats = static_cast<int>(args.integer("repeats", 3, 1, 1000000));
    eo.threads = parse_threads(args.get("threads-list").value_or("1,2"));
    std::vector<prodeb::nn::PrecisionRequest> precision_requests;
    for (const std::string& p : prodeb_cli::split_list(args.get("precision-list").value_or("fp32"), "precision-list"))
        precision_requests.push_back(prodeb_cli::parse_precision_name(p, "precision-list"));
    eo.calibration = !args.flag("no-calibration");
    eo.params.target_scale = prodeb_cli::parse_target_scale(args);
    eo.params.blur_gain = prodeb_cli::parse_blur_gain(args);
    eo.params.atten_gain = prodeb_cli::parse_atten_gain(args);
    const prodeb_cli::BlurChoice blur = prodeb_cli::parse_blur_choice(args, prodeb_cli::BlurUse::list);
    const std::optional<std::string> csv_path = args.get("csv"), plot_path = args.get("plot");
    if (plot_path) prodeb_cli::require_extension(*plot_path, ".svg", "plot", "'" + *plot_path + "' must end in .svg");
    eo.sweeps = plot_path.has_value();
    const std::string method_text = args.get("methods").value_or(ev::default_method_list);
    {  // the method names, checked before any model is read (networks stand-ins: names only)
        std::vector<ev::NetworkModel> placeholder(1);
        try {
            (void)ev::parse_method_list(method_text, placeholder);
        } catch (const std::invalid_argument& e) {
            throw prodeb_cli::UsageError("option --methods: " + prodeb_cli::bare(e));
        }
    }
    const std::vector<std::string> model_files = args.has("models") ? prodeb_cli::split_list(*args.get("models"), "models") : std::vector<std::string>{};
    // --colour: grey (the tables), or colour modes (the colour comparison).
    std::vector<ColourMode> colour_modes;
    for (const std::string& m : prodeb_cli::split_list(args.get("colour").value_or("grey"), "colour"))
        colour_modes.push_back(prodeb_cli::parse_colour_mode_option(m));
    const bool colour_eval = colour_modes.size() > 1 || colour_modes.front() != ColourMode::grey;
    const ColourSetup colour_setup = prodeb_cli::parse_colour_setup(args);
    if (!colour_eval) {
        for (const char* o : {"colour-mixing", "channel-blur"})
            if (args.has(o)) throw prodeb_cli::UsageError(std::string("option --") + o + " goes with --colour luma or per-channel");
    } else {
        if (!colour_setup.is_trivial() && std::find(colour_modes.begin(), colour_modes.end(), ColourMode::grey) != colour_modes.end())
            throw prodeb_cli::UsageError("--colour-mixing and --channel-blur need colour modes: grey cannot undo them (leave grey out of --colour)");
        for (const char* o : {"plot", "noise", "blur", "blur-aspect", "blur-angle", "pillbox-share", "subsurface-fraction"})
            if (args.has(o)) throw prodeb_cli::UsageError(std::string("option --") + o + " goes with the grey evaluation, not --colour " + *args.get("colour"));
        if (args.flag("no-calibration")) throw prodeb_cli::UsageError("option --no-calibration goes with the grey evaluation (the colour one does not calibrate)");
        if (eo.threads.size() > 1 && args.has("threads-list"))
            throw prodeb_cli::UsageError("option --threads-list: the colour evaluation times one thread count");
        so.colour = true;
    }

    // ---- runtime (exit 1) ----
    if (leader && csv_path) check_output_folder(*csv_path, "csv");
    if (leader && plot_path) check_output_folder(*plot_path, "plot");
    // The precision is in the row names unless the list is fp32 alone (auto and int8 may give the same).
    const bool named = precision_requests.size() > 1 || precision_requests.front() != prodeb::nn::PrecisionRequest::fp32;
    std::vector<prodeb::nn::Precision> precisions;
    for (const prodeb::nn::PrecisionRequest r : precision_requests) {
        const prodeb::nn::Precision p = prodeb::nn::resolve(r);
        if (std::find(precisions.begin(), precisions.end(), p) == precisions.end()) precisions.push_back(p);
    }
    std::vector<ev::NetworkModel> networks;
    auto add_network = [&](const prodeb_cli::ModelBytes& m, const std::string& label) {
        for (ev::NetworkModel& nm : load_network(m, label, precisions, named)) networks.push_back(std::move(nm));
    };
    if (prodeb_default_model_size > 0) add_network(prodeb_cli::model_bytes_from(std::nullopt), "built-in");
    for (const std::string& f : model_files) add_network(prodeb_cli::model_bytes_from(f), std::filesystem::path(f).filename().string());
    std::vector<std::string> notes;
    const std::vector<ev::MethodSpec> methods = [&] {
        try {
            return ev::parse_method_list(method_text, networks, {}, &notes);
        } catch (const std::invalid_argument& e) {  // only prodebnet, and no model to run
            throw std::runtime_error(std::string(e.what()) + " (no ProDebNet model is available; pass --models FILE)");
        }
    }();
    if (!leader) notes.clear();
    for (const std::string& n : notes) std::fprintf(stderr, "prodeb eval: note: %s\n", n.c_str());
    if (leader && !model_files.empty() && method_text.find("prodebnet") == std::string::npos)
        std::fprintf(stderr, "prodeb eval: note: --models given but prodebnet is not in --methods: the models are not evaluated\n");

    const auto t0 = std::chrono::steady_clock::now();
    const ev::SceneSet set = ev::load_scene_set(image_dir, procedural_only ? std::string() : depth_arg, so);
    if (leader) {
        std::fprintf(stderr, "prodeb eval: %zu scenes (%zu images x %zu depth maps x focus values), %zu methods, threads", set.scenes.size(),
                     set.targets.size(), set.depths.size(), methods.size());
        for (std::size_t t : eo.threads) std::fprintf(stderr, " %zu", t);
        std::fprintf(stderr, ", %d repeats%s\n", eo.repeats, eo.sweeps ? ", with the plot's sweeps" : "");
        if (procs.count > 1 && !colour_eval)
            std::fprintf(stderr, "prodeb eval: scenes shared among %zu processes (MPI); the progress shown is process 0's\n", procs.count);
    }
    if (leader) eo.progress = [](const ev::ProgressEvent& e) {
        if (e.scene_done) std::fprintf(stderr, " (%.1f s)\n", e.scene_seconds);
        else if (e.step.empty()) std::fprintf(stderr, "prodeb eval: scene %zu/%zu %s:", e.scene + 1, e.scenes, e.scene_name.c_str());
        else std::fprintf(stderr, " %s;", e.step.c_str());
        std::fflush(stderr);
    };
    if (colour_eval) {
        if (!leader) return 0;  // the colour evaluation is process 0's alone
        ev::ColourEvalOptions co;
        co.modes = colour_modes;
        co.setup = colour_setup;
        co.params = eo.params;
        co.repeats = eo.repeats;
        co.progress = [](std::size_t i, std::size_t n, const std::string& name) {
            std::fprintf(stderr, "prodeb eval: scene %zu/%zu %s\n", i + 1, n, name.c_str());
        };
        set_num_threads(eo.threads.front());
        const ev::ColourEvalResult result = ev::evaluate_colour(set, methods, networks, co);
        std::fputs(prodeb::report::format_colour_table(result).c_str(), stdout);
        if (csv_path) prodeb::report::write_text_file(*csv_path, prodeb::report::format_colour_csv(result));
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "prodeb eval: done in %.1f s%s%s\n", seconds, csv_path ? "; wrote " : "", csv_path ? csv_path->c_str() : "");
        return 0;
    }
    std::string csv;
    for (std::size_t fi = 0; fi < blur.families.size(); ++fi) {
        const BlurFamily family = blur.families[fi];
        eo.blur = blur.model(family);
        eo.blur_name = std::string(to_string(family));
        if (leader && blur.families.size() > 1) std::fprintf(stderr, "prodeb eval: blur family %s\n", eo.blur_name.c_str());
        const ev::EvalResult result = evaluate_shared(set, methods, networks, eo);
        if (!leader) continue;
        for (const std::string& n : result.notes) std::fprintf(stderr, "prodeb eval: note: %s\n", n.c_str());
        csv += prodeb::report::format_csv(result, fi == 0);
        if (plot_path) {
            std::string path = *plot_path, title = "prodeb eval: quality of F(P) vs time to compute P";
            if (blur.families.size() > 1) {
                path = path.substr(0, path.size() - 4) + "." + eo.blur_name + ".svg";
                title += ", " + eo.blur_name + " blur";
            }
            prodeb::report::write_text_file(path, prodeb::report::render_svg_plot(result.series, title));
        }
        if (blur.families.size() > 1) std::printf("%s### blur: %s\n\n", fi ? "\n" : "", eo.blur_name.c_str());
        std::fputs(prodeb::report::format_eval_table(result).c_str(), stdout);
        std::fflush(stdout);
    }
    if (!leader) return 0;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (csv_path) prodeb::report::write_text_file(*csv_path, csv);
    std::fprintf(stderr, "prodeb eval: done in %.1f s%s%s%s%s\n", seconds, csv_path ? "; wrote " : "", csv_path ? csv_path->c_str() : "",
                 plot_path ? (csv_path ? " and " : "; wrote ") : "", plot_path ? plot_path->c_str() : "");
    return 0;
}

const prodeb_cli::Registrar reg({"eval", "compare the compensation methods on many scenes (table, CSV, SVG plot)", usage_text, run_eval, true});
}  // namespace cmd_eval
