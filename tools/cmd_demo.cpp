// SPDX-License-Identifier: MIT
// prodeb demo — the whole pipeline on the built-in sample scene (examples/data/, embedded into the
// binary, so an installed tool needs no files): what the methods project, side by side, with their
// PSNR, SSIM and time.
#include "colour_args.hpp"
#include "command.hpp"
#include "prodebnet_models.hpp"
#include "projection_score.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/report.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

extern const unsigned char prodeb_sample_image[];
extern const std::size_t prodeb_sample_image_size;
extern const unsigned char prodeb_sample_depth[];
extern const std::size_t prodeb_sample_depth_size;
extern const unsigned char prodeb_sample_colour[];
extern const std::size_t prodeb_sample_colour_size;

namespace cmd_demo {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;
namespace ev = prodeb::eval;

const std::string usage_text =
    std::string("usage: prodeb demo [--out DIR] [--model FILE] [--threads N] [--colour MODE] [--colour-mixing M]\n"
                "                   [--channel-blur R,G,B]\n\n"
                "Runs the compensation methods on the built-in 256x256 sample scene (a Kodak photograph, in colour\n"
                "unless --colour grey, and an ICL-NUIM depth map) with the default forward model, fixed: focus at\n"
                "the depth map's median,\n"
                "blur gain 3, attenuation gain 0.15, target scale 1/1.15^2 (the demo takes no --focus,\n"
                "--blur-gain, --atten-gain or --target-scale; `prodeb baseline` and `prodeb eval` do), and\n"
                "writes to DIR, all 8-bit PNG (RGB in colour):\n"
                "  target.png                    T' = T/1.15^2, the scaled target every projection is compared with\n"
                "  projected_uncompensated.png   F(T'): what projecting the target itself looks like\n"
                "  prodebnet_P.png, prodebnet_projected.png          ProDebNet's P (from T and R = F(T)) and F(P)\n"
                "                                (only when a model is available: --model FILE or the built-in one)\n"
                "  zhang_nayar10_P.png, zhang_nayar10_projected.png  Zhang-Nayar, 10 iterations\n"
                "  wiener_P.png, wiener_projected.png                Wiener pre-conditioning (tile 64, K 0.01)\n"
                "  *_P.pfm, *_projected.pfm, projected_uncompensated.pfm  P and the projections' exact float values\n"
                "  montage.png                   target, uncompensated projection and each method's projection side\n"
                "                                by side, 1-px white separators, each captioned in the picture with\n"
                "                                its method, PSNR, SSIM and ms\n"
                "and prints a table of PSNR and SSIM of F(P) against T' and the milliseconds to compute P (the\n"
                "second of two runs: the first pays one-time costs such as buffer allocation). In colour the\n"
                "methods run per channel (or on the luma with --colour luma; docs/design.md §8), PSNR is over all\n"
                "channels, SSIM the mean over them, and the table adds the mean CIEDE2000 colour difference.\n\n"
                "  --out DIR     the output folder (default prodeb-demo; created if needed)\n"
                "  --model FILE  the ProDebNet model (default: the built-in one; without either ProDebNet is skipped)\n") +
    prodeb_cli::threads_option_help(16) + prodeb_cli::colour_options_help(16) +
    "\n"
    "A projection F(P) can exceed 1 although P is in [0, 1]: at a depth edge the in-focus side also\n"
    "receives the light that its defocused neighbours scatter onto it. Such pixels are white in the\n"
    "PNGs and the montage; a note on stderr says how many there are and how bright the brightest is,\n"
    "and the .pfm files and all metrics keep the exact values.\n"
    "\nExit codes: 0 success, 1 runtime error (the folder or a file cannot be written, an unreadable\n"
    "--model), 2 usage error.\n";

std::span<const unsigned char> embedded(const unsigned char* data, std::size_t size, const char* what) {
    if (size == 0)
        throw std::runtime_error(std::string("prodeb: this build has no embedded sample ") + what +
                                 " (examples/data/ was missing when it was built)");
    return {data, size};
}

// Writes a projection F(P): exactly as <stem>.pfm, and as <stem>.png for viewing. F(P) can exceed 1
// even for P in [0, 1]: at a depth edge the in-focus side also receives the light its defocused
// neighbours scatter onto it (A1 reaches ~1.5 on real depth maps). Those pixels are shown white in
// the PNG, and the note on stderr says how many there are and how bright the brightest one is; the
// PFM and every metric keep the exact values. A negative or non-finite value is an error.
std::string write_projection(const std::string& dir, const std::string& stem, const RgbImage& img, bool colour, const std::string& what) {
    std::size_t above = 0, values = 0;
    float peak = 0.0f;
    for (std::size_t k = 0; k < (colour ? 3u : 1u); ++k)
        for (std::size_t i = 0; i < img[k].size(); ++i) {
            const float v = img[k][i];
            if (!(v >= 0.0f) || !std::isfinite(v))
                throw std::runtime_error("prodeb: " + what + " has the value " + std::to_string(v) + " at row " + std::to_string(i / img[k].width()) +
                                         ", column " + std::to_string(i % img[k].width()) + ": not a valid light intensity");
            above += v > 1.0f;
            peak = std::max(peak, v);
            ++values;
        }
    const std::string base = (std::filesystem::path(dir) / stem).string();
    prodeb_cli::write_picture(base + ".pfm", img, colour);
    WriteOptions wo;
    wo.clamp = above > 0;
    prodeb_cli::write_picture(base + ".png", img, colour, wo);
    if (above == 0) return "";
    char buf[320];
    std::snprintf(buf, sizeof buf, "%s: %zu value%s (%.2f%%) above 1 (max %.4f) %s white in %s.png; %s.pfm has the exact values", what.c_str(), above,
                  above == 1 ? "" : "s", 100.0 * static_cast<double>(above) / static_cast<double>(values), static_cast<double>(peak),
                  above == 1 ? "is" : "are", stem.c_str(), stem.c_str());
    return buf;
}

int run_demo(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv, prodeb_cli::with_colour_options(prodeb_cli::with_threads_option({"out", "model"})), {});
    const std::string out = args.get("out").value_or("prodeb-demo");
    const std::size_t threads = prodeb_cli::parse_threads_option(args);
    if (out.empty()) throw prodeb_cli::UsageError("option --out: empty folder name");
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);
    const ColourMode mode = colour_choice.resolve(true);  // the sample is colour
    const bool colour = mode != ColourMode::grey;
    const ColourSetup& setup = colour_choice.setup;

    set_num_threads(threads);
    // Grey: the grey sample (the luma of the colour one, as shipped); colour: the colour sample.
    const RgbImage target = colour ? read_image_rgb_from_memory(embedded(prodeb_sample_colour, prodeb_sample_colour_size, "colour image"),
                                                                "(built-in colour sample image)")
                                   : grey_to_rgb(read_image_from_memory(embedded(prodeb_sample_image, prodeb_sample_image_size, "image"),
                                                                        "(built-in sample image)"));
    const Image depth = read_depth_from_memory(embedded(prodeb_sample_depth, prodeb_sample_depth_size, "depth map"), "(built-in sample depth map)");
    if (target[0].extent() != depth.extent())
        throw std::runtime_error("prodeb: the built-in sample image is " + to_string(target[0].extent()) + " but its depth map is " +
                                 to_string(depth.extent()));

    // The model: --model FILE, else the built-in one, else ProDebNet is skipped.
    std::optional<prodeb_cli::ModelBytes> model;
    if (args.has("model") || prodeb_default_model_size > 0) model = prodeb_cli::model_bytes_from(args.get("model"));

    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (!std::filesystem::is_directory(out)) throw std::runtime_error("prodeb: cannot create the folder '" + out + "'" + (ec ? ": " + ec.message() : ""));
    auto file = [&](const std::string& name) { return (std::filesystem::path(out) / name).string(); };

    const SceneParams params;
    const double focus = median(depth);
    const ForwardModel F = forward_model_from_depth(depth, focus, params);
    ChannelForwardModels models(F.sigma(), F.attenuation());  // per-channel blur (--channel-blur)
    auto model_for = [&](double s) -> const ForwardModel& { return models.at(s); };
    auto project = [&](const RgbImage& x) { return prodeb_cli::simulated_projection(x, models, setup, colour); };
    const RgbImage ts = scaled_target(target, params.target_scale);
    std::fprintf(stderr, "prodeb demo: sample scene %s, %s, focus %.1f (the depth median), sigma up to %.2f px, %zu thread%s\n",
                 to_string(target[0].extent()).c_str(), std::string(to_string(mode)).c_str(), focus,
                 static_cast<double>(*std::max_element(F.sigma().data(), F.sigma().data() + F.sigma().size())), num_threads(),
                 num_threads() == 1 ? "" : "s");

    std::vector<std::string> written;
    prodeb_cli::write_picture(file("target.png"), ts, colour);
    written.push_back("target.png");
    std::vector<std::string> notes;
    auto projection = [&](const std::string& stem, const RgbImage& img, const std::string& what) {
        const std::string note = write_projection(out, stem, img, colour, what);
        if (!note.empty()) notes.push_back(note);
        written.push_back(stem + ".png");
        written.push_back(stem + ".pfm");
    };
    const RgbImage uncompensated = project(ts);
    projection("projected_uncompensated", uncompensated, "the uncompensated projection F(T')");

    struct Row {
        std::string name, stem;
        RgbImage projection;
        double ms;
    };
    std::vector<Row> rows;
    rows.push_back({"none (uncompensated)", "", uncompensated, 0.0});

    // A method on one plane: P from the unscaled target plane, its observation and its blur scale.
    using PlaneMethod = std::function<Image(const Image&, const Image*, double)>;
    const RgbImage observed = project(target);  // R = F(T), the projection of the unscaled target
    auto run = [&](const std::string& name, const std::string& stem, const PlaneMethod& method) {
        auto make_p = [&] { return compensate_colour(mode, target, &observed, setup, params.target_scale, method); };
        (void)make_p();  // warm-up: the first call pays one-time costs (buffers, page faults, thread start)
        const auto t0 = std::chrono::steady_clock::now();
        const ColourResult p = make_p();
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        for (const std::string& n : prodeb_cli::colour_result_notes(p.clamped, p.out_of_gamut)) notes.push_back(name + ": " + n);
        prodeb_cli::write_picture(file(stem + "_P.png"), p.projector, colour);  // P is in [0, 1] by every method's contract
        prodeb_cli::write_picture(file(stem + "_P.pfm"), p.projector, colour);
        written.push_back(stem + "_P.png");
        written.push_back(stem + "_P.pfm");
        const RgbImage proj = project(p.projector);
        projection(stem + "_projected", proj, "the projection F(P) of " + name);
        rows.push_back({name, stem, proj, ms});
    };
    std::optional<prodeb::prodebnet::Model> net;
    prodeb::prodebnet::Model::Context ctx;
    if (model) {
        // Loaded before the clock starts: only P = ProDebNet(T, R) is timed.
        net.emplace(prodeb_cli::load_model(*model));
        run("prodebnet-C" + std::to_string(net->width()), "prodebnet",
            [&](const Image& t, const Image* r, double) { return net->compensate(t, *r, ctx); });
    } else {
        std::fprintf(stderr, "prodeb demo: note: no ProDebNet model is available (this build has no built-in model; pass --model FILE): skipping it\n");
    }
    run("zhang-nayar (10 it)", "zhang_nayar10",
        [&](const Image& t, const Image*, double s) { return zhang_nayar(scaled_target(t, params.target_scale), model_for(s)).projector; });
    run("wiener (K=0.01)", "wiener", [&](const Image& t, const Image*, double s) {
        const ForwardModel& m = model_for(s);
        return wiener_precondition(scaled_target(t, params.target_scale), m.sigma(), m.attenuation());
    });

    std::vector<prodeb_cli::ProjectionScore> scores;
    for (const Row& r : rows) scores.push_back(prodeb_cli::score_projection(r.projection, ts, colour));

    std::vector<const RgbImage*> panels{&ts};
    std::vector<std::vector<std::string>> captions{{"TARGET T'", std::string(to_string(mode)), ""}};
    for (std::size_t i = 0; i < rows.size(); ++i) {
        panels.push_back(&rows[i].projection);
        captions.push_back({rows[i].stem.empty() ? "NONE" : rows[i].name, "PSNR " + prodeb::report::fixed(scores[i].psnr, 2) + " SSIM " + prodeb::report::fixed(scores[i].ssim, 4),
                            rows[i].stem.empty() ? std::string("uncompensated") : prodeb::report::milliseconds(rows[i].ms) + " ms"});
    }
    {
        WriteOptions wo;
        wo.clamp = !notes.empty();  // the projections' pixels above 1, as in their PNGs (see the notes)
        if (colour) {
            prodeb_cli::write_picture(file("montage.png"), prodeb::report::labelled_montage_rgb(panels, captions, 1.0f), true, wo);
        } else {
            std::vector<const Image*> grey;
            for (const RgbImage* p : panels) grey.push_back(&(*p)[0]);
            write_image(file("montage.png"), prodeb::report::labelled_montage(grey, captions, 1.0f), wo);
        }
    }
    written.push_back("montage.png");

    std::vector<std::vector<std::string>> table;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const Row& r = rows[i];
        std::vector<std::string> cells{r.name, prodeb::report::fixed(scores[i].psnr, 2), prodeb::report::fixed(scores[i].ssim, 4)};
        if (colour) cells.push_back(prodeb::report::fixed(scores[i].delta_e, 2));
        cells.push_back(r.stem.empty() ? "-" : prodeb::report::milliseconds(r.ms));
        table.push_back(cells);
    }
    std::printf("PSNR and SSIM of F(P) against T' on the sample scene (%s); ms to compute P (%zu thread%s):\n\n",
                colour ? (std::string(to_string(mode)) + " colour: PSNR over all channels, SSIM the mean over them, dE00 the mean CIEDE2000").c_str()
                       : "grey",
                num_threads(), num_threads() == 1 ? "" : "s");
    std::vector<std::string> header{"method", "PSNR (dB)", "SSIM"};
    if (colour) header.push_back("dE00");
    header.push_back("ms");
    std::vector<bool> right(header.size(), true);
    right[0] = false;
    std::fputs(prodeb::report::markdown_table(header, table, right).c_str(), stdout);
    std::printf("\nmontage.png, left to right: target T'");
    for (const Row& r : rows) std::printf(" | %s", r.name.c_str());
    std::printf("\nwrote %zu files to %s/\n", written.size(), out.c_str());
    for (const std::string& n : notes) std::fprintf(stderr, "prodeb demo: note: %s\n", n.c_str());
    return 0;
}

const prodeb_cli::Registrar reg({"demo", "run every method on the built-in sample scene and write the images", usage_text, run_demo});
}  // namespace cmd_demo
