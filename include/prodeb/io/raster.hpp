// SPDX-License-Identifier: MIT
// prodeb — a decoded image file's samples as stored (internal), and their conversion to
// prodeb images: Rec. 601 luma, separate R/G/B planes, or depth units.
//
// Every decoder produces a Raster that points at the samples (in the file's bytes or in the
// codec's output) instead of copying them, so a file is converted to floats in one pass.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/io_error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE

/// What the image readers accept. Every limit is checked against the file's header before any
/// pixel memory is allocated; a file beyond one is an error that names the limit.
struct ReadOptions {
    /// Largest width·height accepted (default 2^28: 1 GiB as float, a 16384×16384 image).
    std::size_t max_pixels = std::size_t(1) << 28;
    /// Largest width and largest height accepted (default 65536).
    std::size_t max_side = std::size_t(1) << 16;
};

namespace io_detail {

enum class SampleType { u8, u16_native, u16_be, f32_le, f32_be };

inline bool is_float(SampleType t) noexcept { return t == SampleType::f32_le || t == SampleType::f32_be; }

struct Raster {
    std::size_t height = 0, width = 0;
    std::size_t channels = 0;  // 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA (alpha is ignored)
    SampleType type = SampleType::u8;
    double maxval = 255;  // integer samples: the value meaning full intensity; float: 1
    bool bottom_up = false;  // first stored row is the bottom image row (PFM)
    bool bgr = false;        // colour samples stored B, G, R (OpenCV's order) instead of R, G, B
    const unsigned char* data = nullptr;  // interleaved samples
    std::size_t row_bytes = 0;  // bytes from one stored row to the next; 0: width·channels·sample bytes (contiguous)
    std::shared_ptr<void> owner;  // keeps a codec's output buffer alive
};

inline bool host_is_little_endian() noexcept {
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

template <SampleType T>
inline double load_sample(const unsigned char* p) noexcept {
    if constexpr (T == SampleType::u8) {
        return p[0];
    } else if constexpr (T == SampleType::u16_be) {
        return static_cast<double>((unsigned(p[0]) << 8) | unsigned(p[1]));
    } else if constexpr (T == SampleType::u16_native) {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
    } else {
        const bool file_le = T == SampleType::f32_le;
        unsigned char b[4] = {p[0], p[1], p[2], p[3]};
        if (file_le != host_is_little_endian()) {
            std::swap(b[0], b[3]);
            std::swap(b[1], b[2]);
        }
        float v;
        std::memcpy(&v, b, 4);
        return v;
    }
}

inline std::size_t sample_bytes(SampleType t) noexcept {
    switch (t) {
        case SampleType::u8: return 1;
        case SampleType::u16_native:
        case SampleType::u16_be: return 2;
        default: return 4;
    }
}

// Calls f(y, x, s) for every image pixel with s[c] = the pixel's raw channel values (as stored, but
// always R, G, B(, alpha): BGR rasters are swapped back).
template <SampleType T, class F>
inline void for_each_pixel_typed(const Raster& r, F&& f) {
    const std::size_t bps = sample_bytes(T);
    const std::size_t row_bytes = r.row_bytes ? r.row_bytes : r.width * r.channels * bps;
    const bool swap_rb = r.bgr && r.channels >= 3;
    double s[4] = {0, 0, 0, 0};
    for (std::size_t y = 0; y < r.height; ++y) {
        const std::size_t stored_row = r.bottom_up ? r.height - 1 - y : y;
        const unsigned char* p = r.data + stored_row * row_bytes;
        for (std::size_t x = 0; x < r.width; ++x) {
            for (std::size_t c = 0; c < r.channels; ++c, p += bps) s[c] = load_sample<T>(p);
            if (swap_rb) std::swap(s[0], s[2]);
            f(y, x, s);
        }
    }
}

template <class F>
inline void for_each_pixel(const Raster& r, F&& f) {
    switch (r.type) {
        case SampleType::u8: for_each_pixel_typed<SampleType::u8>(r, f); break;
        case SampleType::u16_native: for_each_pixel_typed<SampleType::u16_native>(r, f); break;
        case SampleType::u16_be: for_each_pixel_typed<SampleType::u16_be>(r, f); break;
        case SampleType::f32_le: for_each_pixel_typed<SampleType::f32_le>(r, f); break;
        case SampleType::f32_be: for_each_pixel_typed<SampleType::f32_be>(r, f); break;
    }
}

/// Rec. 601 luma from raw channel values. Computed in double: for R = G = B = v the result
/// rounds to exactly v once stored as float (the weights sum to 1 within 1 ulp of double).
inline double luma601(const double* s, std::size_t channels) noexcept {
    if (channels < 3) return s[0];
    return 0.299 * s[0] + 0.587 * s[1] + 0.114 * s[2];
}

/// What prodeb images can hold at all, whatever ReadOptions allow: 2^34 pixels, so that later
/// size arithmetic cannot overflow.
inline constexpr std::uint64_t absolute_max_pixels = std::uint64_t(1) << 34;

/// Size checks every decoder runs before allocating: non-zero, within max_pixels (and
/// absolute_max_pixels), then each side within max_side.
inline void check_pixel_limit(std::uint64_t w, std::uint64_t h, const ReadOptions& o, const std::string& name) {
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    if (w == 0 || h == 0) fail(name, "image has zero size (" + size + ")");
    const std::uint64_t limit = std::min<std::uint64_t>(o.max_pixels, absolute_max_pixels);
    if (w > limit || h > limit || w > limit / h)
        fail(name, "image of " + size + " pixels exceeds the limit of " + std::to_string(limit) + " pixels (max_pixels)");
    if (w > o.max_side || h > o.max_side)
        fail(name, "image of " + size + " pixels exceeds the limit of " + std::to_string(o.max_side) + " pixels per side (max_side)");
}

[[noreturn]] inline void non_finite(const std::string& name, double v, std::size_t y, std::size_t x) {
    throw std::domain_error("prodeb: '" + name + "': " + (std::isnan(v) ? "NaN" : "an infinite value") + " at row " + std::to_string(y) +
                            ", column " + std::to_string(x));
}

/// One channel: luma of colour files, the grey value of grey files; raw·scale.
inline Image raster_to_luma(const Raster& r, double scale, const std::string& name) {
    Image img(r.height, r.width);
    const bool check = is_float(r.type);
    for_each_pixel(r, [&](std::size_t y, std::size_t x, const double* s) {
        const double v = luma601(s, r.channels) * scale;
        if (check && !std::isfinite(v)) {
            for (std::size_t c = 0; c < (r.channels < 3 ? 1 : 3); ++c)
                if (!std::isfinite(s[c])) non_finite(name, s[c], y, x);
            non_finite(name, v, y, x);
        }
        img(y, x) = static_cast<float>(v);
    });
    return img;
}

/// Three planes R, G, B (a grey file gives three equal planes); raw·scale.
inline std::array<Image, 3> raster_to_rgb(const Raster& r, double scale, const std::string& name) {
    std::array<Image, 3> out{Image(r.height, r.width), Image(r.height, r.width), Image(r.height, r.width)};
    const bool check = is_float(r.type);
    for_each_pixel(r, [&](std::size_t y, std::size_t x, const double* s) {
        for (std::size_t c = 0; c < 3; ++c) {
            const double v = s[r.channels < 3 ? 0 : c];
            if (check && !std::isfinite(v)) non_finite(name, v, y, x);
            out[c](y, x) = static_cast<float>(v * scale);
        }
    });
    return out;
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
