// SPDX-License-Identifier: MIT
// prodeb — reading and writing images (docs/design.md §7 "Images in/out").
//
// In: PNG, JPEG, BMP (through stb_image), binary PGM/PPM with 8- or 16-bit samples, PFM.
// The format is recognised by the file's first bytes, not its name. Integer samples become
// value/maxval in [0,1] (8-bit: /255, 16-bit: /65535); PFM values are taken as stored and
// must be finite (std::domain_error otherwise). Colour becomes Rec. 601 luma
// 0.299 R + 0.587 G + 0.114 B unless read_image_rgb is used; alpha is ignored, and so are
// colour profiles, PNG gamma and JPEG EXIF orientation (samples are taken as stored).
// Out, by extension (case-insensitive): .png 8-bit, .pgm 16-bit (P5, maxval 65535), .pfm
// float32 (Pf, little-endian, bottom row first); read_image_rgb's planes as .png, .ppm (P6,
// 16-bit) or .pfm (PF). Writes are atomic (file_io.hpp): on any error no output is left.
//
// Errors: std::runtime_error naming the file for anything wrong with a file (missing,
// empty, truncated, corrupt, unsupported, beyond ReadOptions::max_pixels or max_side); the size a
// header claims is checked before anything is allocated. std::invalid_argument for an
// unknown output extension or an empty image; std::domain_error for NaN/Inf data, and for
// values outside [0,1] written to .png/.pgm/.ppm: nothing is clamped unless
// WriteOptions::clamp asks for it (NaN is an error even then).
#pragma once

#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/file_io.hpp"
#include "prodeb/io/io_error.hpp"
#include "prodeb/io/pfm.hpp"
#include "prodeb/io/pnm.hpp"
#include "prodeb/io/raster.hpp"
#include "prodeb/io/stb_codecs.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

struct WriteOptions {
    /// Clamp values outside [0,1] (and ±Inf) into range for 8/16-bit outputs instead of
    /// throwing std::domain_error. NaN is always an error.
    bool clamp = false;
};

/// png: 8-bit; pnm16: P5 (grey) / P6 (RGB) with maxval 65535; pfm: float32.
enum class OutputFormat { png, pnm16, pfm };

/// The extension of `path` with its dot, ASCII letters lower-cased (".PNG" → ".png"; "" when there
/// is none): the one way prodeb compares file extensions (case-insensitively).
inline std::string lower_extension(const std::string& path) {
    std::string e = std::filesystem::path(path).extension().string();
    for (char& c : e)
        if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    return e;
}

namespace io_detail {

inline void check_read_options(const ReadOptions& o) {
    if (o.max_pixels == 0) throw std::invalid_argument("prodeb: ReadOptions::max_pixels must be positive");
    if (o.max_side == 0) throw std::invalid_argument("prodeb: ReadOptions::max_side must be positive");
}

/// The largest file an image within max_pixels can need: 12 bytes per pixel (RGB float)
/// plus room for headers and metadata.
inline std::uint64_t max_file_bytes(std::size_t max_pixels) {
    const std::uint64_t slack = std::uint64_t(64) << 20;
    const std::uint64_t m = static_cast<std::uint64_t>(max_pixels);
    if (m > (std::numeric_limits<std::uint64_t>::max() - slack) / 12) return std::numeric_limits<std::uint64_t>::max();
    return m * 12 + slack;
}

/// Recognises the format by its signature and decodes it (the Raster may point into b).
/// An image file's bytes, at most what an image within o.max_pixels can need.
inline std::vector<unsigned char> read_image_file(const std::string& path, const ReadOptions& o) {
    return read_file_bytes(path, max_file_bytes(o.max_pixels), "an image within the pixel limit (max_pixels)");
}

inline Raster decode_any(std::span<const unsigned char> b, const std::string& name, const ReadOptions& o) {
    check_read_options(o);
    if (b.empty()) fail(name, "file is empty");
    if (is_png(b)) return decode_stb(b, StbFormat::png, name, o);
    if (is_jpeg(b)) return decode_stb(b, StbFormat::jpeg, name, o);
    if (is_bmp(b)) return decode_stb(b, StbFormat::bmp, name, o);
    if (b.size() >= 2 && b[0] == 'P' && (b[1] == 'f' || b[1] == 'F')) return decode_pfm(b, name, o);
    if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '7') return decode_pnm(b, name, o);
    if (b.size() < 8) fail(name, "truncated or unsupported file (" + std::to_string(b.size()) + " bytes)");
    fail(name, "unsupported format (not PNG, JPEG, BMP, PGM/PPM or PFM)");
}

