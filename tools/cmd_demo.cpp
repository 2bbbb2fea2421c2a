// prodeb demo — the whole pipeline on the built-in sample scene (examples/data/, embedded into the
// binary, so an installed tool needs no files): what the methods project, side by side, with their
// PSNR, SSIM and time.
#include "command.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

extern const unsigned char prodeb_sample_image[];
extern const std::size_t prodeb_sample_image_size;
extern const unsigned char prodeb_sample_depth[];
extern const std::size_t prodeb_sample_depth_size;

namespace cmd_demo {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;
namespace ev = prodeb::eval;

const std::string usage_text =
    std::string("usage: prodeb demo [--out DIR] [--model FILE] [--threads N]\n\n"
                "Runs the compensation methods on the built-in 256x256 sample scene (a Kodak photograph and an\n"
                "ICL-NUIM depth map) with the default forward model, fixed: focus at the depth map's median,\n"
                "blur gain 3, attenuation gain 0.15, target scale 1/1.15^2 (the demo takes no --focus,\n"
                "--blur-gain, --atten-gain or --target-scale; `prodeb baseline` and `prodeb eval` do), and\n"
                "writes to DIR, all 8-bit PNG:\n"
                "  target.png                    T' = T/1.15^2, the scaled target every projection is compared with\n"
                "  projected_uncompensated.png   F(T'): what projecting the target itself looks like\n"
                "  prodebnet_P.png, prodebnet_projected.png          ProDebNet's P (from T and R = F(T)) and F(P)\n"
                "                                (only when a model is available: --model FILE or the built-in one)\n"
                "  zhang_nayar10_P.png, zhang_nayar10_projected.png  Zhang-Nayar, 10 iterations\n"
                "  wiener_P.png, wiener_projected.png                Wiener pre-conditioning (tile 64, K 0.01)\n"
                "  *_projected.pfm, projected_uncompensated.pfm      the projections' exact float values\n"
                "  montage.png                   target, uncompensated projection and each method's projection side\n"
                "                                by side, 1-px white separators\n"
                "and prints a table of PSNR and SSIM of F(P) against T' and the milliseconds to compute P (the\n"
                "second of two runs: the first pays one-time costs such as buffer allocation).\n\n"
                "  --out DIR     the output folder (default prodeb-demo; created if needed)\n"
                "  --model FILE  the ProDebNet model (default: the built-in one; without either ProDebNet is skipped)\n") +
    prodeb_cli::threads_option_help(16) +
    "\n"
    "A projection F(P) can exceed 1 although P is in [0, 1]: at a depth edge the in-focus side also\n"
    "receives the light that its defocused neighbours scatter onto it. Such pixels are white in the\n"
    "PNGs and the montage; a note on stderr says how many there are and how bright the brightest is,\n"
    "and the .pfm files and all metrics keep the exact values.\n";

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
std::string write_projection(const std::string& dir, const std::string& stem, const Image& img, const std::string& what) {
    std::size_t above = 0;
    float peak = 0.0f;
    for (std::size_t i = 0; i < img.size(); ++i) {
        if (!(img[i] >= 0.0f) || !std::isfinite(img[i]))
            throw std::runtime_error("prodeb: " + what + " has the value " + std::to_string(img[i]) + " at row " + std::to_string(i / img.width()) +
                                     ", column " + std::to_string(i % img.width()) + ": not a valid light intensity");
        above += img[i] > 1.0f;
        peak = std::max(peak, img[i]);
    }
    const std::string base = (std::filesystem::path(dir) / stem).string();
    write_image(base + ".pfm", img);
    WriteOptions wo;
    wo.clamp = above > 0;
    write_image(base + ".png", img, wo);
    if (above == 0) return "";
    char buf[320];
    std::snprintf(buf, sizeof buf, "%s: %zu pixel%s (%.2f%%) above 1 (max %.4f) %s white in %s.png; %s.pfm has the exact values", what.c_str(), above,
                  above == 1 ? "" : "s", 100.0 * static_cast<double>(above) / static_cast<double>(img.size()), static_cast<double>(peak), above == 1 ? "is" : "are",
                  stem.c_str(), stem.c_str());
    return buf;
}

int run_demo(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv, prodeb_cli::with_threads_option({"out", "model"}), {});
    const std::string out = args.get("out").value_or("prodeb-demo");
    const std::size_t threads = prodeb_cli::parse_threads_option(args);
    if (out.empty()) throw prodeb_cli::UsageError("option --out: empty folder name");

