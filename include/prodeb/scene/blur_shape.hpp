// SPDX-License-Identifier: MIT
// prodeb — the shape of the defocus blur's point-spread function (blur families beyond the
// Gaussian of docs/design.md §3).
//
// Every shape is sized by the same σ-map, σ in pixels, and is built so that σ keeps its meaning:
// the PSF's second moment per axis is σ² (for the ellipse: along its major axis). A Gaussian σ
// calibrated from a dot pattern by moments (calibration/dot_fit.hpp) is therefore the σ of the map
// whatever the true shape — what a user of the classical methods would have.
//
//   gaussian    exp(−d²/2σ²), |di|, |dj| ≤ ceil(3σ)                            (the reference A)
//   pillbox     geometric defocus: a uniform disc of radius ρ = 2σ (per-axis variance ρ²/4 = σ²),
//               anti-aliased: k(d) = clamp(ρ + ½ − |d|, 0, 1), |di|, |dj| ≤ ceil(ρ + ½) − 1
//   elliptical  an anisotropic Gaussian, σ along the major axis, aspect·σ across it, the major axis
//               at `angle_degrees` from the image's +x (column) axis towards +y (down)
//   mixture     (1 − m)·gaussian + m·pillbox, each normalised to unit mass over its full window
//
// A kernel's taps are the same float values wherever they are used (scatter, gather and the
// normalisers Z), so the adjoint is exact and Aᵀ1 = 1 holds to rounding (blur_shaped.hpp).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/simd.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

PRODEB_BEGIN_NAMESPACE

enum class BlurKind { gaussian, pillbox, elliptical, mixture };

inline constexpr std::string_view to_string(BlurKind k) noexcept {
    switch (k) {
        case BlurKind::gaussian: return "gaussian";
        case BlurKind::pillbox: return "pillbox";
        case BlurKind::elliptical: return "elliptical";
        case BlurKind::mixture: return "mixture";
    }
    return "?";
}

struct BlurShape {
    BlurKind kind = BlurKind::gaussian;
    double aspect = 0.5;          ///< elliptical: σ across / σ along the major axis, in (0, 1]
    double angle_degrees = 30.0;  ///< elliptical: direction of the major axis (any finite value)
    double pillbox_share = 0.5;   ///< mixture: the pillbox's share m, in [0, 1]

    bool operator==(const BlurShape&) const = default;
};

/// Largest σ (px) a non-Gaussian shape accepts: its taps are not separable, so a kernel of
/// (6σ+1)² floats is built per distinct σ (64 px: 385² taps, 0.6 MB). The Gaussian accepts up to
/// max_blur_sigma.
inline constexpr double max_shaped_blur_sigma = 64.0;

/// Throws std::invalid_argument naming the bad field.
inline void validate(const BlurShape& s) {
    if (s.kind == BlurKind::elliptical) {
        if (!std::isfinite(s.aspect) || !(s.aspect > 0.0) || s.aspect > 1.0)
            throw std::invalid_argument("prodeb: BlurShape: elliptical aspect " + std::to_string(s.aspect) + " must be in (0, 1]");
        if (!std::isfinite(s.angle_degrees)) throw std::invalid_argument("prodeb: BlurShape: elliptical angle must be finite");
    }
    if (s.kind == BlurKind::mixture && !(std::isfinite(s.pillbox_share) && s.pillbox_share >= 0.0 && s.pillbox_share <= 1.0))
        throw std::invalid_argument("prodeb: BlurShape: mixture pillbox share " + std::to_string(s.pillbox_share) + " must be in [0, 1]");
}

namespace detail {

inline int pillbox_radius(double s) {
    const double rho = 2.0 * s;
    return rho > 0.5 ? static_cast<int>(std::ceil(rho + 0.5)) - 1 : 0;
}

/// Window radius of a shape at σ = s (s validated): 0 means the identity at that pixel.
inline int shape_radius(const BlurShape& shape, float s) {
    if (shape.kind == BlurKind::pillbox) return pillbox_radius(static_cast<double>(s));
    return blur_radius(s);  // gaussian, elliptical, mixture (ceil(3σ) ≥ the pillbox's radius)
}

/// The (2r+1)² taps of one σ, row-major with `stride` floats per row (zeros past 2r+1, room for
/// a full vector read from any offset of the window), and their sum in double.
struct ShapeKernel {
    float sigma = -1.0f;
    int r = 0;
    std::size_t stride = 0;
    std::vector<float> taps;
    double total = 0.0;

