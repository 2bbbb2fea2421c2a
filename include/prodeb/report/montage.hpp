// SPDX-License-Identifier: MIT
// prodeb — images side by side (`prodeb demo`'s montage.png): equal-sized panels in one row,
// separated by 1-px vertical lines of a given value (white by default), so the eye compares the
// same region of every panel; optionally with a caption band under each panel (bitmap_font.hpp),
// grey or colour.
#pragma once

#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/config.hpp"
#include "prodeb/report/bitmap_font.hpp"
#include "prodeb/image.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// The panels in one row, h × (n·w + n − 1). std::invalid_argument when there is no panel or the
/// panels differ in size.
inline Image montage(const std::vector<const Image*>& panels, float separator = 1.0f) {
    if (panels.empty()) throw std::invalid_argument("prodeb: montage: no panels");
    for (const Image* p : panels)
        if (!p || p->empty()) throw std::invalid_argument("prodeb: montage: an empty panel");
    const Extent e = panels.front()->extent();
    for (std::size_t k = 0; k < panels.size(); ++k)
        if (panels[k]->extent() != e)
            throw std::invalid_argument("prodeb: montage: panel " + std::to_string(k) + " is " + to_string(panels[k]->extent()) + ", panel 0 is " + to_string(e));
    const std::size_t n = panels.size();
    Image out(e.h, n * e.w + (n - 1), separator);
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t y = 0; y < e.h; ++y) std::memcpy(out.row(y) + k * (e.w + 1), panels[k]->row(y), e.w * sizeof(float));
    return out;
}

/// The montage with a black caption band below it: labels[k] (one string per line, white, 5×7 font)
/// under panel k, 2 px from its left edge and cut off at its right edge. The band is
/// 4 + lines·cell_height pixels high for the most lines of any panel. std::invalid_argument when the
/// label count differs from the panel count.
inline Image labelled_montage(const std::vector<const Image*>& panels, const std::vector<std::vector<std::string>>& labels, float separator = 1.0f) {
    if (labels.size() != panels.size())
        throw std::invalid_argument("prodeb: montage: " + std::to_string(labels.size()) + " labels for " + std::to_string(panels.size()) + " panels");
    const Image top = montage(panels, separator);
    std::size_t lines = 0;
    for (const auto& l : labels) lines = std::max(lines, l.size());
    const std::size_t band = 4 + lines * cell_height, w = panels.front()->width();
    Image out(top.height() + band, top.width(), 0.0f);
    for (std::size_t y = 0; y < top.height(); ++y) std::memcpy(out.row(y), top.row(y), top.width() * sizeof(float));
    for (std::size_t k = 0; k < panels.size(); ++k) {
        Image caption(band, w, 0.0f);
        for (std::size_t l = 0; l < labels[k].size(); ++l) draw_text(caption, 2 + l * cell_height, 2, labels[k][l], 1.0f);
        for (std::size_t y = 0; y < band; ++y) std::memcpy(out.row(top.height() + y) + k * (w + 1), caption.row(y), w * sizeof(float));
        if (k + 1 < panels.size())
            for (std::size_t y = 0; y < band; ++y) out(top.height() + y, k * (w + 1) + w) = separator;
    }
    return out;
}

/// labelled_montage of colour panels, plane by plane (the captions are white in every plane).
inline RgbImage labelled_montage_rgb(const std::vector<const RgbImage*>& panels, const std::vector<std::vector<std::string>>& labels,
                                 float separator = 1.0f) {
    RgbImage out;
    for (std::size_t c = 0; c < 3; ++c) {
        std::vector<const Image*> plane;
        for (const RgbImage* p : panels) plane.push_back(p ? &(*p)[c] : nullptr);
        out[c] = labelled_montage(plane, labels, separator);
    }
    return out;
}

}  // namespace report
PRODEB_END_NAMESPACE