    set_num_threads(threads);
    const Image target = read_image_from_memory(embedded(prodeb_sample_image, prodeb_sample_image_size, "image"), "(built-in sample image)");
    const Image depth = read_depth_from_memory(embedded(prodeb_sample_depth, prodeb_sample_depth_size, "depth map"), "(built-in sample depth map)");
    if (target.extent() != depth.extent())
        throw std::runtime_error("prodeb: the built-in sample image is " + to_string(target.extent()) + " but its depth map is " + to_string(depth.extent()));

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
    const Image ts = scaled_target(target, params.target_scale);
    std::fprintf(stderr, "prodeb demo: sample scene %s, focus %.1f (the depth median), sigma up to %.2f px, %zu thread%s\n",
                 to_string(target.extent()).c_str(), focus,
                 static_cast<double>(*std::max_element(F.sigma().data(), F.sigma().data() + F.sigma().size())), num_threads(),
                 num_threads() == 1 ? "" : "s");

    std::vector<std::string> written;
    write_image(file("target.png"), ts);
    written.push_back("target.png");
    std::vector<std::string> notes;
    auto projection = [&](const std::string& stem, const Image& img, const std::string& what) {
        const std::string note = write_projection(out, stem, img, what);
        if (!note.empty()) notes.push_back(note);
        written.push_back(stem + ".png");
        written.push_back(stem + ".pfm");
    };
    const Image uncompensated = F.apply(ts);
    projection("projected_uncompensated", uncompensated, "the uncompensated projection F(T')");

    struct Row {
        std::string name, stem;
        Image projection;
        double ms;
    };
    std::vector<Row> rows;
    rows.push_back({"none (uncompensated)", "", uncompensated, 0.0});

    auto run = [&](const std::string& name, const std::string& stem, auto&& make_p) {
        (void)make_p();  // warm-up: the first call pays one-time costs (buffers, page faults, thread start)
        const auto t0 = std::chrono::steady_clock::now();
        const Image p = make_p();
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        write_image(file(stem + "_P.png"), p);  // P is in [0, 1] by every method's contract (write_image refuses otherwise)
        written.push_back(stem + "_P.png");
        const Image proj = F.apply(p);
        projection(stem + "_projected", proj, "the projection F(P) of " + name);
        rows.push_back({name, stem, proj, ms});
    };
    if (model) {
        const Image observed = F.apply(target);  // R = F(T), the projection of the unscaled target
        // Loaded before the clock starts: only P = ProDebNet(T, R) is timed.
        const prodeb::prodebnet::Model net = prodeb_cli::load_model(*model);
        const std::size_t width = net.width();
        prodeb::prodebnet::Model::Context ctx;
        run("prodebnet-C" + std::to_string(width), "prodebnet", [&] { return net.compensate(target, observed, ctx); });
    } else {
        std::fprintf(stderr, "prodeb demo: note: no ProDebNet model is available (this build has no built-in model; pass --model FILE): skipping it\n");
    }
    run("zhang-nayar (10 it)", "zhang_nayar10", [&] { return zhang_nayar(ts, F).projector; });
    run("wiener (K=0.01)", "wiener", [&] { return wiener_precondition(ts, F.sigma(), F.attenuation()); });

    std::vector<const Image*> panels{&ts};
    for (const Row& r : rows) panels.push_back(&r.projection);
    {
        WriteOptions wo;
        wo.clamp = !notes.empty();  // the projections' pixels above 1, as in their PNGs (see the notes)
        write_image(file("montage.png"), ev::montage(panels, 1.0f), wo);
    }
    written.push_back("montage.png");

    std::vector<std::vector<std::string>> table;
    for (const Row& r : rows)
        table.push_back({r.name, ev::fixed(psnr(r.projection, ts), 2), ev::fixed(ssim(r.projection, ts), 4), r.stem.empty() ? "-" : ev::milliseconds(r.ms)});
    std::printf("PSNR and SSIM of F(P) against T' on the sample scene; ms to compute P (%zu thread%s):\n\n", num_threads(), num_threads() == 1 ? "" : "s");
    std::fputs(ev::markdown_table({"method", "PSNR (dB)", "SSIM", "ms"}, table, {false, true, true, true}).c_str(), stdout);
    std::printf("\nmontage.png, left to right: target T'");
    for (const Row& r : rows) std::printf(" | %s", r.name.c_str());
    std::printf("\nwrote %zu files to %s/\n", written.size(), out.c_str());
    for (const std::string& n : notes) std::fprintf(stderr, "prodeb demo: note: %s\n", n.c_str());
    return 0;
}

const prodeb_cli::Registrar reg({"demo", "run every method on the built-in sample scene and write the images", usage_text, run_demo});
}  // namespace cmd_demo