    const float* row(int di) const { return taps.data() + static_cast<std::size_t>(di + r) * stride; }
};

namespace shape_detail {
// One row of a kernel, lane-wise in float: taps t < n of row di (dj = t − r), zeros after.
enum class Profile { gaussian, pillbox, elliptical };
inline void kernel_row(Profile pr, const BlurShape& shape, float s, int r, int di, float* row, std::size_t n, std::size_t stride) {
    alignas(64) static constexpr float iota[64] = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 14, 15,
                                                   16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31,
                                                   32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47,
                                                   48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63};
    static_assert(float_lanes <= 64);
    using V = simd::vec<float>;
    const V lane = simd::load_aligned(iota), half = simd::broadcast(-0.5f), zero = simd::broadcast(0.0f), one = simd::broadcast(1.0f);
    const float fdi = static_cast<float>(di);
    const double pi = 3.14159265358979323846, th = shape.angle_degrees * pi / 180.0;
    const double minor = shape.aspect * static_cast<double>(s);
    const V inv_s = simd::broadcast(static_cast<float>(1.0 / static_cast<double>(s)));
    const V inv_b = simd::broadcast(minor > 1e-30 ? static_cast<float>(1.0 / minor) : 1e30f);
    const V c = simd::broadcast(static_cast<float>(std::cos(th))), sn = simd::broadcast(static_cast<float>(std::sin(th)));
    const V rim = simd::broadcast(static_cast<float>(2.0 * static_cast<double>(s) + 0.5)), vdi = simd::broadcast(fdi);
    for (std::size_t t = 0; t < n; t += float_lanes) {
        const V dj = simd::broadcast(static_cast<float>(static_cast<long>(t) - r)) + lane;
        V v;
        switch (pr) {
            case Profile::gaussian: {
                const V a = vdi * inv_s, b = dj * inv_s;
                v = simd::exp(half * (a * a + b * b));
                break;
            }
            case Profile::pillbox: v = simd::min(one, simd::max(zero, rim - simd::sqrt(vdi * vdi + dj * dj))); break;
            case Profile::elliptical: {
                const V u = (dj * c + vdi * sn) * inv_s, w = (vdi * c - dj * sn) * inv_b;
                v = simd::exp(half * (u * u + w * w));
                break;
            }
        }
        simd::store(row + t, v);
    }
    std::fill(row + n, row + stride, 0.0f);
}
}  // namespace shape_detail

inline void build_shape_kernel(const BlurShape& shape, float s, ShapeKernel& k) {
    using shape_detail::Profile;
    const int r = shape_radius(shape, s);
    const std::size_t n = 2 * static_cast<std::size_t>(r) + 1;
    k.sigma = s;
    k.r = r;
    k.stride = round_up_lanes(n) + float_lanes;
    k.taps.assign(n * k.stride, 0.0f);
    if (r == 0) {
        k.taps[0] = 1.0f;
        k.total = 1.0;
        return;
    }
    auto fill = [&](Profile pr, std::vector<float>& taps) {
        for (int di = -r; di <= r; ++di) shape_detail::kernel_row(pr, shape, s, r, di, taps.data() + static_cast<std::size_t>(di + r) * k.stride, n, k.stride);
    };
    auto sum = [&](const std::vector<float>& taps) {
        double z = 0.0;
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < n; ++j) z += static_cast<double>(taps[i * k.stride + j]);
        return z;
    };
    switch (shape.kind) {
        case BlurKind::gaussian: fill(Profile::gaussian, k.taps); break;
        case BlurKind::pillbox: fill(Profile::pillbox, k.taps); break;
        case BlurKind::elliptical: fill(Profile::elliptical, k.taps); break;
        case BlurKind::mixture: {
            std::vector<float> p(k.taps.size());
            fill(Profile::gaussian, k.taps);
            fill(Profile::pillbox, p);
            const float wg = static_cast<float>((1.0 - shape.pillbox_share) / sum(k.taps)), wp = static_cast<float>(shape.pillbox_share / sum(p));
            for (std::size_t i = 0; i < k.taps.size(); ++i) k.taps[i] = wg * k.taps[i] + wp * p[i];
            break;
        }
    }
    k.total = sum(k.taps);
}

/// A small direct-mapped cache of kernels by σ (σ-maps from 8-bit depth have few distinct values;
/// continuous ones miss and rebuild). One per thread.
class ShapeKernelCache {
public:
    explicit ShapeKernelCache(const BlurShape& shape) : shape_(shape) {}
    const ShapeKernel& get(float s) {
        ShapeKernel& k = slots_[hash(s)];
        if (k.sigma != s) build_shape_kernel(shape_, s, k);
        return k;
    }

private:
    static constexpr std::size_t slots = 32;
    static std::size_t hash(float s) {
        std::uint32_t b = 0;
        std::memcpy(&b, &s, sizeof b);
        return (b * 2654435761u) >> 27;  // top 5 bits: 32 slots
    }
    BlurShape shape_;
    ShapeKernel slots_[slots];
};

}  // namespace detail
PRODEB_END_NAMESPACE
