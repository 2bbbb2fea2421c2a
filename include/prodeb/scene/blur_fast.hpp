// SPDX-License-Identifier: MIT
// prodeb — fast approximation of the spatially varying blur: σ quantised to K levels (docs/design.md §3).
//
//     A x  = Σk Gk(wk ⊙ x / Zk),      Aᵀ u = Σk (wk / Zk) ⊙ Gk(u)
//
// Gk is the separable truncated Gaussian of level σk (radius ceil(3σk), destinations outside the
// image dropped), Zk(y) its in-image sum at source y (so each level term is exactly the exact
// operator for a constant σ = σk), and wk(y) ≥ 0, Σk wk(y) = 1 the interpolation weights of source y
// between the two levels around σ(y). Aᵀ1 = 1 holds as for the exact operator.
//
// Levels and weights (better than linear-in-σ on uniform levels, which is what docs/design.md §3 measured):
//  * If the map has at most K distinct σ values, they are the levels: the result is then the exact
//    operator up to float rounding (e.g. depth maps with few depths).
//  * Otherwise the K levels are uniform in the warp φ(σ) = ∫₀^σ (1 − exp(−(t/0.4)⁴)) dt/t,
//    between the map's min and max σ: logarithmic spacing above σ ≈ 0.5 (where the kernel error
//    between two levels depends on their ratio) and sparse below (where the discrete kernel is
//    close to a delta and barely changes). The warp was fitted to the minimax-optimal placement.
//  * The weights match the variance of the discrete kernel, v(σ) = Σ d²g(d)/Σ g(d): the mixture has
//    the exact mass and second moment (linear in v, tabulated per interval).
//
// Error: for x in [0, 1] and a locally constant σ, |A_fast x − A x| ≤ error_bound() (half the L1
// norm of the worst kernel difference, sampled over each interval; for Aᵀ it bounds every pixel).
// For a σ-map spanning [0, 3] (the default scene), measured by benchmarks/bench_blur.cpp on a smooth
// synthetic depth, max |fast − exact| for x = uniform noise in [0, 1] / a 16-px checkerboard:
//
//     K   error_bound()   256×256 A (noise / checker)   1024×768 A (noise)   uniform_linear: bound, 256² noise
//     4     1.38e-01        9.4e-02 / 5.6e-02            1.1e-01              2.39e-01, 1.6e-01
//     8     3.42e-02        2.3e-02 / 1.3e-02            2.7e-02              1.57e-01, 1.1e-01
//     13    1.36e-02        8.3e-03 / 5.5e-03            9.5e-03              8.92e-02, 7.2e-02
//     25    5.30e-03        2.2e-03 / 2.3e-03            2.2e-03              2.99e-02, 2.3e-02
//
// (Aᵀ errors are the same to two digits.) A natural image (Kodak kodim05 luma, 512×341, same kind
// of map) gives 4.8e-2, 1.1e-2, 3.6e-3, 1.9e-3 for K = 4, 8, 13, 25 (uniform_linear: 1.0e-1,
// 4.6e-2, 3.6e-2, 8.4e-3). Where σ jumps (depth edges) the A error can exceed error_bound(), whose
// premise is a locally constant σ (a Middlebury depth map: uniform_linear K=4 reached 0.25 against a
// bound of 0.20; the default scheme stayed within); the Aᵀ error is bounded per pixel regardless.
// The floor at large K comes from the exact operator itself: its window radius ceil(3σ) jumps at
// σ = n/3, a small discontinuity in σ that interpolation between levels cannot follow.
// Cost: ≈ 2·(2rk+1) FMAs per pixel of each level's support (A: dilated by rk), so about two
// separable blurs of the local radius plus a dilation overhead that grows with K; at 256×256 on one
// thread A takes about 0.6 ms (K=4) to 2.2 ms (K=25) and Aᵀ 0.4 to 1.0 ms (exact: 2.2 and 2.6 ms).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/gaussian_taps.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

