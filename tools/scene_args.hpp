// SPDX-License-Identifier: MIT
// prodeb CLI — the options that describe a scene's forward model F (docs/design.md §7), shared by every
// command that builds F (project, baseline, calibrate, compensate, ...):
//
//     --depth D [--focus H] [--blur-gain G] [--atten-gain L]     F from a depth map, or
//     --sigma-map S --atten-map A                                F from its two maps
//
// Use in two steps so that every usage error (exit 2) is found before any file is read:
//
//     prodeb_cli::Args args(argv, prodeb_cli::with_scene_options({"image", "out"}), {});
//     const prodeb_cli::SceneOptions so = prodeb_cli::parse_scene_options(args);   // UsageError
//     ... read the command's own inputs ...
//     const prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(so, image.extent(), path);
//     const prodeb::ForwardModel F = maps.forward_model();
//
// Rules: exactly one of --depth and --sigma-map; --sigma-map needs --atten-map and the other way
// round; --focus, --blur-gain and --atten-gain only go with --depth (with maps they would be
// ignored, so they are refused); --focus in [0, 255], default the depth map's median;
// --blur-gain and --atten-gain as parse_blur_gain / parse_atten_gain below. --target-scale (for
// commands that scale the target) is separate: with_target_scale_option / parse_target_scale.
//
// The forward model's three parameters have one rule each, here, for every command (also `prodeb
// train` and `prodeb eval`, which take them without a depth file):
//   --blur-gain G    λg·255, σ = G/255·|D − h| px: finite, in [0, max_blur_sigma = 1000], default 3;
//   --atten-gain L   λi in Ri = L·D/255 + 1: finite and > −1, so that Ri > 0 for every D in
//                    [0, 255] (a = 1/Ri² stays finite), default 0.15;
//   --target-scale S s in T' = s·T: finite, in (0, 1e6] (max_target_scale), default 1/1.15².
// Runtime errors (exit 1, std::runtime_error naming the file): unreadable files, depth values
// outside [0, 255], maps whose size differs from the command's image; invalid σ (negative, NaN) or
// attenuation (≤ 0) values are reported by the forward model (std::domain_error).
#pragma once

#include "command.hpp"

#include <prodeb/image.hpp>
#include <prodeb/io/image_io.hpp>
#include <prodeb/scene/depth_sources.hpp>
#include <prodeb/scene/forward_model.hpp>
#include <prodeb/scene/maps.hpp>

#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace prodeb_cli {

/// The valued options parse_scene_options reads.
inline std::set<std::string> scene_option_names() { return {"depth", "focus", "blur-gain", "atten-gain", "sigma-map", "atten-map"}; }

/// A command's own valued options plus the scene options.
inline std::set<std::string> with_scene_options(std::set<std::string> own) {
    for (const std::string& s : scene_option_names()) own.insert(s);
    return own;
}
/// Adds --target-scale to a set of option names.
inline std::set<std::string> with_target_scale_option(std::set<std::string> own) {
    own.insert("target-scale");
    return own;
}

/// An extent as W×H ("320x192"), the order image sizes are usually given in and --size takes.
inline std::string wxh(prodeb::Extent e) { return std::to_string(e.w) + "x" + std::to_string(e.h); }

namespace scene_args_detail {
inline void require_extent(const prodeb::Image& m, prodeb::Extent e, const std::string& what, const std::string& path, const std::string& for_what) {
    if (m.extent() != e)
        throw std::runtime_error("prodeb: " + what + " '" + path + "' is " + wxh(m.extent()) + " (WxH) but " + for_what + " is " + wxh(e));
}
inline std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}
}  // namespace scene_args_detail

// ---- the forward model's parameters: one rule and one help text each ----

/// --blur-gain G: λg·255, the blur σ in px at |D − h| = 255; finite, in [0, max_blur_sigma].
inline double parse_blur_gain(const Args& args) { return args.number("blur-gain", prodeb::SceneParams{}.blur_gain, 0.0, prodeb::max_blur_sigma); }

/// --atten-gain L: λi in Ri = L·D/255 + 1; finite and > −1 (Ri > 0 for every D in [0, 255]).
inline double parse_atten_gain(const Args& args) {
    const double l = args.number("atten-gain", prodeb::SceneParams{}.atten_gain);
    if (!(l > -1.0)) throw UsageError("option --atten-gain: '" + *args.get("atten-gain") + "' must be > -1 (so that Ri = L*D/255 + 1 stays positive)");
    return l;
}

/// The largest --target-scale (any finite s > 0 is a valid forward model; this only catches typos).
inline constexpr double max_target_scale = 1e6;

/// --target-scale S: s in T' = s·T; finite, in (0, max_target_scale] (default 1/1.15²); UsageError
/// otherwise.
inline double parse_target_scale(const Args& args) {
    const double s = args.number("target-scale", prodeb::SceneParams{}.target_scale, 0.0, max_target_scale);
    if (!(s > 0.0)) throw UsageError("option --target-scale: '" + *args.get("target-scale") + "' must be > 0 (T' = S*T)");
    return s;
}