inline double unit_scale(const Raster& r) { return is_float(r.type) ? 1.0 : 1.0 / r.maxval; }
inline double depth_scale(const Raster& r) { return is_float(r.type) ? 1.0 : 255.0 / r.maxval; }

inline OutputFormat format_for_path(const std::string& path, bool colour) {
    const std::string e = lower_extension(path);
    if (e == ".png") return OutputFormat::png;
    if (e == ".pfm") return OutputFormat::pfm;
    if (e == (colour ? ".ppm" : ".pgm")) return OutputFormat::pnm16;
    throw std::invalid_argument("prodeb: '" + path + "': unknown image extension '" + e + "' (use " +
                                (colour ? ".png, .ppm or .pfm" : ".png, .pgm or .pfm") + ")");
}

/// A value for an integer format: checked (or explicitly clamped) into [0,1].
inline double unit_value(float v, const WriteOptions& o, const std::string& name, std::size_t y, std::size_t x) {
    if (std::isnan(v)) throw std::domain_error("prodeb: '" + name + "': NaN at row " + std::to_string(y) + ", column " + std::to_string(x));
    if (v < 0.0f || v > 1.0f) {
        if (!o.clamp)
            throw std::domain_error("prodeb: '" + name + "': value " + std::to_string(v) + " at row " + std::to_string(y) + ", column " +
                                    std::to_string(x) + " is outside [0,1], which an integer format cannot hold (WriteOptions::clamp clamps it)");
        return v < 0.0f ? 0.0 : 1.0;
    }
    return v;
}

/// v as an integer sample of full scale `full` (255, 65535): checked by unit_value, rounded to nearest.
inline double quantise(float v, double full, const WriteOptions& o, const std::string& name, std::size_t y, std::size_t x) {
    return std::floor(unit_value(v, o, name, y, x) * full + 0.5);
}

/// Interleaves 1 or 3 planes and encodes them.
inline std::vector<unsigned char> encode_planes(std::span<const Image* const> planes, OutputFormat f, const WriteOptions& o,
                                                const std::string& name) {
    const Image& first = *planes[0];
    if (first.empty()) throw std::invalid_argument("prodeb: '" + name + "': cannot write an empty image");
    for (const Image* p : planes) require_same_size(first, *p, "writing '" + name + "'");
    const std::size_t h = first.height(), w = first.width(), c = planes.size();
    if (f == OutputFormat::pfm) {
        std::vector<float> v(h * w * c);
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t x = 0; x < w; ++x)
                for (std::size_t k = 0; k < c; ++k) {
                    const float s = (*planes[k])(y, x);
                    if (!std::isfinite(s)) non_finite(name, s, y, x);
                    v[(y * w + x) * c + k] = s;
                }
        return encode_pfm(h, w, c, v);
    }
    if (f == OutputFormat::png) {
        std::vector<unsigned char> q(h * w * c);
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t x = 0; x < w; ++x)
                for (std::size_t k = 0; k < c; ++k)
                    q[(y * w + x) * c + k] = static_cast<unsigned char>(quantise((*planes[k])(y, x), 255.0, o, name, y, x));
        return encode_png8(h, w, c, q, name);
    }
    std::vector<std::uint16_t> q(h * w * c);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x)
            for (std::size_t k = 0; k < c; ++k)
                q[(y * w + x) * c + k] = static_cast<std::uint16_t>(quantise((*planes[k])(y, x), 65535.0, o, name, y, x));
    return encode_pnm16(h, w, c, q);
}

}  // namespace io_detail

// ---- reading ---------------------------------------------------------------------------

/// Decodes an image file held in memory; `name` appears in error messages.
inline Image read_image_from_memory(std::span<const unsigned char> bytes, const std::string& name = "<memory>", const ReadOptions& o = {}) {
    const io_detail::Raster r = io_detail::decode_any(bytes, name, o);
    return io_detail::raster_to_luma(r, io_detail::unit_scale(r), name);
}

/// One-channel image: grey values, or the luma of a colour file, in [0,1] (PFM: as stored).
inline Image read_image(const std::string& path, const ReadOptions& o = {}) {
    io_detail::check_read_options(o);
    const std::vector<unsigned char> bytes = io_detail::read_image_file(path, o);
    return read_image_from_memory(bytes, path, o);
}

inline RgbImage read_image_rgb_from_memory(std::span<const unsigned char> bytes, const std::string& name = "<memory>", const ReadOptions& o = {}) {
    const io_detail::Raster r = io_detail::decode_any(bytes, name, o);
    return io_detail::raster_to_rgb(r, io_detail::unit_scale(r), name);
}

