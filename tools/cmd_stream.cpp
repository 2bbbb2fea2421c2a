// SPDX-License-Identifier: MIT
// prodeb stream — ProDebNet on a stream of frames: a folder of images, or raw frames on
// stdin → stdout (for piping from and to ffmpeg), the model loaded once, decoding, compensation and
// encoding overlapped on their own threads (prodeb/stream/frame_pipeline.hpp).
#include "colour_args.hpp"
#include "command.hpp"
#include "prodebnet_models.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/stream/frame_pipeline.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <unistd.h>
#include <vector>

namespace cmd_stream {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

const std::string usage =
    std::string("usage: prodeb stream (--frames DIR --out DIR | --size WxH [--pix-fmt gray|rgb24])\n"
                "                     (--observed-frames DIR | --depth D [--focus H] ... | --sigma-map S --atten-map A)\n"
                "                     [--model FILE] [--threads N] [--precision fp32|int8|auto] [--colour MODE] [--colour-mixing M]\n"
                "                     [--channel-blur R,G,B]\n\n"
                "Compensates a sequence of frames with ProDebNet: the model is loaded once, and reading, compensating\n"
                "and writing run on their own threads (frame i+1 is decoded and frame i-1 encoded while frame i is\n"
                "compensated). Frames are targets T; each needs its observation R:\n"
                "  --observed-frames DIR   the camera's captures, the same file names as --frames (folder mode)\n"
                "  a scene (--depth ... or --sigma-map/--atten-map, below)  R = F(T) simulated for a static\n"
                "                          scene: F (sigma map, attenuation, blur) is built once for the stream\n\n"
                "  --frames DIR     folder mode: the image files of DIR, in name order\n"
                "  --out DIR        folder mode: P of frame NAME.ext as DIR/NAME.png, each written atomically\n"
                "                   (a stream killed mid-way leaves only complete frames); DIR is created\n"
                "  --size WxH       raw mode: frames of W x H pixels (4 to 16384 each) on stdin, P on stdout in\n"
                "                   the same format (8 bits per sample, rounded), e.g.\n"
                "                     ffmpeg -i in.mp4 -f rawvideo -pix_fmt rgb24 - |\n"
                "                     prodeb stream --size 640x360 --pix-fmt rgb24 --depth d.png |\n"
                "                     ffmpeg -f rawvideo -pix_fmt rgb24 -s 640x360 -i - out.mp4\n"
                "  --pix-fmt F      raw mode: gray (default) or rgb24\n"
                "  --model FILE     a ProDebNet model file (default: the built-in model)\n") +
    prodeb_cli::threads_option_help(19) + prodeb_cli::precision_option_help(19) + prodeb_cli::colour_options_help(19) +
    "\nProgress (frames/s) and a final summary (frames, frames/s, mean and 95th-percentile milliseconds of\n"
    "compensating a frame) go to stderr.\n\n" + prodeb_cli::scene_options_help() +
    "\nExit codes: 0 success, 1 runtime error (unreadable or mismatched frame, stdin ending inside a\n"
    "frame, a write that fails), 2 usage error.\n";

struct Frame {
    RgbImage target;
    std::optional<RgbImage> observed;
    bool colour = false;
    std::string name;
};
struct Result {
    RgbImage p;
    bool colour = false;
    std::string name;
};

std::pair<std::size_t, std::size_t> parse_size(const std::string& text) {
    const std::size_t x = text.find('x');
    auto side = [&](const std::string& s) {
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (s.empty() || end != s.c_str() + s.size() || v < 4 || v > 16384)
            throw prodeb_cli::UsageError("option --size: '" + text + "' is not WxH with W and H in [4, 16384]");
        return static_cast<std::size_t>(v);
    };
    if (x == std::string::npos) throw prodeb_cli::UsageError("option --size: '" + text + "' is not WxH (e.g. 640x360)");
    return {side(text.substr(0, x)), side(text.substr(x + 1))};
}

int run(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(argv,
                                prodeb_cli::with_colour_options(prodeb_cli::with_scene_options(prodeb_cli::with_precision_option(prodeb_cli::with_threads_option(
                                    {"frames", "out", "observed-frames", "size", "pix-fmt", "model"})))),
                                {});
    const bool folder = args.has("frames");
    if (folder == args.has("size")) throw prodeb_cli::UsageError("give either --frames DIR --out DIR (folder mode) or --size WxH (raw mode)");
    if (folder && !args.has("out")) throw prodeb_cli::UsageError("--frames needs --out DIR");
    if (!folder)
        for (const char* o : {"out", "observed-frames"})
            if (args.has(o)) throw prodeb_cli::UsageError(std::string("option --") + o + " goes with --frames (folder mode)");
    if (folder && args.has("pix-fmt")) throw prodeb_cli::UsageError("option --pix-fmt goes with --size (raw mode)");
    std::size_t width = 0, height = 0;
    bool rgb24 = false;
    if (!folder) {
        std::tie(width, height) = parse_size(args.required("size"));
        const std::string f = args.get("pix-fmt").value_or("gray");
        if (f != "gray" && f != "rgb24") throw prodeb_cli::UsageError("option --pix-fmt: '" + f + "' is not gray or rgb24");
        rgb24 = f == "rgb24";
    }
    bool has_scene = false;
    for (const std::string& n : prodeb_cli::scene_option_names()) has_scene = has_scene || args.has(n);
    if (has_scene && args.has("observed-frames"))
        throw prodeb_cli::UsageError("give --observed-frames DIR or a scene, not both (the scene only simulates observations)");
    if (!has_scene && !args.has("observed-frames"))
        throw prodeb_cli::UsageError(folder ? "give the observations: --observed-frames DIR, or a scene (--depth D ... or --sigma-map/--atten-map)"
                                            : "raw mode needs a scene (--depth D ... or --sigma-map S --atten-map A) to simulate the observations");
    if (args.has("channel-blur") && !has_scene)
        throw prodeb_cli::UsageError("option --channel-blur goes with a scene (it scales the simulated observations' blur)");
    const std::optional<prodeb_cli::SceneOptions> scene = has_scene ? std::optional(prodeb_cli::parse_scene_options(args)) : std::nullopt;
    prodeb_cli::apply_threads_option(args);
    const nn::PrecisionRequest precision_request = prodeb_cli::parse_precision_option(args);
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);
    if (!folder && !rgb24 && colour_choice.resolve(false) != ColourMode::grey)
        throw prodeb_cli::UsageError("--pix-fmt gray frames are grey: colour modes, --colour-mixing and --channel-blur need --pix-fmt rgb24");
    const double target_scale = SceneParams{}.target_scale;
    using prodeb_cli::wxh;

