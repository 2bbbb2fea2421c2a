// SPDX-License-Identifier: MIT
// prodeb — finding the dots of a captured calibration pattern and fitting each one's blur σ
// (docs/design.md §4, last bullet).
//
// The model. The forward model (§3) blurs every source pixel with the sampled, window-normalised
// Gaussian t(d) = g(d)/Z, g(d) = exp(−d²/2σ²), |d| ≤ ceil(3σ), and scales by the attenuation a. A
// dot of s×s pixels whose σ is (locally) constant therefore appears as b + A·u(y)·u(x) with
// u(p) = Σ_{k<s} t(p − first − k) (the box convolved with the sampled kernel) and A = a·(dot −
// background level). Fitting this discrete model, rather than the moments of a continuous Gaussian,
// is what makes small σ measurable: at σ = 0.3 the first tap is only 0.4 % of the centre one, and
// the sampled kernel's variance (0.008) is nothing like σ² (0.09). The dot's own size is in u: the
// box of s pixels contributes its variance (s² − 1)/12 per axis exactly, never subtracted
// approximately. The attenuation only scales A, so σ does not depend on it (and a = A/(dot −
// background level) comes out as a by-product).
//
// The fit, per dot, in a window of ±floor(spacing/2) pixels around the dot's expected position
// (known: projector and camera are coaxial, §1), by least squares:
//   • for a given σ, the amplitude A ≥ 0 and a constant background b are linear and solved in
//     closed form, so only σ is searched: 25 samples on [0, spacing/2] (denser at small σ), then
//     golden section to 1e-3 px around the best one (later passes: around the previous σ);
//   • neighbours: `passes` Jacobi passes (default 4); pass k first subtracts, inside the window, the
//     fitted models of the eight neighbouring dots from pass k−1, so that tails reaching into the
//     window (large σ) are taken neither for this dot's blur nor for its background. Every dot of a
//     pass reads only the previous pass's fits, so results do not depend on the thread count;
//   • background: fitted per window (the window's border is mostly background, the model's tails
//     are part of the fit, so no border-median bias from the dot's own tails); in the last pass it
//     is held at the value of a plane fitted through the 3×3 neighbourhood's backgrounds: the
//     background is smooth, and a fixed background stops trading off against σ through the noise
//     (about a third less noise in σ at σ = 3). A projector black level > 0 is not flat after
//     blurring near the image border (§3's normalisation over the in-image window brightens it
//     there): subtract a dark frame (calibrate.hpp) when the pattern's background level is not 0.
// Per dot, σ's standard error is sqrt(2·noise²/R''(σ)) (R the residual, A and b profiled out).
//
// Problems are reported per dot (DotStatus), never fitted silently, checked in this order:
//   border     the window leaves the image (the dot is too close to the edge to see its blur);
//   missing    no dot signal: fitted peak A·max(M) ≤ max(min_snr·noise, min_peak) (occluded, or
//              outside the projection) — unless the window is brighter than the visible dots'
//              background by at least half a dot's energy spread over its cell: then the dot has been
//              blurred into a flat field and is reported as merged;
//   merged     the dot is too wide for the spacing: its effective width
//              σ_eff = sqrt(σ² + (s² − 1)/12) exceeds max_sigma_per_spacing·spacing (default 1/4:
//              at the window border, half a spacing away, the dot has fallen below exp(−2) = 14 % of
//              its peak; beyond that the neighbours' overlap makes σ, amplitudes and background trade
//              off and the fitted σ comes out low), or σ reached the search bound spacing/2;
//   displaced  the centroid of the dot's upper half (signal above half its maximum) lies more than
//              max_offset px from where it was projected (misregistration, occlusion of one side);
//   poor_fit   the residual RMS over the window exceeds hypot(max_residual_noise·noise,
//              max_residual_peak·peak) (a correct fit leaves the noise: RMS ≈ noise·(1 ± 1/√(2n)),
//              n ≈ 225 pixels; the peak term allows for σ varying across the dot).
// The noise is estimated from the data: the median over the windows of 1.4826·MAD of each window's
// fit residuals.
#pragma once

