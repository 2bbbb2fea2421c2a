// SPDX-License-Identifier: MIT
// prodeb — structural checks of PNG, JPEG and BMP files, run before stb decodes them.
//
// stb_image is lenient: it reads missing bytes as zeros (a truncated BMP or JPEG decodes
// "successfully"), ignores PNG checksums, and allocates the size a header claims before it
// looks at the data. These checks turn those cases into errors naming the file:
//  - PNG: every chunk complete, CRC of every critical chunk verified (as libpng does),
//    IHDR first, IDAT present, IEND reached; and the pixels the header claims must fit in
//    what the compressed data can expand to (deflate expands at most 1032:1).
//  - JPEG: every marker segment complete, Huffman tables well-formed, a scan (SOS) and the
//    end-of-image marker present; and the pixels claimed must be codable in the file's size (a valid JPEG spends at least one bit
//    per 8x8 block, i.e. 512 pixels per byte; 4096 is allowed).
//  - BMP: header complete, sizes sane, and all uncompressed pixel rows present.
// Size limits (ReadOptions) are checked here too, before any allocation.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/io_error.hpp"
#include "prodeb/io/raster.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

inline constexpr std::uint64_t stb_max_dimension = std::uint64_t(1) << 24;  // stb_image's own per-side limit

inline std::uint32_t be32(const unsigned char* p) noexcept {
    return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}
inline std::uint32_t le32(const unsigned char* p) noexcept {
    return (std::uint32_t(p[3]) << 24) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[1]) << 8) | std::uint32_t(p[0]);
}
inline std::uint32_t le16(const unsigned char* p) noexcept { return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8); }

inline constexpr std::array<std::uint32_t, 256> crc32_table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
        std::uint32_t c = n;
        for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
        t[n] = c;
    }
    return t;
}();

/// CRC-32 as PNG (and zlib) define it.
inline std::uint32_t crc32(const unsigned char* p, std::size_t n) noexcept {
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 0; i < n; ++i) c = crc32_table[(c ^ p[i]) & 0xff] ^ (c >> 8);
    return c ^ 0xffffffffu;
}

inline void check_pixel_count(std::uint64_t w, std::uint64_t h, const ReadOptions& o, const std::string& name) {
    check_pixel_limit(w, h, o, name);
    if (w > stb_max_dimension || h > stb_max_dimension)
        fail(name, "image of " + std::to_string(w) + "x" + std::to_string(h) + " pixels exceeds the decoder's limit of " +
                       std::to_string(stb_max_dimension) + " pixels per side");
}

inline bool is_png(std::span<const unsigned char> b) noexcept {
    static constexpr unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (b.size() < 8) return false;
    for (int i = 0; i < 8; ++i)
        if (b[i] != sig[i]) return false;
    return true;
}

inline void check_png(std::span<const unsigned char> b, const std::string& name, const ReadOptions& o) {
    if (!is_png(b)) fail(name, "not a PNG file");
    std::size_t pos = 8;
    std::uint64_t w = 0, h = 0, idat = 0;
    unsigned depth = 0, colour = 0;
    for (bool first = true;; first = false) {
        if (b.size() - pos < 12) fail(name, "truncated PNG: the file ends at byte " + std::to_string(b.size()) + " before the IEND chunk");
        const std::uint32_t len = be32(&b[pos]);
        const unsigned char* type = &b[pos + 4];
        const std::string tname(reinterpret_cast<const char*>(type), 4);
        if (len > 0x7fffffffu) fail(name, "corrupt PNG: chunk length " + std::to_string(len) + " at byte " + std::to_string(pos));
        if (len > b.size() - pos - 12)
            fail(name, "truncated PNG: chunk at byte " + std::to_string(pos) + " needs " + std::to_string(len + 12) + " bytes, only " +
                           std::to_string(b.size() - pos) + " remain");
        const bool critical = (type[0] & 0x20) == 0;
        if (critical && crc32(type, std::size_t(len) + 4) != be32(type + 4 + len))
            fail(name, "corrupt PNG: checksum mismatch in chunk at byte " + std::to_string(pos));
        const bool is_ihdr = tname == "IHDR";
        if (first != is_ihdr) fail(name, "corrupt PNG: IHDR is not the first chunk");
        if (is_ihdr) {
            if (len != 13) fail(name, "corrupt PNG: IHDR has length " + std::to_string(len));
            w = be32(type + 4);
            h = be32(type + 8);
            depth = type[12];
            colour = type[13];
            check_pixel_count(w, h, o, name);
        } else if (tname == "IDAT") {
            idat += len;
        } else if (tname == "IEND") {
            break;
        }
        pos += std::size_t(len) + 12;
    }
    if (idat == 0) fail(name, "corrupt PNG: no image data (IDAT chunk)");
    unsigned channels = 0;
    switch (colour) {
        case 0: channels = 1; break;
        case 2: channels = 3; break;
        case 3: channels = 1; break;
        case 4: channels = 2; break;
        case 6: channels = 4; break;
        default: fail(name, "corrupt PNG: colour type " + std::to_string(colour));
    }
    if (depth != 1 && depth != 2 && depth != 4 && depth != 8 && depth != 16) fail(name, "corrupt PNG: bit depth " + std::to_string(depth));
    // Every pixel's bits are in the inflated data (whatever the interlacing and filtering).
    const std::uint64_t min_inflated = (w * h * channels * depth + 7) / 8;
    if (min_inflated > 1032 * idat + 4096)
        fail(name, "corrupt PNG: the header describes " + std::to_string(w) + "x" + std::to_string(h) + " pixels, more than " +
                       std::to_string(idat) + " bytes of compressed data can hold");
}

