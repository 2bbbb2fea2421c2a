// SPDX-License-Identifier: MIT
// prodeb — structural similarity (docs/design.md §5) and its exact gradient.
//
// SSIM as Wang et al. with a Gaussian window: 11 taps, σ = 1.5 (radius 5), population
// (co)variances, C1 = 0.01², C2 = 0.03², mean of the SSIM map over the image cropped by 5 px
// on each side. This equals scikit-image's structural_similarity(x, y, gaussian_weights=True,
// sigma=1.5, use_sample_covariance=False, data_range=1.0) (tests pin it to values from it).
//
// Why no border handling appears below: the spec's filter uses half-sample-symmetric
// ("reflect") borders, but every map pixel that survives the 5 px crop has its whole 11×11
// window inside the image, so the border rule never reaches the result. We therefore filter
// only the "valid" region ((H−10)×(W−10) outputs), which is exactly the cropped map, and the
// gradient is the exact adjoint of that (a zero-padded "full" filter) — not scikit-image's
// approximate gradient, which ignores the crop.
//
// All arithmetic is in double whatever the pixel type: the variances are differences of
// nearly equal numbers (E[x²] − E[x]², compared with C2 = 9e-4), which float would spoil,
// and finite-difference checks of the gradient need it. The Gaussian filters are separable,
// SIMD over columns, threaded over rows; every output element is computed by the same code
// for any thread count, and sums run in a fixed order, so results do not depend on it.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

PRODEB_BEGIN_NAMESPACE