namespace detail {
/// Ein(z) = ∫₀^z (1 − e^−t)/t dt (entire; series for z ≤ 1, ln z + γ + E1(z) by continued fraction above).
inline double ein(double z) {
    if (z <= 1.0) {
        double term = z, sum = z;
        for (int n = 2; n < 40; ++n) {
            term *= -z / n;
            sum += term / n;
        }
        return sum;
    }
    double b = z + 1.0, c = 1e300, d = 1.0 / b, h = d;
    for (int i = 1; i < 500; ++i) {
        const double an = -static_cast<double>(i) * i;
        b += 2.0;
        d = 1.0 / (an * d + b);
        c = b + an / c;
        const double del = c * d;
        h *= del;
        if (std::fabs(del - 1.0) < 1e-16) break;
    }
    return std::log(z) + 0.57721566490153286061 + h * std::exp(-z);
}

/// The level-placement warp φ(σ) = Ein((σ/0.4)⁴)/4 (monotone increasing).
inline double level_warp(double s) { const double t = s / 0.4; return 0.25 * ein(t * t * t * t); }

/// Variance Σ d²g(d)/Σ g(d) of the (untruncated by borders) discrete kernel of σ.
inline double discrete_kernel_variance(float s) {
    const int r = blur_radius(s);
    if (r == 0) return 0.0;
    std::vector<float> g(round_up_lanes(2 * static_cast<std::size_t>(r) + 1));
    gaussian_taps(inverse_sigma(s), -r, 2 * static_cast<std::size_t>(r) + 1, g.data());
    double m0 = 0.0, m2 = 0.0;
    for (int d = -r; d <= r; ++d) {
        m0 += g[static_cast<std::size_t>(d + r)];
        m2 += static_cast<double>(d) * d * g[static_cast<std::size_t>(d + r)];
    }
    return m2 / m0;
}
}  // namespace detail

/// How FastSpatialBlur places its levels and weighs them.
enum class FastBlurScheme {
    warped_variance,  ///< levels uniform in the warp φ, weights matching the kernel variance (default)
    uniform_linear,   ///< levels uniform in σ, weights linear in σ (the plain scheme, for comparison)
};  // Both use the map's distinct σ values as the levels when there are at most K of them.

class FastSpatialBlur {
public:
    static constexpr int max_levels = 256;

