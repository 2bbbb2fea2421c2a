// SPDX-License-Identifier: MIT
// prodeb — binary PGM (P5) and PPM (P6): a strict header parser and a 16-bit writer.
//
// Header (Netpbm): magic, width, height, maxval as decimal tokens separated by whitespace
// (space, TAB, CR, LF, VT, FF); a '#' starts a comment that runs to the end of the line and
// counts as whitespace; after maxval exactly ONE whitespace character (or a comment ending
// in its newline) precedes the raster. maxval 1..255: one byte per sample; 256..65535: two
// bytes, big-endian. Every sample must be <= maxval. Anything else is an error; the size the
// header claims is checked against the pixel limit and the bytes present before anything is
// allocated. Only the first image of a multi-image file is read (bytes after it are ignored,
// as Netpbm allows).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/io_error.hpp"
#include "prodeb/io/raster.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

inline bool pnm_space(unsigned char c) noexcept { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_digit(unsigned char c) noexcept { return c >= '0' && c <= '9'; }

/// Reads an unsigned decimal token at bytes[pos] (no sign, at most max_value).
inline std::uint64_t read_decimal(std::span<const unsigned char> b, std::size_t& pos, std::uint64_t max_value, const std::string& name,
                                  const char* what) {
    if (pos >= b.size()) fail(name, std::string("truncated header: missing ") + what);
    if (!is_digit(b[pos])) fail(name, std::string("corrupt header: expected a decimal ") + what);
    std::uint64_t v = 0;
    while (pos < b.size() && is_digit(b[pos])) {
        v = v * 10 + (b[pos] - '0');
        if (v > max_value) fail(name, std::string("corrupt header: ") + what + " is absurdly large");
        ++pos;
    }
    return v;
}

/// Skips at least one separator (whitespace or comment); false if none is at pos.
inline bool skip_pnm_separators(std::span<const unsigned char> b, std::size_t& pos) {
    const std::size_t start = pos;
    while (pos < b.size()) {
        if (pnm_space(b[pos])) {
            ++pos;
        } else if (b[pos] == '#') {
            while (pos < b.size() && b[pos] != '\n' && b[pos] != '\r') ++pos;
        } else {
            break;
        }
    }
    return pos > start;
}

inline void pnm_separator(std::span<const unsigned char> b, std::size_t& pos, const std::string& name, const char* after) {
    const bool had = skip_pnm_separators(b, pos);
    if (pos >= b.size()) fail(name, std::string("truncated header after ") + after);
    if (!had) fail(name, std::string("corrupt header: expected whitespace after ") + after);
}

/// Decodes P5/P6; the Raster points into `b`.
inline Raster decode_pnm(std::span<const unsigned char> b, const std::string& name, const ReadOptions& o) {
    if (b.size() < 2 || b[0] != 'P') fail(name, "not a PGM/PPM file");
    if (b[1] != '5' && b[1] != '6') {
        if (b[1] >= '1' && b[1] <= '7')
            fail(name, std::string("unsupported Netpbm variant P") + char(b[1]) + " (only binary P5 PGM and P6 PPM are read)");
        fail(name, "not a PGM/PPM file");
    }
    const std::size_t channels = b[1] == '5' ? 1 : 3;
    std::size_t pos = 2;
    pnm_separator(b, pos, name, "the magic number");
    const std::uint64_t w = read_decimal(b, pos, 0x7fffffff, name, "width");
    pnm_separator(b, pos, name, "the width");
    const std::uint64_t h = read_decimal(b, pos, 0x7fffffff, name, "height");
    pnm_separator(b, pos, name, "the height");
    const std::uint64_t maxval = read_decimal(b, pos, 0xffffff, name, "maxval");
    // Exactly one whitespace character, or a comment through its line end, ends the header.
    if (pos >= b.size()) fail(name, "truncated: no image data after the header");
    if (b[pos] == '#') {
        while (pos < b.size() && b[pos] != '\n' && b[pos] != '\r') ++pos;
        if (pos >= b.size()) fail(name, "truncated: no image data after the header");
        ++pos;
    } else if (pnm_space(b[pos])) {
        ++pos;
    } else {
        fail(name, "corrupt header: expected one whitespace character after maxval");
    }
    if (maxval == 0 || maxval > 65535) fail(name, "corrupt header: maxval " + std::to_string(maxval) + " is not in 1..65535");
    check_pixel_limit(w, h, o, name);
    const std::size_t bps = maxval < 256 ? 1 : 2;
    const std::uint64_t need = w * h * channels * bps;
    if (need > b.size() - pos)
        fail(name, "truncated: the header describes " + std::to_string(w) + "x" + std::to_string(h) + " pixels (" + std::to_string(need) +
                       " bytes of samples) but only " + std::to_string(b.size() - pos) + " bytes follow it");
    Raster r;
    r.height = static_cast<std::size_t>(h);
    r.width = static_cast<std::size_t>(w);
    r.channels = channels;
    r.type = bps == 1 ? SampleType::u8 : SampleType::u16_be;
    r.maxval = static_cast<double>(maxval);
    r.data = b.data() + pos;
    const std::size_t n = static_cast<std::size_t>(w * h * channels);
    if (maxval == 255 || maxval == 65535) return r;  // every stored value is in range
    for (std::size_t i = 0; i < n; ++i) {
        const unsigned v = bps == 1 ? r.data[i] : (unsigned(r.data[2 * i]) << 8) | r.data[2 * i + 1];
        if (v > maxval) {
            const std::size_t px = i / channels;
            fail(name, "corrupt data: sample value " + std::to_string(v) + " exceeds maxval " + std::to_string(maxval) + " at row " +
                           std::to_string(px / r.width) + ", column " + std::to_string(px % r.width));
        }
    }
    return r;
}

/// 16-bit P5 (one plane) or P6 (three planes) from already quantised samples, row-major,
/// interleaved (channels per pixel), big-endian as the format requires.
inline std::vector<unsigned char> encode_pnm16(std::size_t h, std::size_t w, std::size_t channels, const std::vector<std::uint16_t>& q) {
    const std::string header = std::string(channels == 1 ? "P5" : "P6") + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n65535\n";
    std::vector<unsigned char> out(header.begin(), header.end());
    out.reserve(header.size() + q.size() * 2);
    for (std::uint16_t v : q) {
        out.push_back(static_cast<unsigned char>(v >> 8));
        out.push_back(static_cast<unsigned char>(v & 0xff));
    }
    return out;
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