inline bool is_jpeg(std::span<const unsigned char> b) noexcept { return b.size() >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff; }

/// Walks every marker: segments by their lengths (so data inside them, such as an EXIF
/// thumbnail, is skipped), entropy-coded data after each scan up to the next marker, until
/// the end-of-image marker. Huffman tables (DHT) are validated here because stb 2.27 does
/// not bound their code count (more than 256 codes overruns its tables).
inline void check_jpeg(std::span<const unsigned char> b, const std::string& name) {
    if (!is_jpeg(b)) fail(name, "not a JPEG file");
    const std::size_t n = b.size();
    std::size_t pos = 2;
    bool scanned = false;  // a scan (SOS) was seen: entropy-coded data may precede a marker
    // Huffman tables defined so far (bit th of [tc]: class DC 0 / AC 1, slot 0-3) and the frame's
    // kind: a scan must use only defined tables (stb_image 2.27 decodes with whatever its
    // uninitialised tables hold otherwise, and failed its assertion on such a file: tests/fuzz/).
    unsigned defined[2] = {0, 0};
    bool progressive = false;
    std::size_t scans = 0;
    for (;;) {
        if (scanned) {  // skip entropy-coded data: FF 00 is a stuffed byte, FF D0..D7 a restart
            while (pos + 1 < n && !(b[pos] == 0xff && b[pos + 1] != 0x00 && b[pos + 1] != 0xff && (b[pos + 1] < 0xd0 || b[pos + 1] > 0xd7))) ++pos;
            if (pos + 1 >= n) fail(name, "truncated JPEG: no end-of-image marker");
        }
        if (pos >= n) fail(name, "truncated JPEG: the file ends before the first scan");
        if (b[pos] != 0xff) fail(name, "corrupt JPEG: expected a marker at byte " + std::to_string(pos));
        while (pos < n && b[pos] == 0xff) ++pos;  // fill bytes
        if (pos >= n) fail(name, "truncated JPEG: the file ends inside a marker");
        const unsigned m = b[pos++];
        if (m == 0xd9) {
            if (!scanned) fail(name, "corrupt JPEG: end of image before any scan");
            return;
        }
        if (m == 0x00) fail(name, "corrupt JPEG: expected a marker at byte " + std::to_string(pos - 2));
        if (m == 0x01 || (m >= 0xd0 && m <= 0xd7)) continue;  // markers without a segment
        if (n - pos < 2) fail(name, "truncated JPEG: the file ends inside a marker segment");
        const std::size_t len = (std::size_t(b[pos]) << 8) | b[pos + 1];
        if (len < 2) fail(name, "corrupt JPEG: marker segment of length " + std::to_string(len) + " at byte " + std::to_string(pos));
        if (len > n - pos) fail(name, "truncated JPEG: the file ends inside a marker segment");
        if (m == 0xc4) {  // DHT: tables of 1 + 16 + count bytes, count <= 256
            std::size_t t = pos + 2;
            const std::size_t end = pos + len;
            while (t < end) {
                if (end - t < 17) fail(name, "corrupt JPEG: malformed Huffman table");
                std::size_t count = 0;
                for (std::size_t i = 1; i <= 16; ++i) count += b[t + i];
                if (count > 256 || end - t - 17 < count)
                    fail(name, "corrupt JPEG: malformed Huffman table (" + std::to_string(count) + " codes)");
                const unsigned tc = b[t] >> 4, th = b[t] & 15u;
                if (tc > 1 || th > 3) fail(name, "corrupt JPEG: Huffman table of class " + std::to_string(tc) + ", slot " + std::to_string(th));
                defined[tc] |= 1u << th;
                t += 17 + count;
            }
        }
        if (m == 0xc2) progressive = true;
        if (m == 0xda) {  // SOS: Ns, Ns × (component, DC table << 4 | AC table), Ss, Se, Ah << 4 | Al
            ++scans;
            const std::size_t ns = len >= 3 ? b[pos + 2] : 0;
            if (ns < 1 || ns > 4 || len != 6 + 2 * ns) fail(name, "corrupt JPEG: malformed scan header (scan " + std::to_string(scans) + ")");
            const unsigned ss = b[pos + 3 + 2 * ns], ah = b[pos + 5 + 2 * ns] >> 4;
            const bool uses_dc = !progressive || (ss == 0 && ah == 0), uses_ac = !progressive || ss > 0;
            for (std::size_t c = 0; c < ns; ++c) {
                const unsigned td = b[pos + 4 + 2 * c] >> 4, ta = b[pos + 4 + 2 * c] & 15u;
                auto need = [&](bool used, unsigned cls, unsigned slot) {
                    if (!used) return;
                    if (slot > 3 || !(defined[cls] >> slot & 1u))
                        fail(name, "corrupt JPEG: scan " + std::to_string(scans) + " uses Huffman table " + (cls == 0 ? "DC " : "AC ") +
                                       std::to_string(slot) + ", which no DHT segment before it defines");
                };
                need(uses_dc, 0, td);
                need(uses_ac, 1, ta);
            }
        }
        pos += len;
        if (m == 0xda) scanned = true;
    }
}

