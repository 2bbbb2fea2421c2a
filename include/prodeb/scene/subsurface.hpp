// SPDX-License-Identifier: MIT
// prodeb — uniform subsurface scattering: a spatially invariant blur with heavier tails than a
// Gaussian (docs/design.md §3 "other scene effects"), as a scene stage.
//
// Light entering the surface at a point leaves it again spread around that point. The kernel is
//
//     K = (1 − f)·δ + f·Σm wm·Gm,        Σm wm = 1,
//
// f ∈ [0, 1] the share of the light that scatters, Gm isotropic Gaussian lobes of σm pixels. A mix
// of Gaussians of different widths has heavier tails than any single Gaussian (positive excess
// kurtosis) and stays separable, so each lobe costs two 1-D passes of 2·ceil(3σm)+1 taps. The
// default profile (σ = 1, 3, 8 px with weights 0.6, 0.3, 0.1) is a three-term sum-of-Gaussians
// fit of the kind used for translucent materials.
//
// Each lobe uses the scatter form and the in-image normalisation of the defocus blur A (docs/design.md §3):
// source y sends x(y)·g(di)g(dj)/Zm(y) to y + (di, dj) within |di|, |dj| ≤ ceil(3σm), Zm(y) the
// in-image sum, so every source keeps its energy (Kᵀ1 = 1, like Aᵀ1 = 1). The in-image window is a
// rectangle, so Zm(i, j) = zrow(i)·zcol(j) and a lobe is
//
//     Km x = Cm (x ⊘ Zm),        Kmᵀ u = (Cm u) ⊘ Zm,
//
// with Cm the symmetric, zero-bordered separable convolution (Cmᵀ = Cm): the adjoint is exact.
// Threads: rows are independent in both passes, so results do not depend on the thread count.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/scene/stage_traits.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// One Gaussian lobe of the scattering profile: its relative weight and width (pixels).
struct SubsurfaceLobe {
    double weight = 1.0;
    double sigma = 1.0;
};

struct SubsurfaceParams {
    /// Share f of the light that scatters (0 = no scattering: the identity).
    double fraction = 0.0;
    /// The profile; weights are relative (normalised to sum 1). σ = 0 is a lobe that does not spread.
    std::vector<SubsurfaceLobe> lobes = {{0.6, 1.0}, {0.3, 3.0}, {0.1, 8.0}};
};

class Subsurface {
public:
    static constexpr std::string_view name = "subsurface";
    static constexpr StageOrder order = StageOrder::subsurface;
    static constexpr bool linear = true;
    static constexpr bool observation_only = false;
    static constexpr bool training_only = false;

    Subsurface() { set(SubsurfaceParams{}); }
    explicit Subsurface(SubsurfaceParams p) { set(std::move(p)); }