    /// Quantises σ to at most levels_K levels (1 ≤ K ≤ 256; K = 1 only for a constant map, else
    /// std::invalid_argument). σ is validated as for SpatialBlur.
    FastSpatialBlur(const Image& sigma, int levels_K, FastBlurScheme scheme = FastBlurScheme::warped_variance) : scheme_(scheme) {
        detail::validate_sigma_map(sigma, "FastSpatialBlur");
        if (levels_K < 1 || levels_K > max_levels)
            throw std::invalid_argument("prodeb: FastSpatialBlur: level count " + std::to_string(levels_K) + " must be in [1, " +
                                        std::to_string(max_levels) + "]");
        h_ = sigma.height();
        w_ = sigma.width();
        if (w_ >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
            throw std::invalid_argument("prodeb: FastSpatialBlur: image width " + std::to_string(w_) + " is too large");
        choose_levels(sigma, static_cast<std::size_t>(levels_K));
        build_levels();
        assign_weights(sigma);
    }

    Extent extent() const noexcept { return {h_, w_}; }
    /// The σ of each level, ascending (at most K of them).
    std::vector<float> levels() const {
        std::vector<float> s;
        for (const Level& l : levels_) s.push_back(l.sigma);
        return s;
    }
    bool is_identity() const noexcept { return levels_.size() == 1 && levels_[0].r == 0; }

    void apply(const Image& x, Image& out) const { apply_impl(x, nullptr, out); }
    void adjoint(const Image& u, Image& out) const { adjoint_impl(u, nullptr, out); }
    Image apply(const Image& x) const { Image out; apply(x, out); return out; }
    Image adjoint(const Image& u) const { Image out; adjoint(u, out); return out; }
    void apply_and_scale(const Image& x, const Image& scale, Image& out) const {
        detail::require_extent(scale, extent(), "FastSpatialBlur::apply_and_scale scale");
        apply_impl(x, &scale, out);
    }
    void scale_and_adjoint(const Image& u, const Image& scale, Image& out) const {
        detail::require_extent(scale, extent(), "FastSpatialBlur::scale_and_adjoint scale");
        adjoint_impl(u, &scale, out);
    }

    /// Worst |A_fast x − A x| over x in [0, 1] where σ is locally constant (and worst |Aᵀ_fast u −
    /// Aᵀu| over u in [0, 1] at any pixel): max over the σ between each pair of levels (32 samples
    /// per interval) of half the L1 norm of the 2-D kernel error (interior kernels).
    /// Costs O(K·32·(3σmax)²); computed on each call.
    double error_bound() const {
        double worst = 0.0;
        constexpr int samples = 32;
        for (std::size_t k = 0; k + 1 < levels_.size(); ++k) {
            const float a = levels_[k].sigma, b = levels_[k + 1].sigma;
            const std::vector<double> na = normalised_kernel(a), nb = normalised_kernel(b);
            for (int m = 1; m < samples; ++m) {
                const float s = static_cast<float>(a + (static_cast<double>(b) - a) * m / samples);
                if (!(s > a && s < b)) continue;
                const double wh = weight_high(s, k);
                const std::vector<double> ns = normalised_kernel(s);
                const int R = static_cast<int>(nb.size()) - 1;  // the widest (b's) half-length
                auto at = [](const std::vector<double>& v, int d) { return d < static_cast<int>(v.size()) ? v[static_cast<std::size_t>(d)] : 0.0; };
                double l1 = 0.0;
                for (int di = 0; di <= R; ++di)
                    for (int dj = 0; dj <= R; ++dj) {
                        const double mult = (di == 0 ? 1.0 : 2.0) * (dj == 0 ? 1.0 : 2.0);
                        const double mix = (1.0 - wh) * at(na, di) * at(na, dj) + wh * at(nb, di) * at(nb, dj);
                        l1 += mult * std::fabs(mix - at(ns, di) * at(ns, dj));
                    }
                worst = std::max(worst, 0.5 * l1);
            }
        }
        return worst;
    }

private:
    static constexpr std::size_t table_steps = 32;  // variance samples per interval

    struct Level {
        float sigma = 0.0f;
        int r = 0;
        std::vector<float> taps;              // g(d) for d = −r..r
        std::vector<float> inv_zrow, inv_zcol;  // 1/Zrow(i), 1/Zcol(j): Zk = Zrow·Zcol
        std::vector<double> var_table;        // v(σ) at table_steps+1 points up to the next level
        std::ptrdiff_t row_lo = 0, row_hi = -1;  // rows with support (sources with wk > 0)
        std::vector<std::int32_t> col_lo, col_hi;  // per row; col_lo > col_hi when the row has none
    };

    // ---- construction ----------------------------------------------------------------------
    void choose_levels(const Image& sigma, std::size_t K) {
        float smin = sigma[0], smax = sigma[0];
        for (std::size_t i = 1; i < sigma.size(); ++i) {
            smin = std::min(smin, sigma[i]);
            smax = std::max(smax, sigma[i]);
        }
        std::vector<float> lv;
        if (smin == smax) {
            lv.push_back(smin);
        } else {
            // At most K distinct values: use them (exact).
            std::vector<float> distinct;
            float last = std::numeric_limits<float>::quiet_NaN();
            bool few = true;
            for (std::size_t i = 0; i < sigma.size() && few; ++i) {
                const float s = sigma[i];
                if (s == last) continue;
                last = s;
                auto it = std::lower_bound(distinct.begin(), distinct.end(), s);
                if (it != distinct.end() && *it == s) continue;
                distinct.insert(it, s);
                few = distinct.size() <= K;
            }
            if (few) {
                lv = distinct;
            } else {
                if (K == 1)
                    throw std::invalid_argument("prodeb: FastSpatialBlur: one level needs a constant sigma map (sigma ranges over [" +
                                                std::to_string(smin) + ", " + std::to_string(smax) + "])");
                const bool warped = scheme_ == FastBlurScheme::warped_variance;
                auto warp = [&](double s) { return warped ? detail::level_warp(s) : s; };
                const double p0 = warp(smin), p1 = warp(smax);
                lv.push_back(smin);
                for (std::size_t k = 1; k + 1 < K; ++k) {
                    const double target = p0 + (p1 - p0) * static_cast<double>(k) / static_cast<double>(K - 1);
                    double lo = smin, hi = smax;
                    for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
                        const double mid = 0.5 * (lo + hi);
                        (warp(mid) < target ? lo : hi) = mid;
                    }
                    const float s = static_cast<float>(0.5 * (lo + hi));
                    if (s > lv.back() && s < smax) lv.push_back(s);
                }
                lv.push_back(smax);
            }
        }
        levels_.resize(lv.size());
        for (std::size_t k = 0; k < lv.size(); ++k) levels_[k].sigma = lv[k];
    }