inline void check_jpeg_size(std::uint64_t w, std::uint64_t h, std::size_t file_bytes, const std::string& name) {
    if (w * h > 4096 * std::uint64_t(file_bytes))
        fail(name, "corrupt JPEG: the header describes " + std::to_string(w) + "x" + std::to_string(h) + " pixels, more than " +
                       std::to_string(file_bytes) + " bytes can encode");
}

inline bool is_bmp(std::span<const unsigned char> b) noexcept { return b.size() >= 2 && b[0] == 'B' && b[1] == 'M'; }

inline void check_bmp(std::span<const unsigned char> b, const std::string& name, const ReadOptions& o) {
    if (!is_bmp(b)) fail(name, "not a BMP file");
    if (b.size() < 18) fail(name, "truncated BMP header");
    const std::uint64_t offset = le32(&b[10]);
    const std::uint32_t hsz = le32(&b[14]);
    if (hsz != 12 && hsz != 40 && hsz != 56 && hsz != 108 && hsz != 124)
        fail(name, "unsupported BMP: header size " + std::to_string(hsz));
    if (b.size() < 14 + std::size_t(hsz)) fail(name, "truncated BMP header");
    std::int64_t w, h;
    std::uint32_t bpp, compression = 0;
    if (hsz == 12) {
        w = le16(&b[18]);
        h = le16(&b[20]);
        bpp = le16(&b[24]);
    } else {
        w = static_cast<std::int32_t>(le32(&b[18]));
        h = static_cast<std::int32_t>(le32(&b[22]));
        bpp = le16(&b[28]);
        compression = le32(&b[30]);
    }
    if (w < 0) fail(name, "corrupt BMP: negative width " + std::to_string(w));
    const std::uint64_t rows = static_cast<std::uint64_t>(h < 0 ? -h : h);
    check_pixel_count(static_cast<std::uint64_t>(w), rows, o, name);
    if (bpp != 1 && bpp != 4 && bpp != 8 && bpp != 16 && bpp != 24 && bpp != 32)
        fail(name, "corrupt BMP: " + std::to_string(bpp) + " bits per pixel");
    if (compression == 0 || compression == 3) {  // uncompressed rows (3: bit fields)
        const std::uint64_t bits = static_cast<std::uint64_t>(w) * bpp;
        const std::uint64_t stride = (bits + 31) / 32 * 4;
        const std::uint64_t need = offset + stride * (rows - 1) + (bits + 7) / 8;
        if (need > b.size())
            fail(name, "truncated BMP: the header describes " + std::to_string(w) + "x" + std::to_string(rows) + " pixels ending at byte " +
                           std::to_string(need) + ", the file has " + std::to_string(b.size()) + " bytes");
    }
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