#include "prodeb/calibration/dot_pattern.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/median.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

enum class DotStatus { ok, missing, merged, border, displaced, poor_fit };

inline const char* to_string(DotStatus s) {
    switch (s) {
        case DotStatus::ok: return "ok";
        case DotStatus::missing: return "missing";
        case DotStatus::merged: return "merged";
        case DotStatus::border: return "border";
        case DotStatus::displaced: return "displaced";
        case DotStatus::poor_fit: return "poor fit";
    }
    return "?";
}

/// Why a dot with this status cannot be used (for error messages).
inline const char* explain(DotStatus s) {
    switch (s) {
        case DotStatus::ok: return "usable";
        case DotStatus::missing: return "no dot signal above the noise (occluded, or blurred flat)";
        case DotStatus::merged: return "blur too large for the dot spacing (overlaps its neighbours)";
        case DotStatus::border: return "fit window leaves the image";
        case DotStatus::displaced: return "dot not where it was projected";
        case DotStatus::poor_fit: return "the blur model does not fit the dot";
    }
    return "?";
}

struct DotFitOptions {
    int passes = 4;                       ///< fitting passes (≥ 1); pass k subtracts the neighbours of pass k−1
    double min_snr = 5.0;                 ///< missing unless the fitted peak exceeds min_snr × the noise estimate …
    double min_peak = 0.005;              ///< … and this absolute contrast over the background
    double max_sigma_per_spacing = 0.25;  ///< merged when sqrt(σ² + (s²−1)/12) > this × the smaller spacing
    double max_offset = 1.0;              ///< displaced when the centroid is farther than this (px) from the dot
    double max_residual_noise = 1.5;      ///< poor fit when residual RMS > hypot(max_residual_noise·noise,
    double max_residual_peak = 0.02;      ///<                                    max_residual_peak·peak)
    bool smooth_background = true;        ///< last pass: background level from a plane through the 3×3 neighbours' levels
};

/// Throws std::invalid_argument naming the first option that is NaN or out of range.
inline void validate(const DotFitOptions& o) {
    auto need = [](bool ok, const char* name, double v, const char* rule) {
        if (!ok) throw std::invalid_argument(std::string("prodeb: dot fit option ") + name + " = " + std::to_string(v) + " must be " + rule);
    };
    need(o.passes >= 1 && o.passes <= 100, "passes", o.passes, "in [1, 100]");
    need(std::isfinite(o.min_snr) && o.min_snr >= 0.0, "min_snr", o.min_snr, "finite and >= 0");
    need(std::isfinite(o.min_peak) && o.min_peak >= 0.0, "min_peak", o.min_peak, "finite and >= 0");
    need(std::isfinite(o.max_sigma_per_spacing) && o.max_sigma_per_spacing > 0.0 && o.max_sigma_per_spacing <= 0.5, "max_sigma_per_spacing",
         o.max_sigma_per_spacing, "in (0, 0.5]");
    need(std::isfinite(o.max_offset) && o.max_offset > 0.0, "max_offset", o.max_offset, "finite and > 0");
    need(std::isfinite(o.max_residual_noise) && o.max_residual_noise >= 0.0, "max_residual_noise", o.max_residual_noise, "finite and >= 0");
    need(std::isfinite(o.max_residual_peak) && o.max_residual_peak >= 0.0, "max_residual_peak", o.max_residual_peak, "finite and >= 0");
}

/// One dot's measurement.
struct DotFit {
    std::size_t grid_row = 0, grid_col = 0;
    double y = 0.0, x = 0.0;  ///< the dot's centre in the image (px)
    DotStatus status = DotStatus::missing;
    double sigma = 0.0;         ///< fitted blur σ (px) of the forward model's Gaussian
    double amplitude = 0.0;     ///< A: the scale of the unit-energy dot model, a·(dot − background level)
    double attenuation = 0.0;   ///< A / (dot level − background level): the forward model's a at the dot
    double background = 0.0;    ///< the background level subtracted
    double peak = 0.0;          ///< A·max(model): the dot's contrast over the background
    double sigma_stderr = 0.0;  ///< standard error of σ from the noise estimate and the fit's curvature
    double residual_rms = 0.0;  ///< RMS of data − model over the window
    double offset_y = 0.0, offset_x = 0.0;  ///< centroid − centre (px)
    bool usable() const noexcept { return status == DotStatus::ok; }
};

