// SPDX-License-Identifier: MIT
// prodeb — where the depth maps of training scenes come from (docs/design.md §6): files, procedural
// surfaces, augmentations of either, and the random focus.
//
// Every depth map is in [0, 255] (0 nearest). A procedural map is a surface drawn with random
// parameters from a SceneRng, then mapped linearly onto a random span [lo, hi] ⊂ [0, 255] at least
// `min_span` wide, so shapes appear at every distance and depth contrast:
//
//   tilted_plane   a plane in a random direction (a screen at an angle to the projector);
//   two_planes     two planes meeting at a crease (a ridge or a valley, e.g. a room corner);
//   sphere_cap     part of a sphere, bulging towards or away from the projector;
//   cylinder       part of a cylinder (a column, a curved screen), random axis;
//   random_field   a smooth random surface: a sum of 6 cosines of random low frequency
//                  (0.5…3 cycles across the longer side), direction and phase, amplitude ∝ 1/freq.
//
// All are continuous with a bounded gradient (the caps stop short of the sphere's or cylinder's
// rim, where the slope would be infinite).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/image_io.hpp"
#include "prodeb/scene/augment.hpp"
#include "prodeb/scene/rng.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

PRODEB_BEGIN_NAMESPACE

enum class DepthShape { tilted_plane, two_planes, sphere_cap, cylinder, random_field };
inline constexpr std::array<DepthShape, 5> depth_shapes = {DepthShape::tilted_plane, DepthShape::two_planes, DepthShape::sphere_cap,
                                                           DepthShape::cylinder, DepthShape::random_field};

inline std::string_view to_string(DepthShape s) {
    switch (s) {
        case DepthShape::tilted_plane: return "tilted_plane";
        case DepthShape::two_planes: return "two_planes";
        case DepthShape::sphere_cap: return "sphere_cap";
        case DepthShape::cylinder: return "cylinder";
        case DepthShape::random_field: return "random_field";
    }
    return "unknown";
}

struct ProceduralDepthOptions {
    /// Smallest span hi − lo of the values (in [0, 255]).
    double min_span = 64.0;
};

namespace detail {
inline constexpr double two_pi = 6.283185307179586476925286766559;

// Evaluates f(u, v) at pixel centres; u, v in units of the longer side, centred on the image.
template <class F>
std::vector<double> depth_field(Extent e, F&& f) {
    const double S = static_cast<double>(std::max(e.h, e.w));
    std::vector<double> out(e.h * e.w);
    for (std::size_t i = 0; i < e.h; ++i)
        for (std::size_t j = 0; j < e.w; ++j) {
            const double u = (static_cast<double>(j) + 0.5 - 0.5 * static_cast<double>(e.w)) / S;
            const double v = (static_cast<double>(i) + 0.5 - 0.5 * static_cast<double>(e.h)) / S;
            out[i * e.w + j] = f(u, v);
        }
    return out;
}

/// Maps f linearly onto [lo, hi] (a constant field becomes (lo + hi)/2).
inline Image span_field(const std::vector<double>& f, Extent e, double lo, double hi) {
    const auto [mn, mx] = std::minmax_element(f.begin(), f.end());
    const double fmin = *mn, fmax = *mx;
    Image out(e);
    for (std::size_t i = 0; i < f.size(); ++i) {
        const double v = fmax > fmin ? lo + (f[i] - fmin) * ((hi - lo) / (fmax - fmin)) : 0.5 * (lo + hi);
        // min/max only absorb the last-bit rounding of the affine map: v is in [lo, hi] exactly.
        out[i] = static_cast<float>(std::min(hi, std::max(lo, v)));
    }
    return out;
}

/// The largest |a·u + b·v − c| over the image's corners (the extreme of a linear function).
inline double max_abs_over_corners(Extent e, double a, double b, double c) {
    const double S = static_cast<double>(std::max(e.h, e.w));
    const double hu = 0.5 * static_cast<double>(e.w) / S, hv = 0.5 * static_cast<double>(e.h) / S;
    double m = 0.0;
    for (double u : {-hu, hu})
        for (double v : {-hv, hv}) m = std::max(m, std::fabs(a * u + b * v - c));
    return m;
}

/// Sum of 6 random low-frequency cosines (unnormalised).
inline std::vector<double> cosine_field(Extent e, SceneRng& rng) {
    struct Wave {
        double ku, kv, phase, amp;
    };
    std::array<Wave, 6> waves;
    for (Wave& w : waves) {
        const double k = rng.uniform(0.5, 3.0), dir = rng.uniform(0.0, two_pi);
        w = {k * std::cos(dir), k * std::sin(dir), rng.uniform(0.0, two_pi), rng.uniform(0.5, 1.0) / k};
    }
    return depth_field(e, [&](double u, double v) {
        double s = 0.0;
        for (const Wave& w : waves) s += w.amp * std::cos(two_pi * (w.ku * u + w.kv * v) + w.phase);
        return s;
    });
}
}  // namespace detail