/// R, G, B planes in [0,1] (PFM: as stored); a grey file gives three equal planes.
inline RgbImage read_image_rgb(const std::string& path, const ReadOptions& o = {}) {
    io_detail::check_read_options(o);
    const std::vector<unsigned char> bytes = io_detail::read_image_file(path, o);
    return read_image_rgb_from_memory(bytes, path, o);
}

/// A picture as read: its R, G, B planes, and whether the file had colour channels (a grey file
/// gives three equal planes and colour = false; an alpha channel is ignored).
struct ImagePlanes {
    RgbImage rgb;
    bool colour = false;
};

inline ImagePlanes read_image_planes_from_memory(std::span<const unsigned char> bytes, const std::string& name = "<memory>", const ReadOptions& o = {}) {
    const io_detail::Raster r = io_detail::decode_any(bytes, name, o);
    return {io_detail::raster_to_rgb(r, io_detail::unit_scale(r), name), r.channels >= 3};
}

/// read_image_rgb, telling colour files from grey ones (the CLI's colour modes decide by it).
inline ImagePlanes read_image_planes(const std::string& path, const ReadOptions& o = {}) {
    io_detail::check_read_options(o);
    const std::vector<unsigned char> bytes = io_detail::read_image_file(path, o);
    return read_image_planes_from_memory(bytes, path, o);
}

/// What a depth reader does with a colour file: takes its luma (folders of mixed files), or refuses
/// it unless its three channels are equal everywhere (a grey map stored as RGB). A colour picture
/// named as the depth map (a photograph, or depth drawn with a colour map) is a mistake: its luma is
/// no depth.
enum class ColourDepth { luma, refuse };

inline Image read_depth_from_memory(std::span<const unsigned char> bytes, const std::string& name = "<memory>", const ReadOptions& o = {},
                                    ColourDepth colour = ColourDepth::luma) {
    const io_detail::Raster r = io_detail::decode_any(bytes, name, o);
    if (colour == ColourDepth::refuse && r.channels >= 3) {
        io_detail::for_each_pixel(r, [&](std::size_t y, std::size_t x, const double* s) {
            const bool finite = std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]);  // else raster_to_luma names the value
            if (finite && (s[0] != s[1] || s[0] != s[2]))
                io_detail::fail(name, "a depth map has one channel, but this is a colour image (R, G and B differ at row " + std::to_string(y) +
                                          ", column " + std::to_string(x) + "); save the depth as a grey image");
        });
    }
    return io_detail::raster_to_luma(r, io_detail::depth_scale(r), name);
}

/// Depth map in [0,255] units: integer files (8 or 16 bit) map linearly, value/maxval·255
/// (an 8-bit file's values are kept exactly). A PFM depth map is taken as stored (already in
/// depth units, any range) and must be finite. A colour file: see ColourDepth (std::runtime_error
/// when refused).
inline Image read_depth(const std::string& path, const ReadOptions& o = {}, ColourDepth colour = ColourDepth::luma) {
    io_detail::check_read_options(o);
    const std::vector<unsigned char> bytes = io_detail::read_image_file(path, o);
    return read_depth_from_memory(bytes, path, o, colour);
}

// ---- writing ---------------------------------------------------------------------------

/// The file's bytes for `img` in format f; `name` appears in error messages.
inline std::vector<unsigned char> encode_image(const Image& img, OutputFormat f, const WriteOptions& o = {}, const std::string& name = "<memory>") {
    const Image* planes[1] = {&img};
    return io_detail::encode_planes(planes, f, o, name);
}

inline std::vector<unsigned char> encode_image_rgb(const RgbImage& rgb, OutputFormat f, const WriteOptions& o = {}, const std::string& name = "<memory>") {
    const Image* planes[3] = {&rgb[0], &rgb[1], &rgb[2]};
    return io_detail::encode_planes(planes, f, o, name);
}

/// Writes by extension (.png 8-bit, .pgm 16-bit, .pfm float32), atomically.
inline void write_image(const std::string& path, const Image& img, const WriteOptions& o = {}) {
    const std::vector<unsigned char> bytes = encode_image(img, io_detail::format_for_path(path, false), o, path);
    io_detail::write_file_atomic(path, bytes);
}

/// Writes three planes by extension (.png 8-bit RGB, .ppm 16-bit, .pfm float32 PF), atomically.
inline void write_image_rgb(const std::string& path, const RgbImage& rgb, const WriteOptions& o = {}) {
    const std::vector<unsigned char> bytes = encode_image_rgb(rgb, io_detail::format_for_path(path, true), o, path);
    io_detail::write_file_atomic(path, bytes);
}

PRODEB_END_NAMESPACE