    // ---- runtime: the model and the static scene, once ----
    const nn::Precision precision = nn::resolve(precision_request);
    const prodebnet::Model model = prodeb_cli::load_model(prodeb_cli::model_bytes_from(args.get("model")));
    std::vector<std::filesystem::path> files;
    std::string out_dir, observed_dir;
    Extent extent{height, width};
    std::optional<ImagePlanes> first_frame;
    if (folder) {
        files = list_image_files(*args.get("frames"), "frame folder");
        out_dir = *args.get("out");
        observed_dir = args.get("observed-frames").value_or("");
        std::error_code ec;
        if (std::filesystem::exists(out_dir, ec) && std::filesystem::equivalent(out_dir, *args.get("frames"), ec))
            throw std::runtime_error("--out '" + out_dir + "' is the --frames folder: P would overwrite the frames");
        std::set<std::string> stems;  // NAME.png per frame: two frames a.png and a.jpg would write one file
        for (const std::filesystem::path& f : files)
            if (!stems.insert(f.stem().string()).second)
                throw std::runtime_error("frames '" + f.filename().string() + "' and another file of '" + *args.get("frames") +
                                         "' share the name '" + f.stem().string() + "': both would be written to " + f.stem().string() + ".png");
        std::filesystem::create_directories(out_dir, ec);
        if (!std::filesystem::is_directory(out_dir)) throw std::runtime_error("cannot create the folder '" + out_dir + "'");
        first_frame = read_image_planes(files.front().string(), prodeb_cli::resource_limits().read);  // it sizes the scene, and is decoded only once
        extent = first_frame->rgb[0].extent();
    }
    std::optional<ChannelForwardModels> models;  // F per channel blur scale, each built once for the stream
    if (scene) {
        prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(*scene, extent, folder ? "the first frame" : "--size " + wxh(extent));
        models.emplace(std::move(maps.sigma), std::move(maps.attenuation));
    }
    auto project = [&](const Image& x, double s) { return models->project(x, s); };

