// SPDX-License-Identifier: MIT
// prodeb — geometric augmentations of images and depth maps for scene sampling (docs/design.md §6).
//
// Flips and quarter turns are exact permutations of the pixels (flipping twice or turning four
// times gives back the input bit for bit); crops copy a window. resample() scales bilinearly:
// every output value is a convex combination of input values, so a depth map in [0, 255] stays
// in [min D, max D] ⊂ [0, 255].
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// Mirror left–right: out(i, j) = in(i, W−1−j).
inline Image flip_horizontal(const Image& in) {
    Image out(in.extent());
    const std::size_t W = in.width();
    for (std::size_t i = 0; i < in.height(); ++i) {
        const float* s = in.row(i);
        float* d = out.row(i);
        for (std::size_t j = 0; j < W; ++j) d[j] = s[W - 1 - j];
    }
    return out;
}

/// Mirror top–bottom: out(i, j) = in(H−1−i, j).
inline Image flip_vertical(const Image& in) {
    Image out(in.extent());
    const std::size_t H = in.height();
    for (std::size_t i = 0; i < H; ++i) std::memcpy(out.row(i), in.row(H - 1 - i), in.width() * sizeof(float));
    return out;
}

/// Turns counter-clockwise by quarter_turns·90° (any integer; negative turns clockwise). An odd
/// count swaps height and width. One turn: out(i, j) = in(j, W−1−i), out is W×H.
inline Image rotate90(const Image& in, int quarter_turns) {
    const int k = ((quarter_turns % 4) + 4) % 4;
    const std::size_t H = in.height(), W = in.width();
    if (k == 0) return in;
    if (k == 2) {
        Image out(in.extent());
        for (std::size_t i = 0; i < H; ++i)
            for (std::size_t j = 0; j < W; ++j) out(i, j) = in(H - 1 - i, W - 1 - j);
        return out;
    }
    Image out(W, H);
    for (std::size_t i = 0; i < W; ++i)
        for (std::size_t j = 0; j < H; ++j) out(i, j) = k == 1 ? in(j, W - 1 - i) : in(H - 1 - j, i);
    return out;
}

/// The h×w window with top-left corner (y0, x0); std::invalid_argument unless it lies inside.
inline Image crop(const Image& in, std::size_t y0, std::size_t x0, std::size_t h, std::size_t w) {
    if (h == 0 || w == 0 || y0 > in.height() || x0 > in.width() || h > in.height() - y0 || w > in.width() - x0)
        throw std::invalid_argument("prodeb: crop: window " + to_string(Extent{h, w}) + " at row " + std::to_string(y0) +
                                    ", column " + std::to_string(x0) + " does not fit in a " + to_string(in.extent()) + " image");
    Image out(h, w);
    for (std::size_t i = 0; i < h; ++i) std::memcpy(out.row(i), in.row(y0 + i) + x0, w * sizeof(float));
    return out;
}

/// The h×w window at (y0, x0) of `in` scaled by (sy, sx) > 0, bilinear: out(i, j) is `in` at
/// ((y0+i+0.5)/sy − 0.5, (x0+j+0.5)/sx − 0.5) (pixel centres aligned; positions outside the
/// image take the nearest edge pixel). Scaling by 1 at offset 0 copies the image exactly.
inline Image resample(const Image& in, double sy, double sx, std::size_t y0, std::size_t x0, std::size_t h, std::size_t w) {
    if (in.empty()) throw std::invalid_argument("prodeb: resample: the input image is empty");
    if (!(std::isfinite(sy) && std::isfinite(sx) && sy > 0.0 && sx > 0.0))
        throw std::invalid_argument("prodeb: resample: scale factors " + std::to_string(sy) + ", " + std::to_string(sx) + " must be finite and > 0");
    const std::size_t H = in.height(), W = in.width();
    // Source index pair and weight along one axis.
    struct Tap {
        std::size_t a, b;
        double t;
    };
    auto taps = [](std::size_t n_out, std::size_t off, double s, std::size_t n_in) {
        std::vector<Tap> v(n_out);
        for (std::size_t o = 0; o < n_out; ++o) {
            const double p = (static_cast<double>(off + o) + 0.5) / s - 0.5;
            const double q = std::min(std::max(p, 0.0), static_cast<double>(n_in - 1));
            const double f = std::floor(q);
            const std::size_t a = static_cast<std::size_t>(f);
            v[o] = {a, std::min(a + 1, n_in - 1), q - f};
        }
        return v;
    };
    const std::vector<Tap> ty = taps(h, y0, sy, H), tx = taps(w, x0, sx, W);
    Image out(h, w);
    for (std::size_t i = 0; i < h; ++i) {
        const float* r0 = in.row(ty[i].a);
        const float* r1 = in.row(ty[i].b);
        const double t = ty[i].t;
        float* o = out.row(i);
        // In double: the exact interpolant lies between its inputs, and rounding it to float keeps it
        // there (the bounds are floats), so no value leaves the input's range.
        for (std::size_t j = 0; j < w; ++j) {
            const Tap& c = tx[j];
            const double a0 = r0[c.a], b0 = r0[c.b], a1 = r1[c.a], b1 = r1[c.b];
            const double top = a0 + c.t * (b0 - a0), bot = a1 + c.t * (b1 - a1);
            o[j] = static_cast<float>(top + t * (bot - top));
        }
    }
    return out;
}

/// `in` resampled to h×w (bilinear, pixel centres aligned).
inline Image resize(const Image& in, std::size_t h, std::size_t w) {
    if (in.empty() || h == 0 || w == 0) throw std::invalid_argument("prodeb: resize: empty image or size");
    return resample(in, static_cast<double>(h) / static_cast<double>(in.height()), static_cast<double>(w) / static_cast<double>(in.width()), 0,
                    0, h, w);
}

PRODEB_END_NAMESPACE
