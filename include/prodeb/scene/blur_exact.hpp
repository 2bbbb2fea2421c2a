// SPDX-License-Identifier: MIT
// prodeb — the exact spatially varying Gaussian blur A of the forward model and its adjoint (docs/design.md §3).
//
// Scatter form: source pixel y with s = σ(y) sends x(y)·g(di)·g(dj)/Z(y) to y + (di, dj),
// g(d) = exp(−d²/2s²), |di|, |dj| ≤ r = ceil(3s); destinations outside the image are dropped and
// Z(y) is the sum of g(di)g(dj) over the in-image part of the window, so every source keeps all its
// energy (Aᵀ1 = 1). s = 0 is the identity. Aᵀ is the gather form of the same weights.
//
// Because the in-image window is a rectangle, Z(y) = Zrow(y)·Zcol(y) (each summed in double) and
// each source's weights are the outer product of one row of taps and one column of taps. Both
// operators vectorise along the window row (dj), with the taps computed per source by one vector exp
// (and reused while neighbouring sources share σ and border clipping).
//
// Threads: A is computed as bands of destination rows; each band visits, in raster order, every
// source whose window reaches it and adds only that source's contributions to the band's rows (held
// in a ring of 2R+1 rows, R the largest radius). Every destination pixel therefore receives the same
// additions in the same order whatever the band boundaries, so results are bit-identical for any
// thread count. Aᵀ computes each output pixel from its own window, independently. Bands are
// balanced by the window cost of their rows. Scratch memory is O(R·width) per thread.
//
// Cost: about Σ_y (2r+1)·ceil((2r+1)/lanes) vector FMAs (windows clipped to the image), so it grows
// like σ² for large σ; see benchmarks/bench_blur.cpp for times. σ is accepted up to max_sigma.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

PRODEB_BEGIN_NAMESPACE

class SpatialBlur {
public:
    /// Largest accepted σ in pixels (a larger one throws std::domain_error).
    static constexpr double max_sigma = max_blur_sigma;

    /// Precomputes r and 1/Z for every source pixel. Throws std::domain_error for a NaN, infinite,
    /// negative or too large σ, std::invalid_argument for an empty map.
    explicit SpatialBlur(const Image& sigma) {
        detail::validate_sigma_map(sigma, "SpatialBlur");
        h_ = sigma.height();
        w_ = sigma.width();
        const std::size_t n = h_ * w_;
        inv_s_.resize(n);
        inv_z_.assign(n, 1.0f);
        r_.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            r_[i] = detail::blur_radius(sigma[i]);
            inv_s_[i] = detail::inverse_sigma(sigma[i]);
            rmax_ = std::max(rmax_, r_[i]);
        }
        identity_ = rmax_ == 0;
        row_cost_.assign(h_ + 1, 0.0);
        if (identity_) {
            for (std::size_t i = 0; i < h_; ++i) row_cost_[i + 1] = row_cost_[i] + static_cast<double>(w_);
            return;
        }
        std::vector<double> cost(h_, 0.0);
        parallel_for(h_, [&](std::size_t b, std::size_t e) {
            detail::TapCache hc(max_taps(w_)), vc(max_taps(h_));
            for (std::size_t i = b; i < e; ++i) {
                double c = 0.0;
                for (std::size_t j = 0; j < w_; ++j) {
                    const std::size_t idx = i * w_ + j;
                    const int r = r_[idx];
                    if (r == 0) { c += 1.0; continue; }
                    const Window win = window(i, j, r);
                    hc.get(inv_s_[idx], win.col_d0(j), win.ncols());
                    const double zc = hc.sum();
                    const double zr = win.square(i, j) ? zc : (vc.get(inv_s_[idx], win.row_d0(i), win.nrows()), vc.sum());
                    inv_z_[idx] = static_cast<float>(1.0 / (zr * zc));
                    c += 1.0 + static_cast<double>(win.nrows() * (detail::round_up_lanes(win.ncols()) / detail::float_lanes));
                }
                cost[i] = c;
            }
        });
        for (std::size_t i = 0; i < h_; ++i) row_cost_[i + 1] = row_cost_[i] + cost[i];
    }

    Extent extent() const noexcept { return {h_, w_}; }
    /// True when σ = 0 everywhere (A = Aᵀ = identity).
    bool is_identity() const noexcept { return identity_; }
    /// Largest window radius ceil(3σ) over the map.
    int max_radius() const noexcept { return rmax_; }

    /// out = A x (scatter form). out is resized if needed; out may be x itself.
    void apply(const Image& x, Image& out) const { apply_impl(x, nullptr, out); }
    /// out = Aᵀ u (gather form). out is resized if needed; out may be u itself.
    void adjoint(const Image& u, Image& out) const { adjoint_impl(u, nullptr, out); }
    Image apply(const Image& x) const { Image out; apply(x, out); return out; }
    Image adjoint(const Image& u) const { Image out; adjoint(u, out); return out; }
    /// out = scale ⊙ (A x) in one pass (the forward model's attenuation).
    void apply_and_scale(const Image& x, const Image& scale, Image& out) const {
        detail::require_extent(scale, extent(), "SpatialBlur::apply_and_scale scale");
        apply_impl(x, &scale, out);
    }
    /// out = Aᵀ (scale ⊙ u) in one pass.
    void scale_and_adjoint(const Image& u, const Image& scale, Image& out) const {
        detail::require_extent(scale, extent(), "SpatialBlur::scale_and_adjoint scale");
        adjoint_impl(u, &scale, out);
    }