    // ---- the three stages ----
    std::size_t next = 0;
    const std::size_t frame_bytes = width * height * (rgb24 ? 3 : 1);
    std::vector<unsigned char> raw(frame_bytes);
    const std::function<std::optional<Frame>()> read = [&]() -> std::optional<Frame> {
        Frame f;
        if (folder) {
            if (next == files.size()) return std::nullopt;
            const bool first = next == 0;
            const std::filesystem::path& path = files[next++];
            ImagePlanes t = first ? std::move(*first_frame) : read_image_planes(path.string(), prodeb_cli::resource_limits().read);
            if (t.rgb[0].extent() != extent)
                throw std::runtime_error("frame '" + path.string() + "' is " + wxh(t.rgb[0].extent()) + " (WxH), the first frame " + wxh(extent));
            f.target = std::move(t.rgb);
            f.colour = t.colour;
            f.name = path.stem().string();
            if (!observed_dir.empty()) {
                const std::filesystem::path op = std::filesystem::path(observed_dir) / path.filename();
                ImagePlanes o = read_image_planes(op.string(), prodeb_cli::resource_limits().read);
                if (o.rgb[0].extent() != extent)
                    throw std::runtime_error("observed frame '" + op.string() + "' is " + wxh(o.rgb[0].extent()) + " (WxH), its frame " + wxh(extent));
                if (o.colour != t.colour && colour_choice.resolve(t.colour || o.colour) != ColourMode::grey)
                    throw std::runtime_error("frame '" + path.filename().string() + "': the target and its observation differ in colour");
                f.observed = std::move(o.rgb);
                f.colour = f.colour || o.colour;
            }
            return f;
        }
        const std::size_t got = std::fread(raw.data(), 1, frame_bytes, stdin);
        if (std::ferror(stdin)) throw std::runtime_error("cannot read frame " + std::to_string(next + 1) + " from stdin: " + std::strerror(errno));
        if (got == 0 && std::feof(stdin)) return std::nullopt;
        if (got != frame_bytes)
            throw std::runtime_error("stdin ended inside frame " + std::to_string(next + 1) + " (" + std::to_string(got) + " of " +
                                     std::to_string(frame_bytes) + " bytes): is --size/--pix-fmt the stream's?");
        ++next;
        f.colour = rgb24;
        for (std::size_t k = 0; k < 3; ++k) f.target[k] = Image(height, width);
        for (std::size_t i = 0; i < width * height; ++i)
            for (std::size_t k = 0; k < 3; ++k) f.target[k][i] = static_cast<float>(raw[rgb24 ? 3 * i + k : i]) / 255.0f;
        return f;
    };
    prodebnet::Model::Context ctx;
    std::vector<double> compensate_ms;
    std::size_t clamped = 0, out_of_gamut = 0;
    const std::function<Result(Frame&&, std::size_t)> compute = [&](Frame&& f, std::size_t) {
        const ColourMode mode = colour_choice.resolve(f.colour);
        const bool colour = mode != ColourMode::grey;
        if (!f.observed) f.observed = colour ? project_colour(f.target, colour_choice.setup, project) : grey_to_rgb(project(luma_of(f.target), 1.0));
        const auto t0 = std::chrono::steady_clock::now();
        ColourResult r = compensate_colour(mode, f.target, &*f.observed, colour_choice.setup, target_scale,
                                           [&](const Image& t, const Image* o, double) { return model.compensate(t, *o, ctx, precision); });
        compensate_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        clamped += r.clamped;
        out_of_gamut += r.out_of_gamut;
        return Result{std::move(r.projector), colour, std::move(f.name)};
    };
    std::vector<unsigned char> out_raw(frame_bytes);
    const std::function<void(Result&&, std::size_t)> write = [&](Result&& r, std::size_t index) {
        if (folder) {
            prodeb_cli::write_picture((std::filesystem::path(out_dir) / (r.name + ".png")).string(), r.p, r.colour);
            return;
        }
        for (std::size_t i = 0; i < width * height; ++i)
            for (std::size_t k = 0; k < (rgb24 ? 3u : 1u); ++k) {
                const float v = r.p[r.colour ? k : 0][i];
                // P is in [0,1] by every method's contract: anything else is a bug, not a value to clamp.
                if (!(v >= 0.0f && v <= 1.0f)) throw std::runtime_error("P of frame " + std::to_string(index + 1) + " has the value " + std::to_string(v));
                out_raw[rgb24 ? 3 * i + k : i] = static_cast<unsigned char>(std::floor(v * 255.0f + 0.5f));
            }
        errno = 0;
        if (std::fwrite(out_raw.data(), 1, frame_bytes, stdout) != frame_bytes || std::fflush(stdout) != 0)
            throw std::runtime_error("cannot write frame " + std::to_string(index + 1) + " to stdout: " +
                                     (errno != 0 ? std::strerror(errno) : "write error"));
    };
    // A closed stdout (the consumer quit) is then a write error (exit 1) instead of death by SIGPIPE.
    if (!folder) std::signal(SIGPIPE, SIG_IGN);
    const bool tty = ::isatty(2) != 0;
    double last_report = 0.0;
    FramePipelineOptions po;
    po.progress = [&](std::size_t done, double seconds) {
        if (seconds - last_report < (tty ? 0.5 : 10.0)) return;
        last_report = seconds;
        std::fprintf(stderr, "%sprodeb stream: %zu frame%s%s, %.2f frames/s%s", tty ? "\r" : "", done, done == 1 ? "" : "s",
                     folder ? (" of " + std::to_string(files.size())).c_str() : "", static_cast<double>(done) / seconds, tty ? "" : "\n");
        std::fflush(stderr);
    };
    const FramePipelineStats stats = run_frame_pipeline<Frame, Result>(read, compute, write, po);
    if (tty && last_report > 0.0) std::fputc('\n', stderr);
    if (stats.frames == 0) {
        std::fprintf(stderr, "prodeb stream: no frames\n");
        return 0;
    }
    const double mean = eval::mean(compensate_ms), p95 = eval::percentile(compensate_ms, 95.0);
    std::fprintf(stderr,
                 "prodeb stream: %zu frames of %s (WxH) in %.2f s: %.2f frames/s; compensating a frame: mean %.1f ms, 95th percentile %.1f ms "
                 "(ProDebNet C=%zu, %zu thread%s%s)\n",
                 stats.frames, wxh(extent).c_str(), stats.seconds, static_cast<double>(stats.frames) / stats.seconds, mean, p95, model.width(),
                 num_threads(), num_threads() == 1 ? "" : "s", scene ? "; observations simulated from the scene" : "");
    for (const std::string& n : prodeb_cli::colour_result_notes(clamped, out_of_gamut)) std::fprintf(stderr, "prodeb stream: note: %s\n", n.c_str());
    return 0;
}

const prodeb_cli::Registrar reg({"stream", "ProDebNet on a stream of frames (a folder, or raw frames on stdin -> stdout)", usage, run});
}  // namespace cmd_stream
