// SPDX-License-Identifier: MIT
// prodeb — PFM (portable float map): a strict parser and the standard writer.
//
// Layout: "Pf" (grey) or "PF" (RGB), whitespace, width, whitespace, height, whitespace, a
// decimal scale, exactly ONE whitespace character, then width·height·channels float32
// samples with rows stored bottom to top. A negative scale means little-endian samples, a
// positive one big-endian (the format's rule, so a negative scale is not an error); its
// magnitude is ignored (values are taken as stored), but a scale that is zero, longer than 64
// characters or not a finite float32 (beyond ±3.4e38, or so small it underflows) is an error:
// no writer produces one. PFM has no comments, and the file must end right after the samples.
// prodeb writes "Pf\n<w> <h>\n-1\n" + little-endian samples, bottom row first.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/io_error.hpp"
#include "prodeb/io/pnm.hpp"
#include "prodeb/io/raster.hpp"

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

inline void pfm_space(std::span<const unsigned char> b, std::size_t& pos, const std::string& name, const char* after) {
    const std::size_t start = pos;
    while (pos < b.size() && pnm_space(b[pos])) ++pos;
    if (pos >= b.size()) fail(name, std::string("truncated header after ") + after);
    if (pos == start) fail(name, std::string("corrupt header: expected whitespace after ") + after);
}

/// Parses the scale token [+-]digits[.digits][(e|E)[+-]digits] and returns its sign
/// (-1 or +1); zero is an error. Parsed by hand: locale-independent and needs only the sign.
inline int pfm_scale_sign(std::span<const unsigned char> b, std::size_t& pos, const std::string& name) {
    const std::size_t start = pos;
    int sign = 1;
    if (pos < b.size() && (b[pos] == '+' || b[pos] == '-')) sign = b[pos++] == '-' ? -1 : 1;
    bool digits = false, nonzero = false;
    while (pos < b.size() && is_digit(b[pos])) { digits = true; nonzero |= b[pos++] != '0'; }
    if (pos < b.size() && b[pos] == '.') {
        ++pos;
        while (pos < b.size() && is_digit(b[pos])) { digits = true; nonzero |= b[pos++] != '0'; }
    }
    if (!digits) fail(name, "corrupt header: the scale is not a decimal number");
    if (pos < b.size() && (b[pos] == 'e' || b[pos] == 'E')) {
        ++pos;
        if (pos < b.size() && (b[pos] == '+' || b[pos] == '-')) ++pos;
        if (pos >= b.size() || !is_digit(b[pos])) fail(name, "corrupt header: the scale has a malformed exponent");
        while (pos < b.size() && is_digit(b[pos])) ++pos;
    }
    if (!nonzero) fail(name, "corrupt header: the scale is zero (its sign gives the byte order)");
    constexpr std::size_t max_scale_chars = 64;
    if (pos - start > max_scale_chars)
        fail(name, "corrupt header: the scale is " + std::to_string(pos - start) + " characters long (at most " +
                       std::to_string(max_scale_chars) + ")");
    const char* first = reinterpret_cast<const char*>(b.data() + start);
    if (*first == '+') ++first;  // from_chars takes '-' but not '+'
    double magnitude = 0;
    const auto parsed = std::from_chars(first, reinterpret_cast<const char*>(b.data() + pos), magnitude);
    if (parsed.ec != std::errc() || !(std::abs(magnitude) <= double(std::numeric_limits<float>::max())) ||
        std::abs(magnitude) < double(std::numeric_limits<float>::denorm_min()))
        fail(name, "corrupt header: the scale " + std::string(reinterpret_cast<const char*>(b.data() + start), pos - start) +
                       " is not a finite, non-zero float32");
    return sign;
}

/// Decodes Pf/PF; the Raster points into `b`.
inline Raster decode_pfm(std::span<const unsigned char> b, const std::string& name, const ReadOptions& o) {
    if (b.size() < 2 || b[0] != 'P' || (b[1] != 'f' && b[1] != 'F')) fail(name, "not a PFM file");
    const std::size_t channels = b[1] == 'f' ? 1 : 3;
    std::size_t pos = 2;
    pfm_space(b, pos, name, "the magic number");
    const std::uint64_t w = read_decimal(b, pos, 0x7fffffff, name, "width");
    pfm_space(b, pos, name, "the width");
    const std::uint64_t h = read_decimal(b, pos, 0x7fffffff, name, "height");
    pfm_space(b, pos, name, "the height");
    const int sign = pfm_scale_sign(b, pos, name);
    if (pos >= b.size()) fail(name, "truncated: no image data after the header");
    if (!pnm_space(b[pos])) fail(name, "corrupt header: expected one whitespace character after the scale");
    ++pos;
    check_pixel_limit(w, h, o, name);
    const std::uint64_t need = w * h * channels * 4;
    const std::uint64_t have = b.size() - pos;
    if (need > have)
        fail(name, "truncated: the header describes " + std::to_string(w) + "x" + std::to_string(h) + " pixels (" + std::to_string(need) +
                       " bytes of samples) but only " + std::to_string(have) + " bytes follow it");
    if (need < have)
        fail(name, "corrupt: " + std::to_string(have - need) + " bytes after the " + std::to_string(w) + "x" + std::to_string(h) +
                       " samples the header describes");
    Raster r;
    r.height = static_cast<std::size_t>(h);
    r.width = static_cast<std::size_t>(w);
    r.channels = channels;
    r.type = sign < 0 ? SampleType::f32_le : SampleType::f32_be;
    r.maxval = 1;
    r.bottom_up = true;
    r.data = b.data() + pos;
    return r;
}

/// PFM from float samples, row-major top to bottom, interleaved (1 or 3 per pixel); written
/// little-endian (scale -1) with the bottom row first.
inline std::vector<unsigned char> encode_pfm(std::size_t h, std::size_t w, std::size_t channels, const std::vector<float>& v) {
    const std::string header = std::string(channels == 1 ? "Pf" : "PF") + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n-1\n";
    std::vector<unsigned char> out(header.begin(), header.end());
    const std::size_t row = w * channels;
    out.resize(header.size() + v.size() * 4);
    unsigned char* p = out.data() + header.size();
    const bool swap = !host_is_little_endian();
    for (std::size_t y = h; y-- > 0;) {
        for (std::size_t i = 0; i < row; ++i, p += 4) {
            std::memcpy(p, &v[y * row + i], 4);
            if (swap) {
                std::swap(p[0], p[3]);
                std::swap(p[1], p[2]);
            }
        }
    }
    return out;
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
