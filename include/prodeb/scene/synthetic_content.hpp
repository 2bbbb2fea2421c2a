// SPDX-License-Identifier: MIT
// prodeb — synthetic training targets: edges, lines, discs, stripes and text-like glyph rows (issue
// 10's training recipe). Photographs rarely hold the hard, high-contrast edges of slides and text
// that a projector shows; these targets add them, drawn from a SceneRng so a sample stays a pure
// function of (seed, split, index).
//
// A target is a background level plus 4–11 shapes, each painted over the previous ones with its own
// intensity in [0, 1]: axis rectangles, rotated thin bars (lines), discs, stripe patches (period
// 2–12 px) and rows of glyph-like blocks (text). Shapes are anti-aliased by 4×4 supersampling of
// their coverage, so edges are sharp but not aliased. Values are in [0, 1].
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/rng.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>

PRODEB_BEGIN_NAMESPACE

namespace detail {
/// Paints value v over img where inside(y, x) (pixel centres at integer + ½), coverage from 4×4 samples
/// within the bounding box [y0, y1) × [x0, x1) (clipped to the image).
inline void paint(Image& img, double y0, double y1, double x0, double x1, float v, const std::function<bool(double, double)>& inside) {
    const long H = static_cast<long>(img.height()), W = static_cast<long>(img.width());
    const long i0 = std::max(0L, static_cast<long>(std::floor(y0))), i1 = std::min(H, static_cast<long>(std::ceil(y1)));
    const long j0 = std::max(0L, static_cast<long>(std::floor(x0))), j1 = std::min(W, static_cast<long>(std::ceil(x1)));
    for (long i = i0; i < i1; ++i)
        for (long j = j0; j < j1; ++j) {
            int hits = 0;
            for (int a = 0; a < 4; ++a)
                for (int b = 0; b < 4; ++b) hits += inside(static_cast<double>(i) + (a + 0.5) / 4.0, static_cast<double>(j) + (b + 0.5) / 4.0);
            if (hits == 0) continue;
            float& p = img(static_cast<std::size_t>(i), static_cast<std::size_t>(j));
            const float c = static_cast<float>(hits) / 16.0f;
            p = (1.0f - c) * p + c * v;
        }
}
}  // namespace detail

/// A synthetic target of extent e (see the file comment).
inline Image synthetic_target(Extent e, SceneRng& rng) {
    Image img(e.h, e.w, static_cast<float>(rng.uniform(0.0, 1.0)));
    const double H = static_cast<double>(e.h), W = static_cast<double>(e.w), S = std::min(H, W);
    const int shapes = 4 + static_cast<int>(rng.below(8));
    for (int k = 0; k < shapes; ++k) {
        const float v = static_cast<float>(rng.uniform(0.0, 1.0));
        const double cy = rng.uniform(0.0, H), cx = rng.uniform(0.0, W);
        switch (rng.below(5)) {
            case 0: {  // rectangle
                const double hh = rng.uniform(0.05, 0.4) * S, hw = rng.uniform(0.05, 0.4) * S;
                detail::paint(img, cy - hh, cy + hh, cx - hw, cx + hw, v, [](double, double) { return true; });
                break;
            }
            case 1: {  // a thin bar (line) at a random angle
                const double len = rng.uniform(0.2, 0.9) * S, half_w = rng.uniform(0.5, 3.0), th = rng.uniform(0.0, 3.14159265358979323846);
                const double c = std::cos(th), s = std::sin(th), ext = len / 2 + half_w;
                detail::paint(img, cy - ext, cy + ext, cx - ext, cx + ext, v, [=](double y, double x) {
                    const double u = (x - cx) * c + (y - cy) * s, w = -(x - cx) * s + (y - cy) * c;
                    return std::fabs(u) <= len / 2 && std::fabs(w) <= half_w;
                });
                break;
            }
            case 2: {  // disc
                const double r = rng.uniform(0.03, 0.3) * S;
                detail::paint(img, cy - r, cy + r, cx - r, cx + r, v, [=](double y, double x) { return (y - cy) * (y - cy) + (x - cx) * (x - cx) <= r * r; });
                break;
            }
            case 3: {  // stripes: a patch of bars of period 2–12 px, horizontal or vertical
                const double hh = rng.uniform(0.1, 0.35) * S, hw = rng.uniform(0.1, 0.35) * S, period = rng.uniform(2.0, 12.0);
                const bool vertical = rng.bernoulli(0.5);
                detail::paint(img, cy - hh, cy + hh, cx - hw, cx + hw, v, [=](double y, double x) {
                    const double t = vertical ? x - cx : y - cy;
                    return std::fmod(std::fabs(t), period) < period / 2;
                });
                break;
            }
            default: {  // text: rows of glyph-like blocks with gaps
                const double glyph_h = rng.uniform(4.0, 14.0), y_top = cy - glyph_h * 2;
                const int rows = 1 + static_cast<int>(rng.below(4));
                for (int row = 0; row < rows; ++row) {
                    double x = rng.uniform(0.0, 0.3) * W;
                    const double y = y_top + row * glyph_h * 1.6, x_end = std::min(W, x + rng.uniform(0.3, 0.9) * W);
                    while (x < x_end) {
                        const double gw = rng.uniform(0.3, 0.9) * glyph_h, stroke = std::max(1.0, glyph_h / 6);
                        const int form = static_cast<int>(rng.below(3));
                        const double gx = x;
                        detail::paint(img, y, y + glyph_h, gx, gx + gw, v, [=](double py, double px) {
                            const double u = px - gx, w = py - y;
                            if (form == 0) return u < stroke || u > gw - stroke;                     // two stems
                            if (form == 1) return w < stroke || w > glyph_h - stroke || u < stroke;  // a "C"
                            return u < stroke || std::fabs(w - glyph_h / 2) < stroke / 2;            // an "F"-like stem and bar
                        });
                        x += gw + rng.uniform(0.15, 0.6) * glyph_h;
                        if (rng.bernoulli(0.15)) x += glyph_h;  // a word gap
                    }
                }
                break;
            }
        }
    }
    return img;
}

PRODEB_END_NAMESPACE
