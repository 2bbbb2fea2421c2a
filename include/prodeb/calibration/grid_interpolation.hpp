// SPDX-License-Identifier: MIT
// prodeb — from values measured at the dots of the calibration grid to a dense map (docs/design.md §4, last
// bullet: "interpolate to every pixel").
//
// 1. Unusable dots are filled first: the grid's missing node values solve the discrete Laplace
//    equation with the usable nodes held fixed (each filled node the mean of its 4-neighbours in
//    the grid; at the grid's edges, of the neighbours that exist), i.e. the smoothest surface
//    through the measured dots, solved by Gauss–Seidel to a change below 1e-12 of the value range.
//    A linear surface is harmonic, so holes in a tilted plane are filled exactly.
// 2. Every pixel is then the bilinear interpolation of the four surrounding nodes (node positions:
//    the dot centres). Outside the outermost dots (the margin of about half a spacing) the border
//    cell's bilinear function is continued, i.e. linear extrapolation, so a tilted surface stays
//    tilted up to the image edge instead of flattening.
// Bilinear interpolation is continuous and exact for maps linear along each axis (a tilted plane);
// unlike a cubic or thin-plate spline it does not overshoot at the kink σ = λg·|D − h| has where
// the surface crosses the focus. Values are computed in double per pixel, independent of threads.
#pragma once

#include "prodeb/calibration/dot_pattern.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// Fills the nodes with valid[k] == 0 of a grid×grid node array (row-major) harmonically from the
/// valid ones (see above). Throws std::invalid_argument when sizes disagree or no node is valid,
/// std::domain_error for a non-finite valid value.
inline std::vector<double> fill_grid_nodes(std::vector<double> v, const std::vector<char>& valid, std::size_t grid) {
    const std::size_t n = grid * grid;
    if (grid < 1 || v.size() != n || valid.size() != n)
        throw std::invalid_argument("prodeb: fill_grid_nodes: expected " + std::to_string(n) + " node values and flags, got " + std::to_string(v.size()) +
                                    " and " + std::to_string(valid.size()));
    double lo = 1e300, hi = -1e300, mean = 0.0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n; ++k) {
        if (!valid[k]) continue;
        if (!std::isfinite(v[k])) throw std::domain_error("prodeb: fill_grid_nodes: node " + std::to_string(k) + " has a non-finite value");
        lo = std::min(lo, v[k]);
        hi = std::max(hi, v[k]);
        mean += v[k];
        ++count;
    }
    if (count == 0) throw std::invalid_argument("prodeb: fill_grid_nodes: no valid node to interpolate from");
    if (count == n) return v;
    mean /= static_cast<double>(count);
    for (std::size_t k = 0; k < n; ++k)
        if (!valid[k]) v[k] = mean;
    const double tol = 1e-12 * std::max(hi - lo, 1e-300);
    // Gauss–Seidel sweeps in a fixed order; converges because every component of the grid graph
    // contains a valid node (the grid is connected and at least one node is valid).
    for (int sweep = 0; sweep < 200000; ++sweep) {
        double change = 0.0;
        for (std::size_t r = 0; r < grid; ++r)
            for (std::size_t c = 0; c < grid; ++c) {
                const std::size_t k = r * grid + c;
                if (valid[k]) continue;
                double s = 0.0;
                int m = 0;
                if (r > 0) { s += v[k - grid]; ++m; }
                if (r + 1 < grid) { s += v[k + grid]; ++m; }
                if (c > 0) { s += v[k - 1]; ++m; }
                if (c + 1 < grid) { s += v[k + 1]; ++m; }
                const double nv = m > 0 ? s / m : v[k];
                change = std::max(change, std::fabs(nv - v[k]));
                v[k] = nv;
            }
        if (change <= tol) break;
    }
    return v;
}

/// The dense map of node values (grid×grid, row-major, every one finite) over the pattern's image:
/// bilinear between the dot centres, linear extrapolation beyond the outer dots.
inline Image interpolate_grid_nodes(const DotPattern& p, const std::vector<double>& nodes) {
    const std::size_t g = static_cast<std::size_t>(p.grid);
    if (p.grid < 2 || nodes.size() != g * g || p.box_rows.size() != g || p.box_cols.size() != g)
        throw std::invalid_argument("prodeb: interpolate_grid_nodes: expected " + std::to_string(g * g) + " node values for a " + std::to_string(g) +
                                    "x" + std::to_string(g) + " pattern, got " + std::to_string(nodes.size()));
    for (std::size_t k = 0; k < nodes.size(); ++k)
        if (!std::isfinite(nodes[k])) throw std::domain_error("prodeb: interpolate_grid_nodes: node " + std::to_string(k) + " is not finite");
    const double y0 = p.centre_y(0), x0 = p.centre_x(0);
    const double sy = static_cast<double>(p.spacing_y), sx = static_cast<double>(p.spacing_x);
    // Per column: the cell index and the weight along x (shared by every row).
    std::vector<std::size_t> cell_x(p.extent.w);
    std::vector<double> fx(p.extent.w);
    for (std::size_t j = 0; j < p.extent.w; ++j) {
        const double t = (static_cast<double>(j) - x0) / sx;
        const double c = std::clamp(std::floor(t), 0.0, static_cast<double>(g - 2));
        cell_x[j] = static_cast<std::size_t>(c);
        fx[j] = t - c;
    }
    Image out(p.extent);
    parallel_for(p.extent.h, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
            const double t = (static_cast<double>(i) - y0) / sy;
            const double c = std::clamp(std::floor(t), 0.0, static_cast<double>(g - 2));
            const std::size_t r = static_cast<std::size_t>(c);
            const double fy = t - c;
            const double* n0 = nodes.data() + r * g;
            const double* n1 = n0 + g;
            float* row = out.row(i);
            for (std::size_t j = 0; j < p.extent.w; ++j) {
                const std::size_t k = cell_x[j];
                const double a = n0[k] + fx[j] * (n0[k + 1] - n0[k]);
                const double bb = n1[k] + fx[j] * (n1[k + 1] - n1[k]);
                row[j] = static_cast<float>(a + fy * (bb - a));
            }
        }
    });
    return out;
}

PRODEB_END_NAMESPACE
