// SPDX-License-Identifier: MIT
// prodeb — colour modes (docs/design.md §8): how a colour picture is compensated.
//
//   grey         the luma (Rec. 601) of the input, one grey P (the paper's setting)
//   luma         compensate Y, keep the target's chroma (Cb, Cr): one pass, a colour P
//   per-channel  R, G and B compensated one by one (after undoing the colour mixing): three passes
#pragma once

#include "prodeb/config.hpp"

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>

PRODEB_BEGIN_NAMESPACE

enum class ColourMode { grey, luma, per_channel };

inline constexpr std::array<ColourMode, 3> all_colour_modes{ColourMode::grey, ColourMode::luma, ColourMode::per_channel};

inline constexpr std::string_view to_string(ColourMode m) noexcept {
    switch (m) {
        case ColourMode::grey: return "grey";
        case ColourMode::luma: return "luma";
        case ColourMode::per_channel: return "per-channel";
    }
    return "?";
}

/// "grey", "luma" or "per-channel"; std::invalid_argument naming the accepted names otherwise.
inline ColourMode parse_colour_mode(std::string_view name) {
    for (ColourMode m : all_colour_modes)
        if (name == to_string(m)) return m;
    throw std::invalid_argument("prodeb: unknown colour mode '" + std::string(name) + "' (grey, luma, per-channel)");
}

PRODEB_END_NAMESPACE