/// Help lines of the three parameters (`indent` before the option, its text from `column`), for
/// every usage text that has them.
inline std::string blur_gain_help(std::size_t column, const std::string& indent = "") {
    return option_line(indent + "--blur-gain G", "lambda_g*255, the blur sigma in px at |D-h| = 255: in [0, " + scene_args_detail::number(prodeb::max_blur_sigma) +
                           "] (default " + scene_args_detail::number(prodeb::SceneParams{}.blur_gain) + ")",
                       column);
}
inline std::string atten_gain_help(std::size_t column, const std::string& indent = "") {
    return option_line(indent + "--atten-gain L", "lambda_i in Ri = L*D/255 + 1, a = 1/Ri^2: > -1, so that Ri > 0 (default " +
                           scene_args_detail::number(prodeb::SceneParams{}.atten_gain) + ")",
                       column);
}
inline std::string target_scale_help(std::size_t column, const std::string& indent = "") {
    return option_line(indent + "--target-scale S", "T' = S*T, S in (0, " + std::to_string(static_cast<long long>(max_target_scale)) + "] (default 1/1.15^2 = " + scene_args_detail::number(prodeb::SceneParams{}.target_scale) + ")",
                       column);
}

/// Help text for the scene options (for a command's usage string).
inline std::string scene_options_help() {
    return "scene (exactly one of):\n"
           "  --depth D          depth map (8/16-bit image: value/maxval*255; PFM: as stored, in [0,255])\n"
           "    --focus H        focus h in [0,255] (default: the depth map's median)\n" +
           blur_gain_help(21, "  ") + atten_gain_help(21, "  ") +
           "  --sigma-map S --atten-map A\n"
           "                     the forward model's maps: sigma in px and the factor a = 1/Ri^2 (use PFM;\n"
           "                     an 8/16-bit file is read as value/maxval)\n";
}

struct SceneOptions {
    enum class Source { depth, maps };
    Source source = Source::depth;
    std::string depth_path, sigma_path, atten_path;
    std::optional<double> focus;  ///< unset: the depth map's median
    prodeb::SceneParams params;   ///< blur_gain and atten_gain from the options
};

/// Checks the scene options; throws UsageError and reads no file.
inline SceneOptions parse_scene_options(const Args& args) {
    SceneOptions o;
    const bool depth = args.has("depth"), sigma = args.has("sigma-map"), atten = args.has("atten-map");
    if (depth && (sigma || atten)) throw UsageError("give either --depth or --sigma-map/--atten-map, not both");
    if (!depth && !sigma && !atten) throw UsageError("missing the scene: give --depth D, or --sigma-map S and --atten-map A");
    if (depth) {
        o.source = SceneOptions::Source::depth;
        o.depth_path = args.required("depth");
        if (args.has("focus")) o.focus = args.number("focus", 0.0, 0.0, 255.0);
        o.params.blur_gain = parse_blur_gain(args);
        o.params.atten_gain = parse_atten_gain(args);
        return o;
    }
    if (!sigma) throw UsageError("--atten-map needs --sigma-map");
    if (!atten) throw UsageError("--sigma-map needs --atten-map");
    for (const char* n : {"focus", "blur-gain", "atten-gain"})
        if (args.has(n)) throw UsageError(std::string("option --") + n + " goes with --depth; --sigma-map/--atten-map already fix the scene");
    o.source = SceneOptions::Source::maps;
    o.sigma_path = args.required("sigma-map");
    o.atten_path = args.required("atten-map");
    return o;
}

/// The forward model's maps, read and checked.
struct SceneMaps {
    prodeb::Image sigma, attenuation;
    std::optional<double> focus;  ///< the focus used (depth source only)
    std::string description;      ///< one line for logs, e.g. "depth 'd.png', focus 127.5 (median)"

    /// The exact forward model (checks σ and a; std::domain_error naming the problem).
    prodeb::ForwardModel forward_model() const { return prodeb::ForwardModel(sigma, attenuation); }
};

/// Reads the scene's files and builds σ-map and a; every map must be `expected` (the size of
/// `expected_what`, e.g. "image 'x.png'"). std::runtime_error for I/O problems and size
/// mismatches, std::domain_error for NaN/Inf data.
inline SceneMaps load_scene_maps(const SceneOptions& o, prodeb::Extent expected, const std::string& expected_what) {
    SceneMaps m;
    if (o.source == SceneOptions::Source::depth) {
        // A colour picture given as --depth is refused (in a --depths folder its luma is used).
        const prodeb::Image depth = prodeb::load_depth_map(o.depth_path, prodeb_cli::resource_limits().read, prodeb::ColourDepth::refuse);
        scene_args_detail::require_extent(depth, expected, "depth map", o.depth_path, expected_what);
        const double h = o.focus ? *o.focus : prodeb::median(depth);
        m.sigma = prodeb::sigma_map_from_depth(depth, h, o.params);
        m.attenuation = prodeb::attenuation_from_depth(depth, o.params);
        m.focus = h;
        m.description = "depth '" + o.depth_path + "', focus " + scene_args_detail::number(h) + (o.focus ? "" : " (median)") + ", blur gain " +
                        scene_args_detail::number(o.params.blur_gain) + ", atten gain " + scene_args_detail::number(o.params.atten_gain);
    } else {
        m.sigma = prodeb::read_image(o.sigma_path, prodeb_cli::resource_limits().read);
        scene_args_detail::require_extent(m.sigma, expected, "sigma map", o.sigma_path, expected_what);
        m.attenuation = prodeb::read_image(o.atten_path, prodeb_cli::resource_limits().read);
        scene_args_detail::require_extent(m.attenuation, expected, "attenuation map", o.atten_path, expected_what);
        m.description = "sigma map '" + o.sigma_path + "', attenuation map '" + o.atten_path + "'";
    }
    return m;
}

/// parse_scene_options + load_scene_maps + forward_model in one call (for commands that read no
/// other file before the scene).
inline prodeb::ForwardModel forward_model_from_args(const Args& args, prodeb::Extent expected, const std::string& expected_what) {
    return load_scene_maps(parse_scene_options(args), expected, expected_what).forward_model();
}

}  // namespace prodeb_cli