    /// Throws std::invalid_argument for a fraction outside [0, 1], no lobes (with f > 0), a negative
    /// or non-finite weight, weights summing to 0, or σ outside [0, max_blur_sigma].
    void set(SubsurfaceParams p) {
        if (!std::isfinite(p.fraction) || p.fraction < 0.0 || p.fraction > 1.0)
            throw std::invalid_argument("prodeb: Subsurface: fraction " + std::to_string(p.fraction) + " must be in [0, 1]");
        double total = 0.0;
        for (const SubsurfaceLobe& l : p.lobes) {
            if (!std::isfinite(l.weight) || l.weight < 0.0)
                throw std::invalid_argument("prodeb: Subsurface: lobe weight " + std::to_string(l.weight) + " must be finite and >= 0");
            if (!std::isfinite(l.sigma) || l.sigma < 0.0 || l.sigma > max_blur_sigma)
                throw std::invalid_argument("prodeb: Subsurface: lobe sigma " + std::to_string(l.sigma) + " must be in [0, " +
                                            std::to_string(max_blur_sigma) + "] px");
            total += l.weight;
        }
        if (p.fraction > 0.0 && !(total > 0.0)) throw std::invalid_argument("prodeb: Subsurface: the lobes' weights sum to 0 (or there are no lobes)");
        lobes_.clear();
        for (const SubsurfaceLobe& l : p.lobes) {
            if (l.weight == 0.0) continue;
            Lobe lb;
            lb.weight = static_cast<float>(p.fraction * l.weight / total);
            lb.r = detail::blur_radius(static_cast<float>(l.sigma));
            const std::size_t n = 2 * static_cast<std::size_t>(lb.r) + 1;
            lb.taps.assign(n, 0.0f);
            for (int d = -lb.r; d <= lb.r; ++d)
                lb.taps[static_cast<std::size_t>(d + lb.r)] =
                    lb.r == 0 ? 1.0f : static_cast<float>(std::exp(-0.5 * double(d) * double(d) / (l.sigma * l.sigma)));
            lobes_.push_back(std::move(lb));
        }
        keep_ = static_cast<float>(1.0 - p.fraction);
        // Lobes that do not spread add to the kept share exactly (they are δ).
        identity_ = p.fraction == 0.0 || std::all_of(lobes_.begin(), lobes_.end(), [](const Lobe& l) { return l.r == 0; });
        params_ = std::move(p);
    }
    /// Keeps the profile, changes f.
    void set_fraction(double f) {
        SubsurfaceParams p = params_;
        p.fraction = f;
        set(std::move(p));
    }
    const SubsurfaceParams& params() const noexcept { return params_; }
    /// Largest lobe radius ceil(3σm).
    int max_radius() const noexcept {
        int r = 0;
        for (const Lobe& l : lobes_) r = std::max(r, l.r);
        return r;
    }

    bool is_identity() const noexcept { return identity_; }
    std::optional<Extent> extent() const { return std::nullopt; }

    /// out = K in. out is resized if needed and may be in itself.
    void apply(const Image& in, Image& out) const { run(in, out, false); }
    /// out = Kᵀ in. out is resized if needed and may be in itself.
    void adjoint(const Image& in, Image& out) const { run(in, out, true); }
    Image apply(const Image& in) const { Image out; apply(in, out); return out; }
    Image adjoint(const Image& in) const { Image out; adjoint(in, out); return out; }

private:
    struct Lobe {
        float weight = 0.0f;  // f·wm/Σw
        int r = 0;
        std::vector<float> taps;  // g(−r..r)
    };

    // The intermediate of the two passes: one per thread, kept between calls (fresh pages cost far
    // more than the convolution on some systems). Every element is written before it is read.
    static float* pass_buffer(std::size_t n) {
        thread_local AlignedBuffer<float> buf;
        if (buf.size() < n) buf = AlignedBuffer<float>(n);
        return buf.data();
    }

    // 1/zrow or 1/zcol of a lobe over an axis of length n: the in-image sum of its taps.
    static std::vector<float> inverse_norms(const Lobe& l, std::size_t n) {
        std::vector<float> inv(n);
        const std::ptrdiff_t r = l.r, len = static_cast<std::ptrdiff_t>(n);
        for (std::ptrdiff_t i = 0; i < len; ++i) {
            double z = 0.0;
            for (std::ptrdiff_t d = std::max(-r, -i); d <= std::min(r, len - 1 - i); ++d) z += static_cast<double>(l.taps[static_cast<std::size_t>(d + r)]);
            inv[static_cast<std::size_t>(i)] = static_cast<float>(1.0 / z);
        }
        return inv;
    }