/// How many dots have each status.
struct DotCounts {
    std::size_t total = 0, ok = 0, missing = 0, merged = 0, border = 0, displaced = 0, poor_fit = 0;
    std::size_t unusable() const noexcept { return total - ok; }
    std::size_t of(DotStatus s) const noexcept {
        switch (s) {
            case DotStatus::ok: return ok;
            case DotStatus::missing: return missing;
            case DotStatus::merged: return merged;
            case DotStatus::border: return border;
            case DotStatus::displaced: return displaced;
            case DotStatus::poor_fit: return poor_fit;
        }
        return 0;
    }
};

inline DotCounts count_dots(const std::vector<DotFit>& dots) {
    DotCounts c;
    c.total = dots.size();
    for (const DotFit& d : dots) {
        switch (d.status) {
            case DotStatus::ok: ++c.ok; break;
            case DotStatus::missing: ++c.missing; break;
            case DotStatus::merged: ++c.merged; break;
            case DotStatus::border: ++c.border; break;
            case DotStatus::displaced: ++c.displaced; break;
            case DotStatus::poor_fit: ++c.poor_fit; break;
        }
    }
    return c;
}

/// Every dot's fit, in grid order (row-major: index = grid_row·grid + grid_col).
struct DotFitReport {
    std::vector<DotFit> dots;
    DotCounts counts;
    double noise_estimate = 0.0;  ///< robust σ of the fit residuals (image units)
};

