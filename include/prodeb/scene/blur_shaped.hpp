// SPDX-License-Identifier: MIT
// prodeb — the exact spatially varying blur A for any PSF shape (blur_shape.hpp), and its adjoint.
//
// The scatter form of docs/design.md §3 with a non-separable kernel: source pixel y with s = σ(y)
// sends x(y)·k_s(di, dj)/Z(y) to y + (di, dj) within the shape's window, destinations outside the
// image dropped, Z(y) the sum of the in-image taps (every source keeps its energy: Aᵀ1 = 1). A
// pixel whose window radius is 0 is the identity. Aᵀ is the gather form of the same taps.
//
// ShapedSpatialBlur has SpatialBlur's interface. For the Gaussian shape it *is* SpatialBlur (the
// separable reference, bit for bit); the other shapes run the 2-D code below:
//   A   bands of destination rows; each band visits, in raster order, every source whose window
//       reaches it and adds that source's taps to the band's rows of a padded accumulator, so every
//       destination receives the same additions in the same order whatever the bands: results are
//       bit-identical for any thread count;
//   Aᵀ  each output pixel from its own window, over a zero-padded copy of (scale ⊙) u.
// Cost: Σ_y (2r+1)·ceil((2r+1)/lanes) vector FMAs, as the Gaussian's, plus building a kernel for
// each σ not in the per-thread cache (docs/benchmarks.md). σ up to max_shaped_blur_sigma.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/blur_exact.hpp"
#include "prodeb/scene/blur_shape.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

class ShapedSpatialBlur {
public:
    /// Builds the blur of a σ-map (px) with a shape. Throws std::invalid_argument for a bad shape
    /// or an empty map, std::domain_error for a NaN, infinite, negative or too large σ (the
    /// Gaussian: max_blur_sigma; other shapes: max_shaped_blur_sigma).
    explicit ShapedSpatialBlur(const Image& sigma, const BlurShape& shape = {}) : shape_(shape) {
        validate(shape);
        if (shape.kind == BlurKind::gaussian) {
            gauss_.emplace(sigma);
            return;
        }
        detail::validate_sigma_map(sigma, "ShapedSpatialBlur");
        for (std::size_t i = 0; i < sigma.size(); ++i)
            if (static_cast<double>(sigma[i]) > max_shaped_blur_sigma)
                throw std::domain_error("prodeb: ShapedSpatialBlur: sigma map value " + std::to_string(sigma[i]) + " at " +
                                        detail::pixel_position(i, sigma.width()) + " exceeds the largest sigma of a " +
                                        std::string(to_string(shape.kind)) + " blur, " + std::to_string(max_shaped_blur_sigma) + " px");
        h_ = sigma.height();
        w_ = sigma.width();
        sigma_ = sigma;
        const std::size_t n = h_ * w_;
        r_.resize(n);
        inv_z_.assign(n, 1.0f);
        std::vector<double> cost(h_, 0.0);
        parallel_for(h_, [&](std::size_t b, std::size_t e) {
            detail::ShapeKernelCache cache(shape_);
            for (std::size_t i = b; i < e; ++i) {
                double c = 0.0;
                for (std::size_t j = 0; j < w_; ++j) {
                    const std::size_t idx = i * w_ + j;
                    const detail::ShapeKernel& k = cache.get(sigma_[idx]);
                    r_[idx] = k.r;
                    c += 1.0;
                    if (k.r == 0) continue;
                    const Window win = window(i, j, k.r);
                    double z = 0.0;
                    if (win.nrows() == 2 * static_cast<std::size_t>(k.r) + 1 && win.ncols() == 2 * static_cast<std::size_t>(k.r) + 1) {
                        z = k.total;
                    } else {
                        for (std::size_t q = win.r0; q <= win.r1; ++q) {
                            const float* t = k.row(static_cast<int>(q) - static_cast<int>(i)) + (win.c0 + k.r - j);
                            for (std::size_t m = 0; m < win.ncols(); ++m) z += static_cast<double>(t[m]);
                        }
                    }
                    inv_z_[idx] = static_cast<float>(1.0 / z);
                    c += static_cast<double>(win.nrows() * (detail::round_up_lanes(win.ncols()) / detail::float_lanes));
                }
                cost[i] = c;
            }
        });
        for (int r : r_) rmax_ = std::max(rmax_, r);
        row_cost_.assign(h_ + 1, 0.0);
        for (std::size_t i = 0; i < h_; ++i) row_cost_[i + 1] = row_cost_[i] + cost[i];
    }

