// SPDX-License-Identifier: MIT
// prodeb — the calibration dot pattern (docs/design.md §4, last bullet): a grid of small square dots the
// projector shows so that the camera can measure the blur σ at each dot.
//
// Geometry. grid × grid dots (default 17 × 17, the paper's pattern), each dot_size × dot_size pixels
// at dot_level on a background_level background. Dots sit on integer pixels: along each axis the
// dot boxes start at first + k·spacing (k = 0 … grid−1) and the whole span (grid−1)·spacing +
// dot_size is centred in the image. spacing = 0 (the default) derives the spacing per axis from the
// image size, floor(N / grid): the grid then covers the image with a margin of about half a spacing
// on each side (256 px → spacing 15, dots at 7 … 247; 1024 → 60; 768 → 45), so every dot's fit
// window (± spacing/2 around it, see dot_fit.hpp) lies inside the image. An explicit spacing is used
// for both axes.
//
// Rules (std::invalid_argument naming the value): grid ≥ 2 (the σ-map is interpolated between
// dots); dot_size ≥ 1; spacing ≥ 2·dot_size + 4, so that neighbouring dots are at least
// dot_size + 4 px apart and a dot's window border is ≥ 2 px from the dot; the dots must fit into
// the image; 0 ≤ background_level < dot_level ≤ 1 (a projector image).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/tensor.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

struct DotPatternOptions {
    int grid = 17;                  ///< dots per row and per column (≥ 2)
    int dot_size = 3;               ///< side of a square dot in pixels (≥ 1)
    int spacing = 0;                ///< centre-to-centre distance in pixels; 0: floor(N/grid) per axis
    double dot_level = 1.0;         ///< projector value of a dot pixel
    double background_level = 0.0;  ///< projector value elsewhere (the projector's black level)
};

/// The resolved pattern: image size and the first pixel of every dot box along each axis.
struct DotPattern {
    Extent extent{};
    int grid = 0;
    int dot_size = 0;
    std::size_t spacing_y = 0, spacing_x = 0;
    std::vector<std::size_t> box_rows;  ///< first row of the dots of grid row k (size grid)
    std::vector<std::size_t> box_cols;  ///< first column of the dots of grid column k (size grid)
    double dot_level = 1.0, background_level = 0.0;

    /// The dot's centre (sub-pixel for an even dot_size): first + (dot_size − 1)/2.
    double centre_y(std::size_t k) const { return static_cast<double>(box_rows[k]) + 0.5 * (dot_size - 1); }
    double centre_x(std::size_t k) const { return static_cast<double>(box_cols[k]) + 0.5 * (dot_size - 1); }
    /// The spacing the σ-map interpolation and the merge bound use (the smaller axis).
    std::size_t min_spacing() const noexcept { return spacing_y < spacing_x ? spacing_y : spacing_x; }
};

namespace detail {
/// The first pixel of each of `grid` boxes of size s along an axis of n pixels with spacing S,
/// the span centred; std::invalid_argument when it does not fit.
inline std::vector<std::size_t> dot_axis(std::size_t n, int grid, int s, std::size_t spacing, const char* axis) {
    const std::size_t span = static_cast<std::size_t>(grid - 1) * spacing + static_cast<std::size_t>(s);
    if (span > n)
        throw std::invalid_argument("prodeb: dot pattern: " + std::to_string(grid) + " dots of size " + std::to_string(s) + " at spacing " +
                                    std::to_string(spacing) + " span " + std::to_string(span) + " px, more than the image " + axis + " (" +
                                    std::to_string(n) + " px)");
    const std::size_t first = (n - span) / 2;
    std::vector<std::size_t> v(static_cast<std::size_t>(grid));
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = first + k * spacing;
    return v;
}
}  // namespace detail