/// A smooth random field (the random_field surface) mapped onto [lo, hi].
inline Image smooth_random_field(Extent e, SceneRng& rng, double lo, double hi) {
    if (e.h == 0 || e.w == 0) throw std::invalid_argument("prodeb: smooth_random_field: empty extent");
    return detail::span_field(detail::cosine_field(e, rng), e, lo, hi);
}

/// A procedural depth map of the given shape with random parameters (see the file comment).
inline Image procedural_depth(DepthShape shape, Extent e, SceneRng& rng, const ProceduralDepthOptions& o = {}) {
    if (e.h == 0 || e.w == 0) throw std::invalid_argument("prodeb: procedural_depth: empty extent");
    if (!std::isfinite(o.min_span) || o.min_span < 0.0 || o.min_span > 255.0)
        throw std::invalid_argument("prodeb: procedural_depth: min_span " + std::to_string(o.min_span) + " must be in [0, 255]");
    const double span = rng.uniform(o.min_span, 255.0);
    const double lo = rng.uniform(0.0, 255.0 - span), hi = lo + span;
    using detail::two_pi;
    std::vector<double> f;
    switch (shape) {
        case DepthShape::tilted_plane: {
            const double t = rng.uniform(0.0, two_pi), a = std::cos(t), b = std::sin(t);
            f = detail::depth_field(e, [&](double u, double v) { return a * u + b * v; });
            break;
        }
        case DepthShape::two_planes: {
            const double t = rng.uniform(0.0, two_pi), a = std::cos(t), b = std::sin(t);
            const double c = rng.uniform(-0.25, 0.25), s1 = rng.uniform(0.3, 1.0), s2 = rng.uniform(0.3, 1.0);
            const double sign = rng.bernoulli(0.5) ? 1.0 : -1.0;  // valley or ridge
            f = detail::depth_field(e, [&](double u, double v) {
                const double d = a * u + b * v - c;
                return sign * (d < 0.0 ? -s1 * d : s2 * d);
            });
            break;
        }
        case DepthShape::sphere_cap: {
            const double cu = rng.uniform(-0.3, 0.3), cv = rng.uniform(-0.3, 0.3);
            const double S = static_cast<double>(std::max(e.h, e.w));
            const double hu = 0.5 * static_cast<double>(e.w) / S, hv = 0.5 * static_cast<double>(e.h) / S;
            double dmax = 0.0;
            for (double u : {-hu, hu})
                for (double v : {-hv, hv}) dmax = std::max(dmax, std::hypot(u - cu, v - cv));
            const double R = dmax * rng.uniform(1.1, 3.0);  // rim outside the image: slope ≤ 1/sqrt(1.1² − 1)
            const double sign = rng.bernoulli(0.5) ? 1.0 : -1.0;
            f = detail::depth_field(e, [&](double u, double v) {
                const double r2 = (u - cu) * (u - cu) + (v - cv) * (v - cv);
                return sign * (R - std::sqrt(R * R - r2));
            });
            break;
        }
        case DepthShape::cylinder: {
            const double t = rng.uniform(0.0, two_pi), a = std::cos(t), b = std::sin(t), c = rng.uniform(-0.3, 0.3);
            const double R = std::max(detail::max_abs_over_corners(e, a, b, c), 1e-6) * rng.uniform(1.1, 3.0);
            const double sign = rng.bernoulli(0.5) ? 1.0 : -1.0;
            f = detail::depth_field(e, [&](double u, double v) {
                const double d = a * u + b * v - c;
                return sign * (R - std::sqrt(R * R - d * d));
            });
            break;
        }
        case DepthShape::random_field: f = detail::cosine_field(e, rng); break;
        default: throw std::invalid_argument("prodeb: procedural_depth: unknown shape");
    }
    return detail::span_field(f, e, lo, hi);
}