namespace detail {

/// The forward model's 1-D kernel t(d) for one σ, as a cumulative sum, and the profile of a box
/// of s pixels sampled at any positions.
class DotProfile {
public:
    void set_sigma(double sigma) {
        r_ = sigma > 0.0 ? static_cast<long>(std::ceil(3.0 * sigma)) : 0;
        const std::size_t r = static_cast<std::size_t>(r_);
        g_.resize(r + 1);
        g_[0] = 1.0;
        // g(d) = q^(d²) with q = exp(−1/2σ²), by the recurrence g(d+1) = g(d)·q^(2d+1): one exp.
        if (r > 0) {
            const double q = std::exp(-0.5 / (sigma * sigma)), q2 = q * q;
            double step = q;
            for (std::size_t d = 1; d <= r; ++d) {
                g_[d] = g_[d - 1] * step;
                step *= q2;
            }
        }
        double z = 0.0;
        for (std::size_t d = r; d >= 1; --d) z += 2.0 * g_[d];
        z += 1.0;
        cum_.resize(2 * r + 2);
        cum_[0] = 0.0;
        double c = 0.0;
        for (long d = -r_; d <= r_; ++d) {
            c += g_[static_cast<std::size_t>(d < 0 ? -d : d)] / z;
            cum_[static_cast<std::size_t>(d + r_ + 1)] = c;
        }
    }
    /// u[i] = Σ_{k<s} t(lo + i − first − k) for i < n.
    void profile(long lo, std::size_t n, long first, long s, double* u) const {
        for (std::size_t i = 0; i < n; ++i) {
            const long p = lo + static_cast<long>(i) - first;
            u[i] = cum(p) - cum(p - s);
        }
    }

private:
    // Σ_{d ≤ x} t(d).
    double cum(long x) const {
        const long m = std::clamp(x + r_ + 1, 0L, 2 * r_ + 1);
        return cum_[static_cast<std::size_t>(m)];
    }
    long r_ = 0;
    std::vector<double> g_, cum_;
};

/// A dot's fit window: rows [r0, r0+ny), columns [c0, c0+nx); `clipped` when it leaves the image.
struct DotWindow {
    long r0 = 0, c0 = 0;
    std::size_t ny = 0, nx = 0;
    bool clipped = false;
};

inline DotWindow dot_window(const DotPattern& p, std::size_t gr, std::size_t gc) {
    const long s = p.dot_size;
    const long hy = static_cast<long>(p.spacing_y / 2), hx = static_cast<long>(p.spacing_x / 2);
    const long fr = static_cast<long>(p.box_rows[gr]), fc = static_cast<long>(p.box_cols[gc]);
    long r0 = fr + (s - 1) / 2 - hy, r1 = fr + s / 2 + hy, c0 = fc + (s - 1) / 2 - hx, c1 = fc + s / 2 + hx;
    DotWindow w;
    const long H = static_cast<long>(p.extent.h), W = static_cast<long>(p.extent.w);
    w.clipped = r0 < 0 || c0 < 0 || r1 >= H || c1 >= W;
    r0 = std::max(r0, 0L);
    c0 = std::max(c0, 0L);
    r1 = std::min(r1, H - 1);
    c1 = std::min(c1, W - 1);
    w.r0 = r0;
    w.c0 = c0;
    w.ny = static_cast<std::size_t>(r1 - r0 + 1);
    w.nx = static_cast<std::size_t>(c1 - c0 + 1);
    return w;
}

/// The value at dot k of the least-squares plane through the values of k's 3×3 neighbourhood in
/// the grid (dots with clipped windows left out); the mean when the points are collinear.
inline double local_plane(const std::vector<double>& v, const std::vector<char>& skip, std::size_t g, std::size_t k) {
    const long r = static_cast<long>(k / g), c = static_cast<long>(k % g), gl = static_cast<long>(g);
    // Normal equations of v ≈ p0 + p1·dr + p2·dc in offsets from the dot.
    double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0, t0 = 0, t1 = 0, t2 = 0;
    for (long dr = -1; dr <= 1; ++dr)
        for (long dc = -1; dc <= 1; ++dc) {
            const long nr = r + dr, nc = c + dc;
            if (nr < 0 || nc < 0 || nr >= gl || nc >= gl) continue;
            const std::size_t m = static_cast<std::size_t>(nr * gl + nc);
            if (skip[m]) continue;
            const double x = static_cast<double>(dr), y = static_cast<double>(dc), val = v[m];
            s00 += 1; s01 += x; s02 += y; s11 += x * x; s12 += x * y; s22 += y * y;
            t0 += val; t1 += x * val; t2 += y * val;
        }
    // Solve the 3×3 system by Cramer's rule; p0 is the value at the dot.
    const double det = s00 * (s11 * s22 - s12 * s12) - s01 * (s01 * s22 - s12 * s02) + s02 * (s01 * s12 - s11 * s02);
    if (!(std::fabs(det) > 1e-9)) return s00 > 0 ? t0 / s00 : v[k];
    const double d0 = t0 * (s11 * s22 - s12 * s12) - s01 * (t1 * s22 - s12 * t2) + s02 * (t1 * s12 - s11 * t2);
    return d0 / det;
}

/// A dot's model parameters between passes.
struct DotModel {
    bool present = false;
    double sigma = 0.0, amplitude = 0.0, background = 0.0;
};

/// Scratch and the single-dot least-squares fit (σ searched; A and the background in closed form).
class DotFitter {
public:
    DotFitter(const DotPattern& p, const Image& captured) : p_(p), img_(captured) {}

    /// The window data minus the given dots' models (this dot's own too when include_self).
    void load(std::size_t gr, std::size_t gc, const std::vector<DotModel>& models, bool include_self) {
        win_ = dot_window(p_, gr, gc);
        gr_ = gr;
        gc_ = gc;
        const std::size_t ny = win_.ny, nx = win_.nx;
        d_.assign(ny * nx, 0.0);
        raw_sum_ = 0.0;
        for (std::size_t i = 0; i < ny; ++i) {
            const float* row = img_.row(static_cast<std::size_t>(win_.r0) + i) + win_.c0;
            for (std::size_t j = 0; j < nx; ++j) {
                d_[i * nx + j] = static_cast<double>(row[j]);
                raw_sum_ += static_cast<double>(row[j]);
            }
        }
        const long g = p_.grid;
        for (long dr = -1; dr <= 1; ++dr)
            for (long dc = -1; dc <= 1; ++dc) {
                const long nr = static_cast<long>(gr) + dr, nc = static_cast<long>(gc) + dc;
                if (nr < 0 || nc < 0 || nr >= g || nc >= g || (dr == 0 && dc == 0 && !include_self)) continue;
                const DotModel& m = models[static_cast<std::size_t>(nr * g + nc)];
                if (!m.present || !(m.amplitude > 0.0)) continue;
                model_profiles(m.sigma, static_cast<std::size_t>(nr), static_cast<std::size_t>(nc));
                for (std::size_t i = 0; i < ny; ++i)
                    for (std::size_t j = 0; j < nx; ++j) d_[i * nx + j] -= m.amplitude * uy_[i] * ux_[j];
            }
    }
    double pixels() const { return static_cast<double>(d_.size()); }
    /// Mean of the window's pixels as captured (before any subtraction).
    double raw_mean() const { return raw_sum_ / static_cast<double>(d_.size()); }