/// Throws std::invalid_argument naming the first option that is out of range (see the rules above;
/// the image-dependent checks are in make_dot_pattern).
inline void validate(const DotPatternOptions& o) {
    if (o.grid < 2 || o.grid > 4096) throw std::invalid_argument("prodeb: dot pattern: grid = " + std::to_string(o.grid) + " must be in [2, 4096]");
    if (o.dot_size < 1 || o.dot_size > 4096)
        throw std::invalid_argument("prodeb: dot pattern: dot size = " + std::to_string(o.dot_size) + " must be in [1, 4096] px");
    if (o.spacing < 0) throw std::invalid_argument("prodeb: dot pattern: spacing = " + std::to_string(o.spacing) + " must be >= 0 (0: automatic)");
    if (o.spacing != 0 && o.spacing < 2 * o.dot_size + 4)
        throw std::invalid_argument("prodeb: dot pattern: spacing = " + std::to_string(o.spacing) + " px is too small for dots of " +
                                    std::to_string(o.dot_size) + " px (needs >= 2*dot size + 4 = " + std::to_string(2 * o.dot_size + 4) + ")");
    if (!std::isfinite(o.dot_level) || !std::isfinite(o.background_level) || !(o.background_level >= 0.0) || !(o.dot_level <= 1.0) ||
        !(o.background_level < o.dot_level))
        throw std::invalid_argument("prodeb: dot pattern: levels must satisfy 0 <= background (" + std::to_string(o.background_level) + ") < dot (" +
                                    std::to_string(o.dot_level) + ") <= 1");
}

/// The pattern for an image of extent e. Throws std::invalid_argument for invalid options, or when
/// the image is too small for the grid (automatic spacing below 2·dot_size + 4, or dots outside).
inline DotPattern make_dot_pattern(Extent e, const DotPatternOptions& o = {}) {
    validate(o);
    if (e.h == 0 || e.w == 0) throw std::invalid_argument("prodeb: dot pattern: the image is empty");
    const std::size_t min_spacing = static_cast<std::size_t>(2 * o.dot_size + 4);
    auto axis_spacing = [&](std::size_t n, const char* axis) {
        if (o.spacing != 0) return static_cast<std::size_t>(o.spacing);
        const std::size_t s = n / static_cast<std::size_t>(o.grid);
        if (s < min_spacing)
            throw std::invalid_argument("prodeb: dot pattern: the image " + std::string(axis) + " (" + std::to_string(n) + " px) is too small for " +
                                        std::to_string(o.grid) + " dots of size " + std::to_string(o.dot_size) + ": automatic spacing " +
                                        std::to_string(s) + " px, needs >= " + std::to_string(min_spacing) + " (at least " +
                                        std::to_string(min_spacing * static_cast<std::size_t>(o.grid)) + " px)");
        return s;
    };
    DotPattern p;
    p.extent = e;
    p.grid = o.grid;
    p.dot_size = o.dot_size;
    p.spacing_y = axis_spacing(e.h, "height");
    p.spacing_x = axis_spacing(e.w, "width");
    p.box_rows = detail::dot_axis(e.h, o.grid, o.dot_size, p.spacing_y, "height");
    p.box_cols = detail::dot_axis(e.w, o.grid, o.dot_size, p.spacing_x, "width");
    p.dot_level = o.dot_level;
    p.background_level = o.background_level;
    return p;
}

/// The projector image of the pattern: dot_level on the dot boxes, background_level elsewhere.
inline Image render_dot_pattern(const DotPattern& p) {
    if (p.grid < 2 || p.box_rows.size() != static_cast<std::size_t>(p.grid) || p.box_cols.size() != static_cast<std::size_t>(p.grid))
        throw std::invalid_argument("prodeb: render_dot_pattern: the pattern is not initialised (use make_dot_pattern)");
    Image img(p.extent, static_cast<float>(p.background_level));
    const std::size_t s = static_cast<std::size_t>(p.dot_size);
    for (std::size_t r : p.box_rows)
        for (std::size_t c : p.box_cols)
            for (std::size_t i = r; i < r + s; ++i)
                for (std::size_t j = c; j < c + s; ++j) img(i, j) = static_cast<float>(p.dot_level);
    return img;
}

PRODEB_END_NAMESPACE