/// A procedural depth map of a shape drawn uniformly from depth_shapes (reported in *shape).
inline Image random_procedural_depth(Extent e, SceneRng& rng, DepthShape* shape = nullptr, const ProceduralDepthOptions& o = {}) {
    const DepthShape s = depth_shapes[rng.below(depth_shapes.size())];
    if (shape) *shape = s;
    return procedural_depth(s, e, rng, o);
}

/// A depth map file in [0, 255] units (read_depth: 8/16-bit files map value/maxval·255; PFM as
/// stored; a colour file as `colour` says). Throws std::runtime_error naming the file when it cannot
/// be read, is a refused colour file or holds a value outside [0, 255].
inline Image load_depth_map(const std::string& path, const ReadOptions& o = {}, ColourDepth colour = ColourDepth::luma) {
    Image d = read_depth(path, o, colour);
    for (std::size_t i = 0; i < d.size(); ++i)
        if (!(d[i] >= 0.0f && d[i] <= 255.0f))
            throw std::runtime_error("prodeb: '" + path + "': depth value " + std::to_string(d[i]) + " at row " + std::to_string(i / d.width()) +
                                     ", column " + std::to_string(i % d.width()) + " is outside [0, 255]");
    return d;
}

struct DepthAugmentOptions {
    /// The map is scaled by a factor drawn uniformly from [max(scale_min, cover), max(that, scale_max)],
    /// "cover" being the smallest factor at which the crop fits.
    double scale_min = 0.5, scale_max = 1.5;
    bool flips = true;      ///< mirror left–right and/or top–bottom, each with probability ½
    bool rotations = true;  ///< turn by 0, 90, 180 or 270°, uniformly
};

/// A random crop of extent `crop` of a depth map after random scaling, flips and a quarter turn.
/// Draws, in order: turn, horizontal flip, vertical flip, scale, crop row, crop column.
inline Image augmented_depth_crop(const Image& depth, Extent crop, SceneRng& rng, const DepthAugmentOptions& o = {}) {
    if (depth.empty() || crop.h == 0 || crop.w == 0) throw std::invalid_argument("prodeb: augmented_depth_crop: empty depth map or crop");
    if (!(std::isfinite(o.scale_min) && std::isfinite(o.scale_max) && o.scale_min > 0.0 && o.scale_max > 0.0))
        throw std::invalid_argument("prodeb: augmented_depth_crop: scale range must be finite and > 0");
    const int turns = o.rotations ? static_cast<int>(rng.below(4)) : 0;
    const bool fh = o.flips && rng.bernoulli(0.5);
    const bool fv = o.flips && rng.bernoulli(0.5);
    // The window before the turn: an odd turn swaps its sides.
    const std::size_t ch = turns % 2 ? crop.w : crop.h, cw = turns % 2 ? crop.h : crop.w;
    const double H = static_cast<double>(depth.height()), W = static_cast<double>(depth.width());
    const double cover = std::max(static_cast<double>(ch) / H, static_cast<double>(cw) / W);
    const double lo = std::max(o.scale_min, cover), hi = std::max(lo, o.scale_max);
    const double s = rng.uniform(lo, hi);
    const std::size_t hs = std::max(ch, static_cast<std::size_t>(std::floor(H * s))), ws = std::max(cw, static_cast<std::size_t>(std::floor(W * s)));
    const std::size_t y0 = static_cast<std::size_t>(rng.below(hs - ch + 1)), x0 = static_cast<std::size_t>(rng.below(ws - cw + 1));
    Image out = resample(depth, s, s, y0, x0, ch, cw);
    if (fh) out = flip_horizontal(out);
    if (fv) out = flip_vertical(out);
    return rotate90(out, turns);
}

/// Where the focus h of a training scene may lie.
enum class FocusRange {
    depth_range,  ///< uniform over [min D, max D] of the scene's depth map (the default)
    full_range    ///< uniform over [0, 255] (the paper's "random value between 0 to 255")
};

/// A random focus h in [0, 255] for a depth map.
inline double random_focus(const Image& depth, SceneRng& rng, FocusRange range = FocusRange::depth_range) {
    if (range == FocusRange::full_range) return rng.uniform(0.0, 255.0);
    if (depth.empty()) throw std::invalid_argument("prodeb: random_focus: empty depth map");
    const auto [mn, mx] = std::minmax_element(depth.data(), depth.data() + depth.size());
    return rng.uniform(static_cast<double>(*mn), static_cast<double>(*mx));
}

PRODEB_END_NAMESPACE