private:
    using Window = detail::BlurWindow;
    Window window(std::size_t i, std::size_t j, int r) const { return detail::blur_window(i, j, r, h_, w_); }
    std::size_t max_taps(std::size_t extent_len) const {
        return std::min(extent_len, 2 * static_cast<std::size_t>(rmax_) + 1);
    }
    // Row stride of the padded work buffers: room for a full vector past the last column.
    std::size_t padded_stride() const { return detail::round_up_lanes(w_ + detail::float_lanes); }
    std::size_t band_count() const { return std::max<std::size_t>(1, std::min(num_threads(), h_)); }

    void identity_impl(const Image& in, const Image* scale, Image& out) const {
        if (&out != &in) detail::ensure_extent(out, extent());
        for (std::size_t i = 0; i < h_; ++i) detail::copy_scaled(in.row(i), scale ? scale->row(i) : nullptr, out.row(i), w_);
    }

    void apply_impl(const Image& x_in, const Image* scale, Image& out) const {
        detail::require_extent(x_in, extent(), "SpatialBlur::apply input");
        check_finite(x_in, "SpatialBlur::apply input");
        if (identity_) { identity_impl(x_in, scale, out); return; }
        // Bands read x rows of their neighbours, so an aliased x is copied first.
        Image copy;
        const Image& x = &x_in == &out ? (copy = x_in) : x_in;
        detail::ensure_extent(out, extent());
        const std::size_t parts = band_count();
        parallel_for(parts, [&](std::size_t p0, std::size_t p1) {
            for (std::size_t p = p0; p < p1; ++p)
                scatter_band(x, scale, out, detail::band_boundary(row_cost_, p, parts), detail::band_boundary(row_cost_, p + 1, parts));
        });
    }

    // out rows [b, e) = (scale ⊙) the contributions of every source to them. Destination rows are
    // accumulated in a ring of 2R+1 padded rows (room for a vector past the last column) and written
    // out once no later source row can reach them.
    void scatter_band(const Image& x, const Image* scale, Image& out, std::size_t b, std::size_t e) const {
        if (b >= e) return;
        constexpr std::size_t L = detail::float_lanes;
        const std::size_t R = static_cast<std::size_t>(rmax_), S = padded_stride();
        const std::size_t NR = std::min(2 * R + 1, e - b);
        std::vector<float> ring(NR * S, 0.0f);
        auto slot = [&](std::size_t q) { return ring.data() + ((q - b) % NR) * S; };
        auto flush = [&](std::size_t q) {
            float* src = slot(q);
            detail::copy_scaled(src, scale ? scale->row(q) : nullptr, out.row(q), w_);
            std::fill(src, src + S, 0.0f);
        };
        detail::TapCache hc(max_taps(w_)), vc(max_taps(h_));
        std::vector<float*> dst_row(2 * R + 1);
        const std::size_t i_lo = b > R ? b - R : 0, i_hi = std::min(h_, e + R);
        std::size_t next_flush = b;
        for (std::size_t i = i_lo; i < i_hi; ++i) {
            // Band rows this source row can reach: [qa, qb].
            const std::size_t qa = std::max(b, i > R ? i - R : 0), qb = std::min(e - 1, i + R);
            for (std::size_t q = qa; q <= qb; ++q) dst_row[q - qa] = slot(q);
            const float* xr = x.row(i);
            for (std::size_t j = 0; j < w_; ++j) {
                const float v = xr[j];
                if (v == 0.0f) continue;  // adds nothing
                const std::size_t idx = i * w_ + j;
                const int r = r_[idx];
                if (r == 0) {
                    if (i >= b && i < e) dst_row[i - qa][j] += v;
                    continue;
                }
                const Window win = window(i, j, r);
                const std::size_t q0 = std::max(win.r0, qa), q1 = std::min(win.r1, qb);
                if (q0 > q1) continue;
                const float* hw = hc.get(inv_s_[idx], win.col_d0(j), win.ncols());
                const float* vw = win.square(i, j) ? hw : vc.get(inv_s_[idx], win.row_d0(i), win.nrows());
                const float amp = v * inv_z_[idx];
                const std::size_t nv = detail::round_up_lanes(win.ncols());
                for (std::size_t q = q0; q <= q1; ++q) {
                    const simd::vec<float> a = simd::broadcast(amp * vw[q - win.r0]);
                    float* dst = dst_row[q - qa] + win.c0;
                    for (std::size_t t = 0; t < nv; t += L) simd::store(dst + t, simd::fma(a, simd::load(hw + t), simd::load(dst + t)));
                }
            }
            while (next_flush < e && next_flush + R <= i) flush(next_flush++);
        }
        while (next_flush < e) flush(next_flush++);
    }

    void adjoint_impl(const Image& u_in, const Image* scale, Image& out) const {
        detail::require_extent(u_in, extent(), "SpatialBlur::adjoint input");
        check_finite(u_in, "SpatialBlur::adjoint input");
        if (identity_) { identity_impl(u_in, scale, out); return; }
        Image copy;
        const Image& u = &u_in == &out ? (copy = u_in) : u_in;
        detail::ensure_extent(out, extent());
        const std::size_t parts = band_count();
        parallel_for(parts, [&](std::size_t p0, std::size_t p1) {
            for (std::size_t p = p0; p < p1; ++p)
                gather_band(u, scale, out, detail::band_boundary(row_cost_, p, parts), detail::band_boundary(row_cost_, p + 1, parts));
        });
    }

    // out(i, j) for source rows [b, e): each window's weights applied to (scale ⊙) u, whose rows are
    // staged in a ring of 2R+1 padded rows (zeros past the last column).
    void gather_band(const Image& u, const Image* scale, Image& out, std::size_t b, std::size_t e) const {
        if (b >= e) return;
        constexpr std::size_t L = detail::float_lanes;
        const std::size_t R = static_cast<std::size_t>(rmax_), S = padded_stride();
        const std::size_t rows_lo = b > R ? b - R : 0, rows_hi = std::min(h_, e + R);
        const std::size_t NR = std::min(2 * R + 1, rows_hi - rows_lo);
        std::vector<float> ring(NR * S, 0.0f);
        auto slot = [&](std::size_t q) { return ring.data() + ((q - rows_lo) % NR) * S; };
        detail::TapCache hc(max_taps(w_)), vc(max_taps(h_));
        std::vector<const float*> src_row(2 * R + 1);
        std::size_t loaded = rows_lo;  // rows [rows_lo, loaded) have been staged
        for (std::size_t i = b; i < e; ++i) {
            const std::size_t wa = i > R ? i - R : 0, wb = std::min(h_ - 1, i + R);
            for (; loaded <= wb; ++loaded) detail::copy_scaled(u.row(loaded), scale ? scale->row(loaded) : nullptr, slot(loaded), w_);
            for (std::size_t q = wa; q <= wb; ++q) src_row[q - wa] = slot(q);
            float* orow = out.row(i);
            for (std::size_t j = 0; j < w_; ++j) {
                const std::size_t idx = i * w_ + j;
                const int r = r_[idx];
                if (r == 0) { orow[j] = src_row[i - wa][j]; continue; }
                const Window win = window(i, j, r);
                const float* hw = hc.get(inv_s_[idx], win.col_d0(j), win.ncols());
                const float* vw = win.square(i, j) ? hw : vc.get(inv_s_[idx], win.row_d0(i), win.nrows());
                const std::size_t nv = detail::round_up_lanes(win.ncols());
                simd::vec<float> total = simd::broadcast(0.0f);
                for (std::size_t q = win.r0; q <= win.r1; ++q) {
                    const float* src = src_row[q - wa] + win.c0;
                    simd::vec<float> rowsum = simd::broadcast(0.0f);
                    for (std::size_t t = 0; t < nv; t += L) rowsum = simd::fma(simd::load(src + t), simd::load(hw + t), rowsum);
                    total = simd::fma(simd::broadcast(vw[q - win.r0]), rowsum, total);
                }
                orow[j] = simd::hsum(total) * inv_z_[idx];
            }
        }
    }

    std::size_t h_ = 0, w_ = 0;
    std::vector<float> inv_s_, inv_z_;
    std::vector<int> r_;
    std::vector<double> row_cost_;  // prefix sums of per-row window cost (band balancing)
    int rmax_ = 0;
    bool identity_ = true;
};

PRODEB_END_NAMESPACE
