// SPDX-License-Identifier: MIT
// prodeb — decimal numbers in text (option values, lists such as "64,128,192").
//
// std::strtod also reads hexadecimal ("0x10" is 16), "inf", "nan" and leading spaces; a value
// written that way is almost always a typo or a value from the wrong place, so the parsers of
// option values and lists take only what this accepts: an optional sign, digits with an optional
// decimal point, an optional exponent ("-1.5", "+2", ".5", "3e-4"), and a finite result.
#pragma once

#include "prodeb/config.hpp"

#include <charconv>
#include <cmath>
#include <optional>
#include <string_view>
#include <system_error>

PRODEB_BEGIN_NAMESPACE

/// `text` as a finite decimal number; nullopt for anything else (empty, hexadecimal, inf, nan,
/// spaces, trailing characters, out of double's range).
inline std::optional<double> parse_decimal(std::string_view text) {
    const char* first = text.data();
    const char* const last = text.data() + text.size();
    if (last - first > 1 && *first == '+' && first[1] != '-') ++first;  // from_chars takes '-' but not '+'
    // from_chars also reads "inf" and "nan": the text must start like a number.
    if (first == last || !((*first >= '0' && *first <= '9') || *first == '.' || *first == '-')) return std::nullopt;
    if (*first == '-' && (first + 1 == last || !((first[1] >= '0' && first[1] <= '9') || first[1] == '.'))) return std::nullopt;
    double value = 0.0;
    const auto [end, ec] = std::from_chars(first, last, value, std::chars_format::general);
    if (ec != std::errc() || end != last || !std::isfinite(value)) return std::nullopt;
    return value;
}

PRODEB_END_NAMESPACE