    /// Fits σ ∈ [0, sigma_max], A ≥ 0 and (with free_offset) a constant background to the loaded
    /// data − offset. hint ≥ 0 (the previous pass's σ) searches a bracket around it first; the full search
    /// runs when there is no hint or the best σ lands on the bracket's edge. Returns σ; afterwards
    /// the loaded data hold the data minus the fitted background.
    double fit(double offset, double sigma_max, double hint, bool free_offset) {
        for (double& v : d_) v -= offset;
        free_offset_ = free_offset;
        data_moments();
        double best = -1.0;
        if (hint >= 0.0) {
            const double w = 0.25 + 0.1 * hint;
            const double a = std::max(0.0, hint - w), b = std::min(sigma_max, hint + w);
            const double s = golden(a, b);
            const bool edge = (s - a < 2e-3 && a > 0.0) || (b - s < 2e-3 && b < sigma_max);
            if (!edge) best = s;
        }
        if (best < 0.0) {
            // 25 samples on [0, sigma_max], denser at small σ, then golden section around the best.
            constexpr int samples = 24;
            auto sample = [&](int k) { const double t = static_cast<double>(k) / samples; return sigma_max * t * t; };
            double best_r = residual(0.0);
            int best_k = 0;
            for (int k = 1; k <= samples; ++k) {
                const double r = residual(sample(k));
                if (r < best_r) { best_r = r; best_k = k; }
            }
            best = sample(best_k);
            const double s = golden(sample(std::max(best_k - 1, 0)), sample(std::min(best_k + 1, samples)));
            if (residual(s) <= best_r) best = s;
        }
        residual(best);  // leaves A and the background constant for best
        sigma_ = best;
        // Fold the fitted constant into the data, so that later steps see background-free data.
        for (double& v : d_) v -= beta_;
        background_ = offset + beta_;
        free_offset_ = false;
        data_moments();
        residual(best);
        return best;
    }
    double amplitude() const { return amp_; }
    /// The background at the dot of the last fit (offset plus the fitted constant).
    double background() const { return background_; }