    void run(const Image& input, Image& out, bool adjoint) const {
        if (input.empty()) throw std::invalid_argument("prodeb: Subsurface: the input image is empty");
        check_finite(input, std::string("Subsurface::") + (adjoint ? "adjoint" : "apply") + " input");
        if (identity_) {
            detail::copy_image(input, out);
            return;
        }
        const Image& in = detail::unaliased_input<Subsurface>(input, out);
        const std::size_t H = in.height(), W = in.width();
        constexpr std::size_t L = simd::width<float>;
        const std::size_t S = (W + L - 1) / L * L;  // padded row stride of the intermediate
        Image& acc = out;  // not aliased with in
        detail::ensure_stage_extent(acc, in.extent());
        for (std::size_t i = 0; i < acc.size(); ++i) acc[i] = keep_ * in[i];
        float* const mid = pass_buffer(H * S);
        for (const Lobe& l : lobes_) {
            const std::vector<float> inv_row = inverse_norms(l, H), inv_col = inverse_norms(l, W);
            const std::size_t R = static_cast<std::size_t>(l.r), taps = 2 * R + 1;
            // Horizontal pass into mid (forward: of x ⊘ Z).
            parallel_for(H, [&](std::size_t b, std::size_t e) {
                AlignedBuffer<float> buf(S + 2 * R + L);  // zero border of R on both sides
                for (std::size_t i = b; i < e; ++i) {
                    const float* src = in.row(i);
                    float* p = buf.data() + R;
                    if (adjoint)
                        std::memcpy(p, src, W * sizeof(float));
                    else
                        for (std::size_t j = 0; j < W; ++j) p[j] = src[j] * (inv_row[i] * inv_col[j]);
                    float* m = mid + i * S;
                    for (std::size_t j = 0; j < S; j += L) {
                        simd::vec<float> sum = simd::broadcast(0.0f);
                        for (std::size_t t = 0; t < taps; ++t) sum = simd::fma(simd::broadcast(l.taps[t]), simd::load(buf.data() + j + t), sum);
                        simd::store(m + j, sum);
                    }
                }
            });
            // Vertical pass, added to acc (adjoint: of (C u) ⊘ Z). Blocks of B vectors keep B
            // accumulators in registers while the taps walk down the rows.
            parallel_for(H, [&](std::size_t b, std::size_t e) {
                constexpr std::size_t B = 8;
                AlignedBuffer<float> row(S);
                const std::ptrdiff_t r = l.r, h = static_cast<std::ptrdiff_t>(H);
                for (std::size_t i = b; i < e; ++i) {
                    const std::ptrdiff_t ii = static_cast<std::ptrdiff_t>(i);
                    const std::size_t d0 = static_cast<std::size_t>(std::max(-r, -ii) + r), d1 = static_cast<std::size_t>(std::min(r, h - 1 - ii) + r);
                    const float* base = mid + (i + d0 - R) * S;  // row i + (d0 − r)
                    std::size_t j = 0;
                    for (; j + B * L <= S; j += B * L) {
                        simd::vec<float> sum[B];
                        for (std::size_t q = 0; q < B; ++q) sum[q] = simd::broadcast(0.0f);
                        const float* src = base + j;
                        for (std::size_t t = d0; t <= d1; ++t, src += S) {
                            const simd::vec<float> g = simd::broadcast(l.taps[t]);
                            for (std::size_t q = 0; q < B; ++q) sum[q] = simd::fma(g, simd::load(src + q * L), sum[q]);
                        }
                        for (std::size_t q = 0; q < B; ++q) simd::store(row.data() + j + q * L, sum[q]);
                    }
                    for (; j < S; j += L) {
                        simd::vec<float> sum = simd::broadcast(0.0f);
                        const float* src = base + j;
                        for (std::size_t t = d0; t <= d1; ++t, src += S) sum = simd::fma(simd::broadcast(l.taps[t]), simd::load(src), sum);
                        simd::store(row.data() + j, sum);
                    }
                    float* a = acc.row(i);
                    if (adjoint)
                        for (std::size_t q = 0; q < W; ++q) a[q] += l.weight * (row.data()[q] * (inv_row[i] * inv_col[q]));
                    else
                        for (std::size_t q = 0; q < W; ++q) a[q] += l.weight * row.data()[q];
                }
            });
        }
    }

    SubsurfaceParams params_;
    std::vector<Lobe> lobes_;
    float keep_ = 1.0f;
    bool identity_ = true;
};

PRODEB_END_NAMESPACE