namespace ssim_detail {

inline constexpr std::size_t radius = 5;              // int(3.5·1.5 + 0.5), as scipy/skimage
inline constexpr std::size_t taps = 2 * radius + 1;   // 11
inline constexpr std::size_t min_size = taps;         // smallest image with a non-empty crop
inline constexpr double sigma = 1.5;
inline constexpr double k1 = 0.01, k2 = 0.03;
inline constexpr double c1 = k1 * k1, c2 = k2 * k2;   // data range 1

/// Normalised 1-D Gaussian window g[k] ∝ exp(−(k−5)²/(2σ²)), k = 0..10 (symmetric).
inline const std::array<double, taps>& window() {
    static const std::array<double, taps> w = [] {
        std::array<double, taps> g{};
        double sum = 0.0;
        for (std::size_t k = 0; k < taps; ++k) {
            const double d = static_cast<double>(k) - static_cast<double>(radius);
            g[k] = std::exp(-0.5 / (sigma * sigma) * d * d);
            sum += g[k];
        }
        for (double& v : g) v /= sum;
        return g;
    }();
    return w;
}

/// out[j] = Σ_k g[k]·in[j+k] for j in [0, n) (reads in[0 .. n+9]).
inline void filter_row(const double* in, double* out, std::size_t n, const double* g) {
    constexpr std::size_t L = simd::width<double>;
    std::size_t j = 0;
    for (; j + L <= n; j += L) {
        simd::vec<double> acc = simd::broadcast(g[0]) * simd::load(in + j);
        for (std::size_t k = 1; k < taps; ++k) acc = simd::fma(simd::broadcast(g[k]), simd::load(in + j + k), acc);
        simd::store(out + j, acc);
    }
    for (; j < n; ++j) {
        double acc = g[0] * in[j];
        for (std::size_t k = 1; k < taps; ++k) acc = std::fma(g[k], in[j + k], acc);
        out[j] = acc;
    }
}

/// out[j] = Σ_k g[k]·in[k·stride + j] for j in [0, n) (11 consecutive rows of a plane).
inline void filter_col(const double* in, std::size_t stride, double* out, std::size_t n, const double* g) {
    constexpr std::size_t L = simd::width<double>;
    std::size_t j = 0;
    for (; j + L <= n; j += L) {
        simd::vec<double> acc = simd::broadcast(g[0]) * simd::load(in + j);
        for (std::size_t k = 1; k < taps; ++k) acc = simd::fma(simd::broadcast(g[k]), simd::load(in + k * stride + j), acc);
        simd::store(out + j, acc);
    }
    for (; j < n; ++j) {
        double acc = g[0] * in[j];
        for (std::size_t k = 1; k < taps; ++k) acc = std::fma(g[k], in[k * stride + j], acc);
        out[j] = acc;
    }
}

/// SSIM of one map pixel from the filtered moments, and (when G) the per-pixel factors of the
/// gradient: dS/dux, dS/duy, dS/duxx (= dS/duyy), dS/duxy, each times `w` (the mean's 1/N).
/// Written without dividing by A1 or A2, which can be zero. V is double or simd::vec<double>.
template <bool G, class V>
inline V pixel(V ux, V uy, V uxx, V uyy, V uxy, V w, V* dux, V* duy, V* dvar, V* dcov) {
    const V two(2.0), C1(c1), C2(c2);
    const V vx = uxx - ux * ux, vy = uyy - uy * uy, vxy = uxy - ux * uy;
    const V a1 = two * ux * uy + C1, a2 = two * vxy + C2;
    const V b1 = ux * ux + uy * uy + C1, b2 = vx + vy + C2;
    const V inv_b1 = V(1.0) / b1, inv_b2 = V(1.0) / b2;
    const V inv_d = inv_b1 * inv_b2;
    const V s = a1 * a2 * inv_d;
    if constexpr (G) {
        // ∂S/∂ux = [2uy(A2−A1) + 2ux·S·(B1−B2)]/D, ∂S/∂uy symmetric; ∂S/∂uxx = −S/B2; ∂S/∂uxy = 2A1/D.
        const V wd = w * inv_d;
        const V da = a2 - a1, sb = s * (b1 - b2);
        *dux = two * wd * (uy * da + ux * sb);
        *duy = two * wd * (ux * da + uy * sb);
        *dvar = -(w * s * inv_b2);
        *dcov = two * wd * a1;
    }
    return s;
}

/// Grow-only scratch reused across calls (one per calling thread). Why: at training sizes the
/// buffers are megabytes, and a fresh allocation per call goes through mmap, whose page faults
/// cost more than the whole SSIM computation. Contents are not zeroed on reuse.
struct Workspace {
    AlignedBuffer<double> hpass, maps, bpass, row_sum;
    static double* get(AlignedBuffer<double>& b, std::size_t n) {
        if (b.size() < n) b = AlignedBuffer<double>(n);
        return b.data();
    }
};
inline Workspace& workspace() {
    thread_local Workspace ws;
    return ws;
}

inline void check_inputs(std::size_t h, std::size_t w) {
    if (h < min_size || w < min_size)
        throw std::invalid_argument("prodeb: ssim: images must be at least 11x11 (the 11-tap Gaussian window), got " + to_string(Extent{h, w}));
}

/// Value and the gradients whose output pointer is non-null.
template <class T>
double ssim_impl(const BasicImage<T>& x, const BasicImage<T>& y, BasicImage<T>* grad_x, BasicImage<T>* grad_y) {
    static_assert(std::is_floating_point_v<T>, "prodeb: ssim needs floating-point images");
    require_same_size(x, y, "ssim");
    check_inputs(x.height(), x.width());
    if (grad_x && grad_x == grad_y) throw std::invalid_argument("prodeb: ssim: grad_x and grad_y must be different images");
    check_finite(x, "ssim: first image");
    check_finite(y, "ssim: second image");

    using V = simd::vec<double>;
    constexpr std::size_t L = simd::width<double>;
    const double* g = window().data();
    const std::size_t H = x.height(), W = x.width();
    const std::size_t oh = H - 2 * radius, ow = W - 2 * radius;  // the cropped (valid) map
    const double w = 1.0 / (static_cast<double>(oh) * static_cast<double>(ow));
    const bool want = grad_x || grad_y;

    // Horizontal pass of the five moment images x, y, x², y², xy: planes of H×ow.
    constexpr std::size_t P = 5;
    Workspace& ws = workspace();
    double* const hpass = Workspace::get(ws.hpass, P * H * ow);
    parallel_for(H, [&](std::size_t r0, std::size_t r1) {
        AlignedBuffer<double> line(P * W);
        double* in[P];
        for (std::size_t p = 0; p < P; ++p) in[p] = line.data() + p * W;
        for (std::size_t r = r0; r < r1; ++r) {
            const T* xr = x.row(r);
            const T* yr = y.row(r);
            for (std::size_t c = 0; c < W; ++c) {
                const double a = static_cast<double>(xr[c]), b = static_cast<double>(yr[c]);
                in[0][c] = a;
                in[1][c] = b;
                in[2][c] = a * a;
                in[3][c] = b * b;
                in[4][c] = a * b;
            }
            for (std::size_t p = 0; p < P; ++p) filter_row(in[p], hpass + (p * H + r) * ow, ow, g);
        }
    });

    // Gradient factor maps, zero-padded by 10 on every side so that the adjoint of the valid
    // filter is again a valid filter: (H+10)×(W+10), map pixel (i, j) at (i+10, j+10).
    // Order: [dux if grad_x] [duy if grad_y] dvar dcov.
    const std::size_t ph = H + 2 * radius, pw = W + 2 * radius;
    const std::size_t nmaps = want ? (grad_x ? 1u : 0u) + (grad_y ? 1u : 0u) + 2u : 0u;
    double* const maps = Workspace::get(ws.maps, nmaps * ph * pw);
    const std::size_t m_dux = 0, m_duy = grad_x ? 1 : 0, m_dvar = nmaps - 2, m_dcov = nmaps - 1;
    auto map_row = [&](std::size_t m, std::size_t i) { return maps + (m * ph + i + 2 * radius) * pw + 2 * radius; };
    // Zero padding: the 10 rows above and below the map; the side columns are zeroed per row.
    for (std::size_t mm = 0; mm < nmaps; ++mm) {
        std::memset(maps + mm * ph * pw, 0, 2 * radius * pw * sizeof(double));
        std::memset(maps + (mm * ph + ph - 2 * radius) * pw, 0, 2 * radius * pw * sizeof(double));
    }

    // Vertical pass, SSIM map and per-row sums (rows summed in order afterwards).
    double* const row_sum = Workspace::get(ws.row_sum, oh);
    parallel_for(oh, [&](std::size_t i0, std::size_t i1) {
        AlignedBuffer<double> u(P * ow);
        double* m[P];
        for (std::size_t p = 0; p < P; ++p) m[p] = u.data() + p * ow;
        for (std::size_t i = i0; i < i1; ++i) {
            for (std::size_t p = 0; p < P; ++p) filter_col(hpass + (p * H + i) * ow, ow, m[p], ow, g);
            double* ox = want && grad_x ? map_row(m_dux, i) : nullptr;
            double* oy = want && grad_y ? map_row(m_duy, i) : nullptr;
            double* ov = want ? map_row(m_dvar, i) : nullptr;
            double* oc = want ? map_row(m_dcov, i) : nullptr;
            for (double* o : {ox, oy, ov, oc})
                if (o) {
                    std::memset(o - 2 * radius, 0, 2 * radius * sizeof(double));
                    std::memset(o + ow, 0, 2 * radius * sizeof(double));
                }
            V vsum(0.0);
            std::size_t j = 0;
            for (; j + L <= ow; j += L) {
                const V ux = simd::load(m[0] + j), uy = simd::load(m[1] + j), uxx = simd::load(m[2] + j), uyy = simd::load(m[3] + j),
                        uxy = simd::load(m[4] + j);
                if (want) {
                    V dx, dy, dv, dc;
                    vsum += pixel<true>(ux, uy, uxx, uyy, uxy, V(w), &dx, &dy, &dv, &dc);
                    if (ox) simd::store(ox + j, dx);
                    if (oy) simd::store(oy + j, dy);
                    simd::store(ov + j, dv);
                    simd::store(oc + j, dc);
                } else {
                    vsum += pixel<false, V>(ux, uy, uxx, uyy, uxy, V(w), nullptr, nullptr, nullptr, nullptr);
                }
            }
            double s = simd::hsum(vsum);
            for (; j < ow; ++j) {
                if (want) {
                    double dx, dy, dv, dc;
                    s += pixel<true>(m[0][j], m[1][j], m[2][j], m[3][j], m[4][j], w, &dx, &dy, &dv, &dc);
                    if (ox) ox[j] = dx;
                    if (oy) oy[j] = dy;
                    ov[j] = dv;
                    oc[j] = dc;
                } else {
                    s += pixel<false, double>(m[0][j], m[1][j], m[2][j], m[3][j], m[4][j], w, nullptr, nullptr, nullptr, nullptr);
                }
            }
            row_sum[i] = s;
        }
    });
    double total = 0.0;
    for (std::size_t i = 0; i < oh; ++i) total += row_sum[i];
    const double value = total * w;
    if (!want) return value;

    // Backward: Gᵀ of each factor map = valid filter of its zero-padded version (g is symmetric).
    // Horizontal pass: (H+10)×W per map; only the rows holding map data are non-zero.
    double* const bpass = Workspace::get(ws.bpass, nmaps * ph * W);
    for (std::size_t mm = 0; mm < nmaps; ++mm) {
        std::memset(bpass + mm * ph * W, 0, 2 * radius * W * sizeof(double));
        std::memset(bpass + (mm * ph + ph - 2 * radius) * W, 0, 2 * radius * W * sizeof(double));
    }
    parallel_for(oh, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i)
            for (std::size_t mm = 0; mm < nmaps; ++mm)
                filter_row(maps + (mm * ph + i + 2 * radius) * pw, bpass + (mm * ph + i + 2 * radius) * W, W, g);
    });
    // Vertical pass and the chain rule through the moments:
    //   ∂/∂x = Gᵀdux + 2x·Gᵀdvar + y·Gᵀdcov,   ∂/∂y = Gᵀduy + 2y·Gᵀdvar + x·Gᵀdcov.
    // Outputs are written in place when they already have the right size (no allocation in a
    // training loop), into a fresh image when they alias an input (assigned at the end).
    BasicImage<T> fresh_x, fresh_y;
    auto target = [&](BasicImage<T>* out, BasicImage<T>& fresh) -> BasicImage<T>* {
        if (!out) return nullptr;
        if (out == &x || out == &y) { fresh.resize(H, W); return &fresh; }
        if (out->height() != H || out->width() != W) out->resize(H, W);
        return out;
    };
    BasicImage<T>* const gx = target(grad_x, fresh_x);
    BasicImage<T>* const gy = target(grad_y, fresh_y);
    parallel_for(H, [&](std::size_t q0, std::size_t q1) {
        AlignedBuffer<double> tmp(nmaps * W);
        for (std::size_t q = q0; q < q1; ++q) {
            for (std::size_t mm = 0; mm < nmaps; ++mm) filter_col(bpass + (mm * ph + q) * W, W, tmp.data() + mm * W, W, g);
            const double* gv = tmp.data() + m_dvar * W;
            const double* gc = tmp.data() + m_dcov * W;
            const T* xr = x.row(q);
            const T* yr = y.row(q);
            if (grad_x) {
                const double* ga = tmp.data() + m_dux * W;
                T* o = gx->row(q);
                for (std::size_t c = 0; c < W; ++c)
                    o[c] = static_cast<T>(ga[c] + 2.0 * static_cast<double>(xr[c]) * gv[c] + static_cast<double>(yr[c]) * gc[c]);
            }
            if (grad_y) {
                const double* ga = tmp.data() + m_duy * W;
                T* o = gy->row(q);
                for (std::size_t c = 0; c < W; ++c)
                    o[c] = static_cast<T>(ga[c] + 2.0 * static_cast<double>(yr[c]) * gv[c] + static_cast<double>(xr[c]) * gc[c]);
            }
        }
    });
    if (gx == &fresh_x) *grad_x = std::move(fresh_x);
    if (gy == &fresh_y) *grad_y = std::move(fresh_y);
    return value;
}

}  // namespace ssim_detail

/// Mean SSIM of x and y (docs/design.md §5), in [−1, 1]; 1 for identical images. Both images must
/// have the same size, at least 11×11. Throws std::invalid_argument for bad sizes and
/// std::domain_error for NaN/Inf pixels. Symmetric in x and y.
template <class T>
double ssim(const BasicImage<T>& x, const BasicImage<T>& y) {
    return ssim_detail::ssim_impl<T>(x, y, nullptr, nullptr);
}

/// Mean SSIM and its exact gradient with respect to x (into *grad_x) and/or y (into *grad_y);
/// pass nullptr for a gradient that is not wanted. The gradients are resized to the image
/// size (written in place when already that size); they may be the input images themselves.
/// Scratch (about 13·H·W doubles with both gradients) is kept per calling thread for reuse.
template <class T>
double ssim(const BasicImage<T>& x, const BasicImage<T>& y, std::type_identity_t<BasicImage<T>>* grad_x,
            std::type_identity_t<BasicImage<T>>* grad_y) {
    return ssim_detail::ssim_impl<T>(x, y, grad_x, grad_y);
}

PRODEB_END_NAMESPACE