    /// After fit(): the residual's second derivative in σ at the fitted σ (central differences;
    /// one-sided at the bounds), for σ's standard error.
    double curvature(double sigma_max) {
        const double h = std::max(0.01, 0.02 * sigma_), s = std::clamp(sigma_, h, sigma_max - h);
        const double r0 = residual(s - h), r1 = residual(s), r2 = residual(s + h);
        residual(sigma_);
        return (r0 - 2.0 * r1 + r2) / (h * h);
    }
    /// After fit(): residual RMS, peak, centroid offsets; returns 1.4826·MAD of the residuals.
    double finish(DotFit& out) {
        const std::size_t ny = win_.ny, nx = win_.nx;
        residual(sigma_);
        double ss = 0.0, maxd = -1e300, umax_y = 0.0, umax_x = 0.0;
        scratch_.clear();
        for (std::size_t i = 0; i < ny; ++i) umax_y = std::max(umax_y, uy_[i]);
        for (std::size_t j = 0; j < nx; ++j) umax_x = std::max(umax_x, ux_[j]);
        for (std::size_t i = 0; i < ny; ++i)
            for (std::size_t j = 0; j < nx; ++j) {
                const double v = d_[i * nx + j];
                const double e = v - amp_ * uy_[i] * ux_[j];
                ss += e * e;
                scratch_.push_back(e);
                maxd = std::max(maxd, v);
            }
        out.residual_rms = std::sqrt(ss / static_cast<double>(ny * nx));
        out.peak = amp_ * umax_y * umax_x;
        out.offset_y = out.offset_x = 0.0;
        if (maxd > 0.0) {
            // Centroid of the part above half the maximum (robust to the tails and the noise).
            const double thr = 0.5 * maxd;
            double w = 0.0, sy = 0.0, sx = 0.0;
            for (std::size_t i = 0; i < ny; ++i)
                for (std::size_t j = 0; j < nx; ++j) {
                    const double v = d_[i * nx + j] - thr;
                    if (v <= 0.0) continue;
                    w += v;
                    sy += v * (static_cast<double>(win_.r0) + static_cast<double>(i));
                    sx += v * (static_cast<double>(win_.c0) + static_cast<double>(j));
                }
            if (w > 0.0) {
                out.offset_y = sy / w - out.y;
                out.offset_x = sx / w - out.x;
            }
        }
        // The window has at least one pixel and the captured image is finite (checked by fit_dots).
        const double med = median_in_place(scratch_, "fit_dots: window residuals");
        for (double& e : scratch_) e = std::fabs(e - med);
        return 1.4826 * median_in_place(scratch_, "fit_dots: window residuals");
    }

private:
    // Golden-section minimum of the residual on [a, b] to 1e-3 px (the residual is smooth apart
    // from the tiny steps where ceil(3σ) changes).
    double golden(double a, double b) {
        const double invphi = 0.6180339887498949;
        double x1 = b - invphi * (b - a), x2 = a + invphi * (b - a);
        double f1 = residual(x1), f2 = residual(x2);
        while (b - a > 1e-3) {
            if (f1 <= f2) {
                b = x2; x2 = x1; f2 = f1; x1 = b - invphi * (b - a); f1 = residual(x1);
            } else {
                a = x1; x1 = x2; f1 = f2; x2 = a + invphi * (b - a); f2 = residual(x2);
            }
        }
        return f1 <= f2 ? x1 : x2;
    }
    void model_profiles(double sigma, std::size_t gr, std::size_t gc) {
        prof_.set_sigma(sigma);
        uy_.resize(win_.ny);
        ux_.resize(win_.nx);
        prof_.profile(win_.r0, win_.ny, static_cast<long>(p_.box_rows[gr]), p_.dot_size, uy_.data());
        prof_.profile(win_.c0, win_.nx, static_cast<long>(p_.box_cols[gc]), p_.dot_size, ux_.data());
    }
    // σ-independent data sums ‖d‖² and Σd.
    void data_moments() {
        dd_ = d1_ = 0.0;
        for (double v : d_) {
            dd_ += v * v;
            d1_ += v;
        }
    }
    // ‖d − A·M_σ − β‖² at the least-squares A ≥ 0 and (with free_offset_) constant β; sets amp_,
    // beta_. With n pixels and m1 = ΣM: A = (⟨d,M⟩ − m1·Σd/n) / (⟨M,M⟩ − m1²/n), β = (Σd − m1·A)/n.
    double residual(double sigma) {
        model_profiles(sigma, gr_, gc_);
        const std::size_t ny = win_.ny, nx = win_.nx;
        double dm = 0.0, yy = 0.0, xx = 0.0, sy = 0.0, sx = 0.0;
        const double* ux = ux_.data();
        for (std::size_t i = 0; i < ny; ++i) {
            // Four partial sums: independent chains the compiler can pipeline.
            double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0;
            const double* row = d_.data() + i * nx;
            std::size_t j = 0;
            for (; j + 4 <= nx; j += 4) {
                t0 += row[j] * ux[j];
                t1 += row[j + 1] * ux[j + 1];
                t2 += row[j + 2] * ux[j + 2];
                t3 += row[j + 3] * ux[j + 3];
            }
            for (; j < nx; ++j) t0 += row[j] * ux[j];
            dm += uy_[i] * ((t0 + t1) + (t2 + t3));
            yy += uy_[i] * uy_[i];
            sy += uy_[i];
        }
        for (std::size_t j = 0; j < nx; ++j) {
            xx += ux[j] * ux[j];
            sx += ux[j];
        }
        const double mm = yy * xx, m1 = sy * sx, cnt = static_cast<double>(ny * nx);
        double num = dm, den = mm;
        if (free_offset_) {
            num -= m1 * d1_ / cnt;
            den -= m1 * m1 / cnt;
        }
        amp_ = den > 1e-12 * mm && num > 0.0 ? num / den : 0.0;
        beta_ = free_offset_ ? (d1_ - m1 * amp_) / cnt : 0.0;
        return dd_ - amp_ * dm - beta_ * d1_;
    }