    const BlurShape& shape() const noexcept { return shape_; }
    Extent extent() const noexcept { return gauss_ ? gauss_->extent() : Extent{h_, w_}; }
    /// True when every pixel's window has radius 0 (A = Aᵀ = identity).
    bool is_identity() const noexcept { return gauss_ ? gauss_->is_identity() : rmax_ == 0; }
    /// Largest window radius over the map.
    int max_radius() const noexcept { return gauss_ ? gauss_->max_radius() : rmax_; }

    /// out = A x (scatter form). out is resized if needed; out may be x itself.
    void apply(const Image& x, Image& out) const {
        if (gauss_) gauss_->apply(x, out);
        else apply_impl(x, nullptr, out);
    }
    /// out = Aᵀ u (gather form). out is resized if needed; out may be u itself.
    void adjoint(const Image& u, Image& out) const {
        if (gauss_) gauss_->adjoint(u, out);
        else adjoint_impl(u, nullptr, out);
    }
    Image apply(const Image& x) const { Image out; apply(x, out); return out; }
    Image adjoint(const Image& u) const { Image out; adjoint(u, out); return out; }
    /// out = scale ⊙ (A x) in one pass.
    void apply_and_scale(const Image& x, const Image& scale, Image& out) const {
        if (gauss_) return gauss_->apply_and_scale(x, scale, out);
        detail::require_extent(scale, extent(), "ShapedSpatialBlur::apply_and_scale scale");
        apply_impl(x, &scale, out);
    }
    /// out = Aᵀ (scale ⊙ u) in one pass.
    void scale_and_adjoint(const Image& u, const Image& scale, Image& out) const {
        if (gauss_) return gauss_->scale_and_adjoint(u, scale, out);
        detail::require_extent(scale, extent(), "ShapedSpatialBlur::scale_and_adjoint scale");
        adjoint_impl(u, &scale, out);
    }

private:
    using Window = detail::BlurWindow;
    Window window(std::size_t i, std::size_t j, int r) const { return detail::blur_window(i, j, r, h_, w_); }
    // Padded rows: room for a full vector past the last column.
    std::size_t stride() const { return detail::round_up_lanes(w_ + detail::float_lanes); }
    std::size_t band_count() const { return std::max<std::size_t>(1, std::min(num_threads(), h_)); }

    void copy_scaled_row(const float* src, const float* scale, float* dst) const { detail::copy_scaled(src, scale, dst, w_); }

    void identity_impl(const Image& in, const Image* scale, Image& out) const {
        if (&out != &in) detail::ensure_extent(out, extent());
        for (std::size_t i = 0; i < h_; ++i) copy_scaled_row(in.row(i), scale ? scale->row(i) : nullptr, out.row(i));
    }

    void apply_impl(const Image& x_in, const Image* scale, Image& out) const {
        detail::require_extent(x_in, extent(), "ShapedSpatialBlur::apply input");
        check_finite(x_in, "ShapedSpatialBlur::apply input");
        if (rmax_ == 0) { identity_impl(x_in, scale, out); return; }
        Image copy;
        const Image& x = &x_in == &out ? (copy = x_in) : x_in;
        detail::ensure_extent(out, extent());
        const std::size_t S = stride(), parts = band_count();
        std::vector<float> acc(h_ * S, 0.0f);
        parallel_for(parts, [&](std::size_t p0, std::size_t p1) {
            detail::ShapeKernelCache cache(shape_);
            for (std::size_t p = p0; p < p1; ++p) {
                const std::size_t b = detail::band_boundary(row_cost_, p, parts), e = detail::band_boundary(row_cost_, p + 1, parts);
                if (b < e) scatter_band(x, cache, acc.data(), b, e);
                for (std::size_t q = b; q < e; ++q) copy_scaled_row(acc.data() + q * S, scale ? scale->row(q) : nullptr, out.row(q));
            }
        });
    }

