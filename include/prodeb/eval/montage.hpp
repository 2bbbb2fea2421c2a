// prodeb — images side by side (`prodeb demo`'s montage.png): equal-sized panels in one row,
// separated by 1-px vertical lines of a given value (white by default), so the eye compares the
// same region of every panel.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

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

}  // namespace eval
PRODEB_END_NAMESPACE