    void build_levels() {
        for (std::size_t k = 0; k < levels_.size(); ++k) {
            Level& L = levels_[k];
            L.r = detail::blur_radius(L.sigma);
            rmax_ = std::max(rmax_, L.r);
            const std::size_t n = 2 * static_cast<std::size_t>(L.r) + 1;
            const float is = detail::inverse_sigma(L.sigma);
            L.taps.assign(detail::round_up_lanes(n), 0.0f);
            detail::gaussian_taps(is, -L.r, n, L.taps.data());
            // The same taps and summation order as SpatialBlur's normalisers.
            auto inv_z = [&](std::size_t len, std::vector<float>& out) {
                out.resize(len);
                std::vector<float> buf(detail::round_up_lanes(std::min(n, len)));
                const std::size_t ru = static_cast<std::size_t>(L.r);
                for (std::size_t i = 0; i < len; ++i) {
                    const std::size_t a = i > ru ? i - ru : 0, b = std::min(len - 1, i + ru);
                    detail::gaussian_taps(is, static_cast<std::ptrdiff_t>(a) - static_cast<std::ptrdiff_t>(i), b - a + 1, buf.data());
                    out[i] = static_cast<float>(1.0 / detail::sum_taps(buf.data(), b - a + 1));
                }
            };
            inv_z(h_, L.inv_zrow);
            inv_z(w_, L.inv_zcol);
            if (k + 1 < levels_.size()) {
                const double a = L.sigma, b = levels_[k + 1].sigma;
                L.var_table.resize(table_steps + 1);
                for (std::size_t m = 0; m <= table_steps; ++m) {
                    const float s = m == 0 ? L.sigma : m == table_steps ? levels_[k + 1].sigma
                                                                        : static_cast<float>(a + (b - a) * static_cast<double>(m) / table_steps);
                    L.var_table[m] = detail::discrete_kernel_variance(s);
                }
            }
            L.col_lo.assign(h_, std::numeric_limits<std::int32_t>::max());
            L.col_hi.assign(h_, -1);
        }
    }

    // Weight of level k+1 for levels[k] < s < levels[k+1]: variance matching, linear in the table.
    double weight_high(float s, std::size_t k) const {
        const Level& L = levels_[k];
        const double a = L.sigma, b = levels_[k + 1].sigma;
        const double pos = (static_cast<double>(s) - a) / (b - a);
        if (scheme_ == FastBlurScheme::uniform_linear) return std::clamp(pos, 0.0, 1.0);
        const double t = pos * table_steps;
        const std::size_t m = std::min<std::size_t>(table_steps - 1, static_cast<std::size_t>(std::max(0.0, t)));
        const double f = t - static_cast<double>(m);
        const double v = L.var_table[m] * (1.0 - f) + L.var_table[m + 1] * f;
        const double va = L.var_table.front(), vb = L.var_table.back();
        const double wgt = vb > va ? (v - va) / (vb - va) : pos;
        return std::clamp(wgt, 0.0, 1.0);
    }