    // acc rows [b, e) += the contributions of every source that reaches them, sources in raster order.
    void scatter_band(const Image& x, detail::ShapeKernelCache& cache, float* acc, std::size_t b, std::size_t e) const {
        constexpr std::size_t L = detail::float_lanes;
        const std::size_t R = static_cast<std::size_t>(rmax_), S = stride();
        const std::size_t i_lo = b > R ? b - R : 0, i_hi = std::min(h_, e + R);
        for (std::size_t i = i_lo; i < i_hi; ++i) {
            const float* xr = x.row(i);
            for (std::size_t j = 0; j < w_; ++j) {
                const float v = xr[j];
                if (v == 0.0f) continue;
                const std::size_t idx = i * w_ + j;
                const int r = r_[idx];
                if (r == 0) {
                    if (i >= b && i < e) acc[i * S + j] += v;
                    continue;
                }
                const Window win = window(i, j, r);
                const std::size_t q0 = std::max(win.r0, b), q1 = std::min(win.r1, e - 1);
                if (q0 > q1) continue;
                const detail::ShapeKernel& k = cache.get(sigma_[idx]);
                const simd::vec<float> amp = simd::broadcast(v * inv_z_[idx]);
                const std::size_t nv = detail::round_up_lanes(win.ncols()), off = win.c0 + static_cast<std::size_t>(r) - j;
                for (std::size_t q = q0; q <= q1; ++q) {
                    const float* t = k.row(static_cast<int>(q) - static_cast<int>(i)) + off;
                    float* dst = acc + q * S + win.c0;
                    for (std::size_t m = 0; m < nv; m += L) simd::store(dst + m, simd::fma(amp, simd::load(t + m), simd::load(dst + m)));
                }
            }
        }
    }

    void adjoint_impl(const Image& u_in, const Image* scale, Image& out) const {
        detail::require_extent(u_in, extent(), "ShapedSpatialBlur::adjoint input");
        check_finite(u_in, "ShapedSpatialBlur::adjoint input");
        if (rmax_ == 0) { identity_impl(u_in, scale, out); return; }
        detail::ensure_extent(out, extent());
        const std::size_t S = stride();
        std::vector<float> su(h_ * S, 0.0f);  // (scale ⊙) u, zero past the last column
        for (std::size_t q = 0; q < h_; ++q) copy_scaled_row(u_in.row(q), scale ? scale->row(q) : nullptr, su.data() + q * S);
        constexpr std::size_t L = detail::float_lanes;
        parallel_for(h_, [&](std::size_t b, std::size_t e) {
            detail::ShapeKernelCache cache(shape_);
            for (std::size_t i = b; i < e; ++i) {
                float* orow = out.row(i);
                for (std::size_t j = 0; j < w_; ++j) {
                    const std::size_t idx = i * w_ + j;
                    const int r = r_[idx];
                    if (r == 0) { orow[j] = su[i * S + j]; continue; }
                    const Window win = window(i, j, r);
                    const detail::ShapeKernel& k = cache.get(sigma_[idx]);
                    const std::size_t nv = detail::round_up_lanes(win.ncols()), off = win.c0 + static_cast<std::size_t>(r) - j;
                    simd::vec<float> total = simd::broadcast(0.0f);
                    for (std::size_t q = win.r0; q <= win.r1; ++q) {
                        const float* t = k.row(static_cast<int>(q) - static_cast<int>(i)) + off;
                        const float* src = su.data() + q * S + win.c0;
                        for (std::size_t m = 0; m < nv; m += L) total = simd::fma(simd::load(src + m), simd::load(t + m), total);
                    }
                    orow[j] = simd::hsum(total) * inv_z_[idx];
                }
            }
        });
    }

    BlurShape shape_;
    std::optional<SpatialBlur> gauss_;
    std::size_t h_ = 0, w_ = 0;
    Image sigma_;
    std::vector<int> r_;
    std::vector<float> inv_z_;
    std::vector<double> row_cost_;
    int rmax_ = 0;
};

PRODEB_END_NAMESPACE
