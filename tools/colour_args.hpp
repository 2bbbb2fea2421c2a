// SPDX-License-Identifier: MIT
// prodeb CLI — colour (docs/design.md §8), shared by project, compensate, baseline, demo and eval:
//
//     --colour MODE          auto (image commands' default: per-channel for a colour input, grey for
//                            a grey one), grey, luma or per-channel
//     --colour-mixing M      the projector→camera mixing matrix, 9 numbers row by row (camera
//                            channel, projector channel), e.g. 0.9,0.08,0.02,...; identity by default
//     --channel-blur R,G,B   per-channel blur scale (chromatic defocus): σ_k = s_k·σ; 1,1,1 by default
//
// The options, their checks and their help lines are written once, here.
#pragma once

#include "command.hpp"

#include <prodeb/colour/colour_compensation.hpp>
#include <prodeb/colour/colour_mode.hpp>
#include <prodeb/io/image_io.hpp>

#include <array>
#include <cstdlib>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace prodeb_cli {

inline std::set<std::string> with_colour_options(std::set<std::string> own) {
    own.insert({"colour", "colour-mixing", "channel-blur"});
    return own;
}

/// The help lines of --colour-mixing and --channel-blur, text from `column`.
inline std::string colour_setup_help(std::size_t column) {
    return option_line("--colour-mixing M", "projector->camera colour mixing, 9 numbers row by row (default identity)", column) +
           option_line("--channel-blur R,G,B", "per-channel blur scale, sigma_k = s_k*sigma, each in [0, 16] (default 1,1,1)", column);
}

/// The help lines of the image commands' colour options (--colour defaults to auto).
inline std::string colour_options_help(std::size_t column) {
    return option_line("--colour MODE", "auto (default: per-channel for a colour input, grey for a grey one), grey, luma or per-channel",
                       column) +
           colour_setup_help(column);
}

/// What the colour options ask for: a mode (nullopt: auto) and the colour setup.
struct ColourChoice {
    std::optional<prodeb::ColourMode> mode;
    prodeb::ColourSetup setup;

    /// The mode for inputs that are (`colour_input`) or are not colour. Auto: per-channel for colour
    /// input or a non-trivial setup (mixing / per-channel blur need colour), grey otherwise.
    prodeb::ColourMode resolve(bool colour_input) const {
        if (mode) return *mode;
        return colour_input || !setup.is_trivial() ? prodeb::ColourMode::per_channel : prodeb::ColourMode::grey;
    }
};

namespace colour_args_detail {
template <std::size_t N>
std::array<double, N> numbers(const std::string& text, const std::string& option, const char* what) {
    const std::vector<std::string> parts = split_list(text, option);
    if (parts.size() != N)
        throw UsageError("option --" + option + ": " + what + ": expected " + std::to_string(N) + " comma-separated numbers, got " +
                         std::to_string(parts.size()));
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
        const std::optional<double> v = prodeb::parse_decimal(parts[i]);
        if (!v) throw UsageError("option --" + option + ": '" + parts[i] + "' is not a finite decimal number");
        out[i] = *v;
    }
    return out;
}
}  // namespace colour_args_detail

/// Parses --colour-mixing and --channel-blur; UsageError for a bad value or a singular or
/// ill-conditioned matrix.
inline prodeb::ColourSetup parse_colour_setup(const Args& args) {
    prodeb::ColourSetup setup;
    if (const auto m = args.get("colour-mixing")) {
        try {
            setup.mixing = prodeb::ColourMixing(colour_args_detail::numbers<9>(*m, "colour-mixing", "a 3x3 matrix"));
        } catch (const std::invalid_argument& e) {
            throw UsageError("option --colour-mixing: " + bare(e));
        }
    }
    if (const auto s = args.get("channel-blur")) {
        setup.blur_scale = colour_args_detail::numbers<3>(*s, "channel-blur", "one scale per channel");
        try {
            setup.validate();
        } catch (const std::invalid_argument& e) {
            throw UsageError("option --channel-blur: " + bare(e));
        }
    }
    return setup;
}

/// One colour mode's name as a --colour value; UsageError naming the accepted ones (`extra`: e.g. "auto, ").
inline prodeb::ColourMode parse_colour_mode_option(const std::string& name, const std::string& extra = "") {
    try {
        return prodeb::parse_colour_mode(name);
    } catch (const std::invalid_argument&) {
        throw UsageError("option --colour: unknown mode '" + name + "' (" + extra + "grey, luma, per-channel)");
    }
}

/// What a colour compensation had to clip, as notes for stderr (none when nothing was).
inline std::vector<std::string> colour_result_notes(std::size_t clamped, std::size_t out_of_gamut) {
    std::vector<std::string> notes;
    if (clamped > 0) notes.push_back(std::to_string(clamped) + " values of P clamped into [0,1] (luma mode: the target's chroma)");
    if (out_of_gamut > 0)
        notes.push_back(std::to_string(out_of_gamut) + " values of M^-1 T outside [0,1] (colours outside the projector's gamut) clipped");
    return notes;
}

/// Parses --colour (one mode, or auto) and the setup; UsageError also for mixing / per-channel blur
/// with --colour grey.
inline ColourChoice parse_colour_choice(const Args& args) {
    ColourChoice c;
    if (const auto m = args.get("colour"); m && *m != "auto") c.mode = parse_colour_mode_option(*m, "auto, ");
    c.setup = parse_colour_setup(args);
    if (c.mode == prodeb::ColourMode::grey && !c.setup.is_trivial())
        throw UsageError("--colour-mixing and --channel-blur need --colour luma or per-channel (a grey P cannot undo them)");
    return c;
}

/// The output path's extension must suit a grey or colour result: .png, .pgm (grey), .ppm, .pfm.
/// UsageError before anything is computed otherwise.
inline void require_picture_extension(const std::string& path, const std::string& option) {
    const std::string e = prodeb::lower_extension(path);
    if (e != ".png" && e != ".pgm" && e != ".ppm" && e != ".pfm")
        throw UsageError("option --" + option + ": '" + path + "': unknown image extension '" + e + "' (use .png, .pgm, .ppm or .pfm)");
}

/// A colour result cannot go to a .pgm file: std::runtime_error naming the option (checked once
/// the inputs, and so the mode, are known; before the work).
inline void check_picture_extension(const std::string& path, bool colour, const std::string& option) {
    if (colour && prodeb::lower_extension(path) == ".pgm")
        throw std::runtime_error("--" + option + " '" + path + "': the result is colour, which a .pgm cannot hold (use .png, .ppm or .pfm, or --colour grey)");
}

/// Writes a grey (plane 0) or colour result by extension, atomically; a grey result to .ppm is
/// written as three equal planes.
inline void write_picture(const std::string& path, const prodeb::RgbImage& p, bool colour, const prodeb::WriteOptions& o = {}) {
    check_picture_extension(path, colour, "out");
    if (colour || prodeb::lower_extension(path) == ".ppm") {
        prodeb::write_image_rgb(path, p, o);
    } else {
        prodeb::write_image(path, p[0], o);
    }
}

}  // namespace prodeb_cli