    void assign_weights(const Image& sigma) {
        const std::size_t n = h_ * w_;
        lo_.resize(n);
        w_hi_.resize(n);
        std::vector<float> lv = levels();
        parallel_for(h_, [&](std::size_t b, std::size_t e) {
            std::size_t k = 0;
            for (std::size_t i = b; i < e; ++i)
                for (std::size_t j = 0; j < w_; ++j) {
                    const std::size_t idx = i * w_ + j;
                    const float s = sigma[idx];
                    if (!(lv[k] <= s && (k + 1 == lv.size() || s < lv[k + 1]))) {
                        k = static_cast<std::size_t>(std::upper_bound(lv.begin(), lv.end(), s) - lv.begin());
                        k = k == 0 ? 0 : k - 1;
                    }
                    const float wh = (s == lv[k] || k + 1 == lv.size()) ? 0.0f : static_cast<float>(weight_high(s, k));
                    lo_[idx] = static_cast<std::uint16_t>(k);
                    w_hi_[idx] = wh;
                    const std::int32_t jj = static_cast<std::int32_t>(j);
                    if (wh < 1.0f) {
                        Level& L = levels_[k];
                        L.col_lo[i] = std::min(L.col_lo[i], jj);
                        L.col_hi[i] = std::max(L.col_hi[i], jj);
                    }
                    if (wh > 0.0f) {
                        Level& L = levels_[k + 1];
                        L.col_lo[i] = std::min(L.col_lo[i], jj);
                        L.col_hi[i] = std::max(L.col_hi[i], jj);
                    }
                }
        });
        for (Level& L : levels_) {
            L.row_lo = static_cast<std::ptrdiff_t>(h_);
            L.row_hi = -1;
            for (std::size_t i = 0; i < h_; ++i)
                if (L.col_lo[i] <= L.col_hi[i]) {
                    L.row_lo = std::min(L.row_lo, static_cast<std::ptrdiff_t>(i));
                    L.row_hi = static_cast<std::ptrdiff_t>(i);
                }
        }
    }

    float level_weight(std::size_t idx, std::size_t k) const {
        const std::size_t l = lo_[idx];
        if (l == k) return 1.0f - w_hi_[idx];
        if (l + 1 == k) return w_hi_[idx];
        return 0.0f;
    }

    // Kernel of σ normalised to sum 1 (interior), half: values for d = 0..r.
    static std::vector<double> normalised_kernel(float s) {
        const int r = detail::blur_radius(s);
        const std::size_t n = 2 * static_cast<std::size_t>(r) + 1;
        std::vector<float> g(detail::round_up_lanes(n));
        detail::gaussian_taps(detail::inverse_sigma(s), -r, n, g.data());
        const double z = detail::sum_taps(g.data(), n);
        std::vector<double> half(static_cast<std::size_t>(r) + 1);
        for (int d = 0; d <= r; ++d) half[static_cast<std::size_t>(d)] = g[static_cast<std::size_t>(d + r)] / z;
        return half;
    }

    // ---- application -----------------------------------------------------------------------
    // Each thread owns a band of output rows and streams every level through a ring of 2r+1
    // horizontally filtered rows; output rows are accumulated level by level in ascending k, so
    // each output pixel sees the same operations for any band split (bit-identical results).
    std::size_t stride() const { return detail::round_up_lanes(w_ + detail::float_lanes); }

    static void scale_rows(const Image* scale, Image& out, std::size_t b, std::size_t e) {
        if (!scale) return;
        for (std::size_t i = b; i < e; ++i) {
            const float* sc = scale->row(i);
            float* o = out.row(i);
            for (std::size_t j = 0; j < out.width(); ++j) o[j] *= sc[j];
        }
    }

    // row[c .. c+L) += v for the lanes inside [c, end), a full vector when it fits the image row.
    static void add_lanes(float* row, std::ptrdiff_t c, std::ptrdiff_t end, std::ptrdiff_t W, const simd::vec<float>& v) {
        constexpr std::ptrdiff_t L = static_cast<std::ptrdiff_t>(detail::float_lanes);
        if (c + L <= W && c + L <= end) {
            simd::store(row + c, simd::load(row + c) + v);
            return;
        }
        alignas(64) float lanes[detail::float_lanes];
        simd::store_aligned(lanes, v);
        for (std::ptrdiff_t t = c; t < std::min(end, c + L); ++t) row[t] += lanes[t - c];
    }

    void apply_impl(const Image& x_in, const Image* scale, Image& out) const {
        detail::require_extent(x_in, extent(), "FastSpatialBlur::apply input");
        check_finite(x_in, "FastSpatialBlur::apply input");
        // Bands read x rows of their neighbours, so an aliased x is copied first.
        Image copy;
        const Image& x = &x_in == &out ? (copy = x_in) : x_in;
        detail::ensure_extent(out, extent());
        parallel_for(h_, [&](std::size_t b, std::size_t e) {
            scatter_rows(x, out, b, e);
            scale_rows(scale, out, b, e);
        });
    }