    const DotPattern& p_;
    const Image& img_;
    DotWindow win_;
    std::size_t gr_ = 0, gc_ = 0;
    std::vector<double> d_, uy_, ux_, scratch_;
    DotProfile prof_;
    double dd_ = 0.0, amp_ = 0.0, sigma_ = 0.0, raw_sum_ = 0.0, background_ = 0.0;
    double d1_ = 0.0, beta_ = 0.0;
    bool free_offset_ = false;
};

}  // namespace detail

/// Finds and fits every dot of `pattern` in the captured image (the camera's view of the projected
/// pattern, same extent as the pattern). Throws std::invalid_argument for a size mismatch or invalid
/// options, std::domain_error for NaN/Inf pixels. Every dot gets a status; nothing is thrown for
/// unusable dots (see estimate_sigma_map for the policy).
inline DotFitReport fit_dots(const Image& captured, const DotPattern& pattern, const DotFitOptions& o = {}) {
    validate(o);
    if (captured.extent() != pattern.extent)
        throw std::invalid_argument("prodeb: fit_dots: the captured image is " + to_string(captured.extent()) + " but the dot pattern is " +
                                    to_string(pattern.extent));
    if (pattern.grid < 2 || pattern.box_rows.size() != static_cast<std::size_t>(pattern.grid) ||
        pattern.box_cols.size() != static_cast<std::size_t>(pattern.grid))
        throw std::invalid_argument("prodeb: fit_dots: the pattern is not initialised (use make_dot_pattern)");
    check_finite(captured, "fit_dots: captured image");
    const std::size_t g = static_cast<std::size_t>(pattern.grid), n = g * g;
    const double spacing = static_cast<double>(pattern.min_spacing());
    const double sigma_max = 0.5 * spacing;
    const double box_var = (static_cast<double>(pattern.dot_size) * pattern.dot_size - 1.0) / 12.0;
    const double level = pattern.dot_level - pattern.background_level;

    DotFitReport rep;
    rep.dots.resize(n);
    std::vector<char> clipped(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
        DotFit& d = rep.dots[k];
        d.grid_row = k / g;
        d.grid_col = k % g;
        d.y = pattern.centre_y(d.grid_row);
        d.x = pattern.centre_x(d.grid_col);
        clipped[k] = detail::dot_window(pattern, d.grid_row, d.grid_col).clipped;
    }

    // Jacobi passes: every dot reads only the previous pass's models. The last pass also records
    // the residuals, peaks and centroids.
    std::vector<detail::DotModel> prev(n), next(n);
    std::vector<double> prev_bg(n, 0.0), bg(n, 0.0), raw_mean(n, 0.0), window_pixels(n, 1.0), curvature(n, 0.0);
    std::vector<double> noise_part(n, 0.0);
    for (int pass = 0; pass < o.passes; ++pass) {
        const bool last = pass + 1 == o.passes;
        // The background is free in every pass but the last; the last one holds it at a plane
        // through the 3×3 neighbourhood's fitted backgrounds (the background is smooth, and a
        // fixed background no longer trades off against σ through the noise).
        const bool fixed_bg = last && pass > 0 && o.smooth_background;
        if (fixed_bg) {
            for (std::size_t k = 0; k < n; ++k) prev_bg[k] = prev[k].background;
            for (std::size_t k = 0; k < n; ++k)
                if (!clipped[k]) bg[k] = detail::local_plane(prev_bg, clipped, g, k);
        }
        parallel_for(n, [&](std::size_t b, std::size_t e) {
            detail::DotFitter f(pattern, captured);
            for (std::size_t k = b; k < e; ++k) {
                detail::DotModel& m = next[k];
                m = {};
                if (clipped[k]) continue;
                f.load(k / g, k % g, prev, false);
                raw_mean[k] = f.raw_mean();
                window_pixels[k] = f.pixels();
                m.sigma = f.fit(fixed_bg ? bg[k] : 0.0, sigma_max, pass > 0 && prev[k].present ? prev[k].sigma : -1.0, !fixed_bg);
                m.amplitude = f.amplitude();
                m.background = f.background();
                m.present = true;
                if (last) {
                    DotFit& d = rep.dots[k];
                    d.sigma = m.sigma;
                    d.amplitude = m.amplitude;
                    d.background = m.background;
                    d.attenuation = m.amplitude / level;
                    noise_part[k] = f.finish(d);
                    curvature[k] = f.curvature(sigma_max);
                }
            }
        });
        std::swap(prev, next);
    }

    // The noise: the median over the fitted windows of each window's robust residual σ.
    std::vector<double> noise_dots;
    for (std::size_t k = 0; k < n; ++k)
        if (!clipped[k]) noise_dots.push_back(noise_part[k]);
    rep.noise_estimate = noise_dots.empty() ? 0.0 : median_in_place(noise_dots, "fit_dots: noise estimate");

    const double noise = rep.noise_estimate;
    // Var(σ) = 2·noise²/R''(σ) for the least-squares residual R (linear parameters profiled out).
    for (std::size_t k = 0; k < n; ++k)
        rep.dots[k].sigma_stderr = clipped[k] ? 0.0 : curvature[k] > 0.0 ? noise * std::sqrt(2.0 / curvature[k]) : std::numeric_limits<double>::infinity();
    const double min_peak = std::max(o.min_snr * noise, o.min_peak);
    // References for telling a dot blurred flat (merged) from an absent one: the background and the
    // amplitude of the dots that show a signal.
    std::vector<double> ref_bg, ref_amp;
    for (std::size_t k = 0; k < n; ++k)
        if (!clipped[k] && rep.dots[k].amplitude > 0.0 && rep.dots[k].peak > min_peak) {
            ref_bg.push_back(rep.dots[k].background);
            ref_amp.push_back(rep.dots[k].amplitude);
        }
    const double bg_ref = ref_bg.empty() ? pattern.background_level : median_in_place(ref_bg);
    const double amp_ref = ref_amp.empty() ? level : median_in_place(ref_amp);
    const double flat_level = amp_ref * static_cast<double>(pattern.dot_size) * pattern.dot_size /
                              (static_cast<double>(pattern.spacing_y) * static_cast<double>(pattern.spacing_x));
    for (std::size_t k = 0; k < n; ++k) {
        DotFit& d = rep.dots[k];
        if (clipped[k]) { d.status = DotStatus::border; continue; }
        const double sigma_eff = std::sqrt(d.sigma * d.sigma + box_var);
        if (!(d.amplitude > 0.0) || d.peak <= min_peak)
            d.status = raw_mean[k] - bg_ref > std::max(0.5 * flat_level, o.min_snr * noise / std::sqrt(window_pixels[k])) ? DotStatus::merged
                                                                                                                   : DotStatus::missing;
        else if (sigma_eff > o.max_sigma_per_spacing * spacing || d.sigma >= sigma_max * (1.0 - 1e-3)) d.status = DotStatus::merged;
        else if (std::hypot(d.offset_y, d.offset_x) > o.max_offset) d.status = DotStatus::displaced;
        else if (d.residual_rms > std::hypot(o.max_residual_noise * noise, o.max_residual_peak * d.peak)) d.status = DotStatus::poor_fit;
        else d.status = DotStatus::ok;
    }
    rep.counts = count_dots(rep.dots);
    return rep;
}

PRODEB_END_NAMESPACE