    // out rows [b, e) = Σk Gk(wk ⊙ x / Zk) on those rows.
    void scatter_rows(const Image& x, Image& out, std::size_t b, std::size_t e) const {
        constexpr std::size_t L = detail::float_lanes;
        using V = simd::vec<float>;
        const std::ptrdiff_t R = rmax_, W = static_cast<std::ptrdiff_t>(w_);
        const std::ptrdiff_t B = static_cast<std::ptrdiff_t>(b), E = static_cast<std::ptrdiff_t>(e);
        const std::size_t S = stride();
        std::vector<float> ring((2 * static_cast<std::size_t>(R) + 1) * S, 0.0f);
        std::vector<std::ptrdiff_t> c0(2 * static_cast<std::size_t>(R) + 1), c1(c0.size());
        const std::ptrdiff_t P = static_cast<std::ptrdiff_t>(detail::round_up_lanes(static_cast<std::size_t>(R)));
        std::vector<float> inbuf(static_cast<std::size_t>(P + W + R) + 2 * L, 0.0f);
        float* in = inbuf.data() + P;  // in[c] valid for c in [−P, W + R + 2L)
        for (std::size_t i = b; i < e; ++i) std::fill(out.row(i), out.row(i) + w_, 0.0f);
        for (std::size_t k = 0; k < levels_.size(); ++k) {
            const Level& lv = levels_[k];
            const std::ptrdiff_t r = lv.r, NR = 2 * r + 1;
            if (lv.row_lo > lv.row_hi) continue;
            const std::ptrdiff_t qlo = std::max(B, lv.row_lo - r), qhi = std::min(E - 1, lv.row_hi + r);
            if (qlo > qhi) continue;
            const std::ptrdiff_t slo = std::max(lv.row_lo, qlo - r), shi = std::min(lv.row_hi, qhi + r);
            const float* taps = lv.taps.data();
            std::ptrdiff_t done = slo - 1;  // source rows [slo, done] are filtered (ring slot s mod NR)
            for (std::ptrdiff_t q = qlo; q <= qhi; ++q) {
                // Horizontal pass of the level's sources up to row q + r.
                for (; done < std::min(shi, q + r);) {
                    const std::ptrdiff_t s = ++done;
                    const std::size_t slot = static_cast<std::size_t>(s % NR);
                    const std::ptrdiff_t j0 = lv.col_lo[static_cast<std::size_t>(s)], j1 = lv.col_hi[static_cast<std::size_t>(s)];
                    if (j0 > j1) { c0[slot] = 1; c1[slot] = 0; continue; }
                    const std::ptrdiff_t cs = std::max<std::ptrdiff_t>(0, j0 - r), ce = std::min(W - 1, j1 + r);
                    std::fill(in + (cs - r), in + (ce + r + static_cast<std::ptrdiff_t>(L)), 0.0f);
                    const float izr = lv.inv_zrow[static_cast<std::size_t>(s)];
                    const float* xr = x.row(static_cast<std::size_t>(s));
                    for (std::ptrdiff_t j = j0; j <= j1; ++j) {
                        const std::size_t idx = static_cast<std::size_t>(s) * w_ + static_cast<std::size_t>(j);
                        in[j] = level_weight(idx, k) * xr[j] * izr * lv.inv_zcol[static_cast<std::size_t>(j)];
                    }
                    float* trow = ring.data() + slot * S;
                    for (std::ptrdiff_t c = cs; c <= ce; c += static_cast<std::ptrdiff_t>(L)) {
                        V sum = simd::broadcast(0.0f);
                        for (std::ptrdiff_t d = -r; d <= r; ++d) sum = simd::fma(simd::broadcast(taps[d + r]), simd::load(in + c + d), sum);
                        simd::store(trow + c, sum);
                    }
                    c0[slot] = cs;
                    c1[slot] = ce;
                }
                // Vertical pass into output row q over the union of the rows' column ranges; outside
                // its own range a row is zero (masked: its ring slot holds stale values there).
                const std::ptrdiff_t s0 = std::max(slo, q - r), s1 = std::min(shi, q + r);
                std::ptrdiff_t v0 = W, v1 = -1;
                for (std::ptrdiff_t s = s0; s <= s1; ++s) {
                    const std::size_t slot = static_cast<std::size_t>(s % NR);
                    if (c0[slot] > c1[slot]) continue;
                    v0 = std::min(v0, c0[slot]);
                    v1 = std::max(v1, c1[slot]);
                }
                if (v0 > v1) continue;
                float* orow = out.row(static_cast<std::size_t>(q));
                for (std::ptrdiff_t c = v0; c <= v1; c += static_cast<std::ptrdiff_t>(L)) {
                    V sum = simd::broadcast(0.0f);
                    for (std::ptrdiff_t s = s0; s <= s1; ++s) {
                        const std::size_t slot = static_cast<std::size_t>(s % NR);
                        // Rows whose filtered range misses this vector contribute exact zeros: skip.
                        if (c0[slot] > c1[slot] || c + static_cast<std::ptrdiff_t>(L) <= c0[slot] || c > c1[slot]) continue;
                        sum = simd::fma(simd::broadcast(taps[s - q + r]), masked_load(ring.data() + slot * S, c, c0[slot], c1[slot]), sum);
                    }
                    add_lanes(orow, c, v1 + 1, W, sum);
                }
            }
        }
    }

    // The filtered row's vector at c, with lanes outside [lo, hi] set to zero (their slots hold
    // values of other rows or levels).
    static simd::vec<float> masked_load(const float* row, std::ptrdiff_t c, std::ptrdiff_t lo, std::ptrdiff_t hi) {
        constexpr std::ptrdiff_t L = static_cast<std::ptrdiff_t>(detail::float_lanes);
        if (c >= lo && c + L - 1 <= hi) return simd::load(row + c);
        alignas(64) float lanes[detail::float_lanes];
        for (std::ptrdiff_t t = 0; t < L; ++t) lanes[t] = (c + t >= lo && c + t <= hi) ? row[c + t] : 0.0f;
        return simd::load_aligned(lanes);
    }

    void adjoint_impl(const Image& u_in, const Image* scale, Image& out) const {
        detail::require_extent(u_in, extent(), "FastSpatialBlur::adjoint input");
        check_finite(u_in, "FastSpatialBlur::adjoint input");
        Image copy;
        const Image& u = &u_in == &out ? (copy = u_in) : u_in;
        detail::ensure_extent(out, extent());
        parallel_for(h_, [&](std::size_t b, std::size_t e) { gather_rows(u, scale, out, b, e); });
    }

    // out rows [b, e) = Σk (wk/Zk) ⊙ Gk(scale ⊙ u) on those rows.
    void gather_rows(const Image& u, const Image* scale, Image& out, std::size_t b, std::size_t e) const {
        constexpr std::size_t L = detail::float_lanes;
        using V = simd::vec<float>;
        const std::ptrdiff_t R = rmax_, H = static_cast<std::ptrdiff_t>(h_), W = static_cast<std::ptrdiff_t>(w_);
        const std::ptrdiff_t B = static_cast<std::ptrdiff_t>(b), E = static_cast<std::ptrdiff_t>(e);
        const std::size_t S = stride();
        std::vector<float> ring((2 * static_cast<std::size_t>(R) + 1) * S, 0.0f);
        const std::ptrdiff_t P = static_cast<std::ptrdiff_t>(detail::round_up_lanes(static_cast<std::size_t>(R)));
        std::vector<float> inbuf(static_cast<std::size_t>(P + W + R) + 2 * L, 0.0f);
        float* in = inbuf.data() + P;  // in[c] valid for c in [−P, W + R + 2L)
        for (std::size_t i = b; i < e; ++i) std::fill(out.row(i), out.row(i) + w_, 0.0f);
        alignas(64) float lanes[L];
        for (std::size_t k = 0; k < levels_.size(); ++k) {
            const Level& lv = levels_[k];
            const std::ptrdiff_t r = lv.r, NR = 2 * r + 1;
            const std::ptrdiff_t qlo = std::max(B, lv.row_lo), qhi = std::min(E - 1, lv.row_hi);
            if (qlo > qhi) continue;
            const float* taps = lv.taps.data();
            const std::ptrdiff_t slo = std::max<std::ptrdiff_t>(0, qlo - r), shi = std::min(H - 1, qhi + r);
            std::ptrdiff_t done = slo - 1;  // rows [slo, done] filtered (ring slot s mod NR)
            for (std::ptrdiff_t q = qlo; q <= qhi; ++q) {
                const std::ptrdiff_t j0 = lv.col_lo[static_cast<std::size_t>(q)], j1 = lv.col_hi[static_cast<std::size_t>(q)];
                if (j0 > j1) continue;
                // Horizontal pass of (scale ⊙) u up to row q + r, over the columns the output rows
                // within reach need.
                for (; done < std::min(shi, q + r);) {
                    const std::ptrdiff_t s = ++done;
                    std::ptrdiff_t h0 = std::numeric_limits<std::ptrdiff_t>::max(), h1 = -1;
                    for (std::ptrdiff_t t = std::max(qlo, s - r); t <= std::min(qhi, s + r); ++t) {
                        h0 = std::min<std::ptrdiff_t>(h0, lv.col_lo[static_cast<std::size_t>(t)]);
                        h1 = std::max<std::ptrdiff_t>(h1, lv.col_hi[static_cast<std::size_t>(t)]);
                    }
                    if (h0 > h1) continue;
                    // Stage u(s, [h0 − r, h1 + r + L)) with zeros outside the image.
                    const std::ptrdiff_t a0 = h0 - r, a1 = h1 + r + static_cast<std::ptrdiff_t>(L);
                    const float* urow = u.row(static_cast<std::size_t>(s));
                    const float* srow = scale ? scale->row(static_cast<std::size_t>(s)) : nullptr;
                    const std::ptrdiff_t m0 = std::max<std::ptrdiff_t>(a0, 0), m1 = std::min(a1, W);
                    std::fill(in + a0, in + m0, 0.0f);
                    if (srow)
                        for (std::ptrdiff_t c = m0; c < m1; ++c) in[c] = urow[c] * srow[c];
                    else
                        std::memcpy(in + m0, urow + m0, static_cast<std::size_t>(m1 - m0) * sizeof(float));
                    std::fill(in + m1, in + a1, 0.0f);
                    float* trow = ring.data() + static_cast<std::size_t>(s % NR) * S;
                    for (std::ptrdiff_t c = h0; c <= h1; c += static_cast<std::ptrdiff_t>(L)) {
                        V sum = simd::broadcast(0.0f);
                        for (std::ptrdiff_t d = -r; d <= r; ++d) sum = simd::fma(simd::broadcast(taps[d + r]), simd::load(in + c + d), sum);
                        simd::store(trow + c, sum);
                    }
                }
                // Vertical pass at the level's support of row q, weighted into out.
                const std::ptrdiff_t s0 = std::max<std::ptrdiff_t>(0, q - r), s1 = std::min(H - 1, q + r);
                const float izr = lv.inv_zrow[static_cast<std::size_t>(q)];
                float* orow = out.row(static_cast<std::size_t>(q));
                for (std::ptrdiff_t c = j0; c <= j1; c += static_cast<std::ptrdiff_t>(L)) {
                    V sum = simd::broadcast(0.0f);
                    for (std::ptrdiff_t s = s0; s <= s1; ++s)
                        sum = simd::fma(simd::broadcast(taps[s - q + r]), simd::load(ring.data() + static_cast<std::size_t>(s % NR) * S + static_cast<std::size_t>(c)), sum);
                    simd::store_aligned(lanes, sum);
                    const std::ptrdiff_t cend = std::min(j1 + 1, c + static_cast<std::ptrdiff_t>(L));
                    for (std::ptrdiff_t cc = c; cc < cend; ++cc) {
                        const std::size_t idx = static_cast<std::size_t>(q) * w_ + static_cast<std::size_t>(cc);
                        const float wk = level_weight(idx, k);
                        if (wk != 0.0f) orow[cc] += wk * izr * lv.inv_zcol[static_cast<std::size_t>(cc)] * lanes[cc - c];
                    }
                }
            }
        }
    }

    FastBlurScheme scheme_;
    std::size_t h_ = 0, w_ = 0;
    int rmax_ = 0;
    std::vector<Level> levels_;
    std::vector<std::uint16_t> lo_;  // per pixel: index of the level at or below σ
    std::vector<float> w_hi_;        // per pixel: weight of level lo+1 (0 when σ is on level lo)
};

PRODEB_END_NAMESPACE
