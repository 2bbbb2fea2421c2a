// SPDX-License-Identifier: MIT
// prodeb — what every classical method returns (docs/design.md §4): P, the least-squares objective, how the
// solver stopped, and how much the projector's range [0, 1] limited the result.
//
// The baselines never clip silently: the bound report says which fraction of P sits at 0 or 1, which
// fraction the method had to clip, and whether the scaled target T' is attainable at all (T' ≤ a
// everywhere: a pixel asking for more than full projector power cannot be reached, blur aside).
//
// Also the small shared helpers: target validation and dot products accumulated in double, per row
// and then over rows in a fixed order, so every result is independent of the thread count.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE

/// Why an iterative method stopped (direct methods: StopReason::direct).
enum class StopReason {
    direct,           ///< not iterative (none, closed form, Wiener)
    iteration_limit,  ///< ran the requested number of iterations / hit the iteration cap
    tolerance,        ///< relative change or relative gradient norm fell below the tolerance
    optimal,          ///< the projected gradient is exactly zero (a KKT point)
    stalled,          ///< no further progress possible in floating point (zero curvature, or no decrease)
};

inline const char* to_string(StopReason r) {
    switch (r) {
        case StopReason::direct: return "direct";
        case StopReason::iteration_limit: return "iteration limit";
        case StopReason::tolerance: return "tolerance";
        case StopReason::optimal: return "optimal";
        case StopReason::stalled: return "stalled";
    }
    return "?";
}

/// How the bounds 0 ≤ P ≤ 1 limited the result.
struct BoundReport {
    double at_zero_fraction = 0.0;       ///< fraction of pixels with P = 0
    double at_one_fraction = 0.0;        ///< fraction of pixels with P = 1 (full projector power)
    double saturated_fraction = 0.0;     ///< at_zero + at_one: pixels at a bound
    double clipped_fraction = 0.0;       ///< pixels whose value the method's last step wanted outside [0, 1]
                                         ///< (clipped; for Zhang–Nayar also those held at a bound)
    double unattainable_fraction = 0.0;  ///< pixels with T' > a: brighter than full power gives, even without blur
    double max_target_ratio = 0.0;       ///< max over pixels of T'/a (> 1: unattainable)
    bool attainable = true;              ///< unattainable_fraction == 0
};

/// The output of every classical method.
struct BaselineResult {
    Image projector;             ///< P, every value in [0, 1]
    double objective = 0.0;      ///< ‖F P − T'‖² (sum over pixels, accumulated in double)
    int iterations = 0;          ///< iterations done (0 for direct methods)
    StopReason stop = StopReason::direct;
    std::vector<double> objective_history;  ///< objective after 0, 1, … iterations (Zhang–Nayar always; upper
                                            ///< limit with record_objective; direct methods: the one value)
    BoundReport bounds;
    int forward_applications = 0;  ///< full applications of F or Fᵀ (the cost unit of the benchmarks)
    int sparse_applications = 0;   ///< applications of F to a sparse correction (cost ∝ its non-zeros)
    int backtracks = 0;            ///< Zhang–Nayar: step halvings done to keep the objective from increasing
    int restarts = 0;              ///< upper limit: momentum restarts
    double lipschitz = 0.0;        ///< upper limit: the L used (step 1/L)
    double kkt_residual = std::numeric_limits<double>::quiet_NaN();  ///< upper limit: max |projected gradient| at P
};

/// Relative slack of the attainability test T' ≤ a (float rounding of T' = s·T and a = 1/Ri²).
inline constexpr double attainable_slack = 1e-5;

namespace detail {

/// Throws std::invalid_argument unless t is non-empty and has extent e, std::domain_error unless every
/// value is finite and ≥ 0.
inline void validate_baseline_target(const Image& t, Extent e, const std::string& what) {
    if (t.empty()) throw std::invalid_argument("prodeb: " + what + ": the target is empty");
    if (t.height() != e.h || t.width() != e.w)
        throw std::invalid_argument("prodeb: " + what + ": target is " + to_string(t.extent()) +
                                    ", the forward model is " + to_string(e));
    check_finite(t, what + ": target");
    for (std::size_t i = 0; i < t.size(); ++i)
        if (t[i] < 0.0f)
            throw std::domain_error("prodeb: " + what + ": target value " + std::to_string(t[i]) + " at row " + std::to_string(i / t.width()) +
                                    ", column " + std::to_string(i % t.width()) + " is negative");
}

/// Below this many pixels the elementwise passes run on the calling thread (waking the pool costs
/// more than the work); the per-row results are the same either way.
inline constexpr std::size_t serial_pixel_limit = 1 << 15;

/// Elementwise over the rows of an h×w image: fn(i) handles row i (in parallel for large images).
template <class RowFn>
void for_rows(std::size_t h, std::size_t w, RowFn fn) {
    if (h * w < serial_pixel_limit) {
        for (std::size_t i = 0; i < h; ++i) fn(i);
        return;
    }
    parallel_for(h, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) fn(i);
    });
}

/// Σ_rows fn(i) over the rows of an h×w image: each row's value computed by fn(i) (in parallel for
/// large images), then summed over rows in order, so the result does not depend on the threads.
template <class RowFn>
double sum_over_rows(std::size_t h, std::size_t w, RowFn fn) {
    std::vector<double> part(h, 0.0);
    for_rows(h, w, [&](std::size_t i) { part[i] = fn(i); });
    double s = 0.0;
    for (double v : part) s += v;
    return s;
}

/// Σ_{j<n} term(j) in double with 8 interleaved partial sums combined in a fixed order: the same
/// value on every run, but no single serial chain of additions (which would cost ~4 cycles a term).
template <class Term>
double lane_sum(std::size_t n, Term term) {
    constexpr std::size_t K = 8;
    double acc[K] = {};
    std::size_t j = 0;
    for (; j + K <= n; j += K)
        for (std::size_t k = 0; k < K; ++k) acc[k] += term(j + k);
    for (std::size_t k = 0; j < n; ++j, ++k) acc[k] += term(j);
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

/// a·b in double.
inline double dot(const Image& a, const Image& b) {
    const std::size_t w = a.width();
    return sum_over_rows(a.height(), w, [&](std::size_t i) {
        const float *x = a.row(i), *y = b.row(i);
        return lane_sum(w, [&](std::size_t j) { return static_cast<double>(x[j]) * static_cast<double>(y[j]); });
    });
}

/// ‖a − b‖² in double.
inline double squared_distance(const Image& a, const Image& b) {
    const std::size_t w = a.width();
    return sum_over_rows(a.height(), w, [&](std::size_t i) {
        const float *x = a.row(i), *y = b.row(i);
        return lane_sum(w, [&](std::size_t j) {
            const double d = static_cast<double>(x[j]) - static_cast<double>(y[j]);
            return d * d;
        });
    });
}

inline float clip01(float v) { return v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v); }

/// P = clip(T') and the number of values that needed clipping.
inline Image clipped_copy(const Image& t, std::size_t* clipped) {
    Image p(t.extent());
    std::size_t n = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        p[i] = clip01(t[i]);
        n += p[i] != t[i];
    }
    if (clipped) *clipped = n;
    return p;
}

}  // namespace detail

/// The bound report of P against T' and the attenuation a; `clipped` pixels were clipped by the method.
inline BoundReport bound_report(const Image& p, const Image& target_scaled, const Image& atten, std::size_t clipped) {
    require_same_size(p, target_scaled, "bound_report");
    require_same_size(p, atten, "bound_report");
    BoundReport r;
    std::size_t zero = 0, one = 0, unreachable = 0;
    double max_ratio = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        zero += p[i] == 0.0f;
        one += p[i] == 1.0f;
        const double ratio = static_cast<double>(target_scaled[i]) / static_cast<double>(atten[i]);
        if (ratio > max_ratio) max_ratio = ratio;
        unreachable += ratio > 1.0 + attainable_slack;
    }
    const double n = static_cast<double>(p.size());
    r.at_zero_fraction = static_cast<double>(zero) / n;
    r.at_one_fraction = static_cast<double>(one) / n;
    r.saturated_fraction = static_cast<double>(zero + one) / n;
    r.clipped_fraction = static_cast<double>(clipped) / n;
    r.unattainable_fraction = static_cast<double>(unreachable) / n;
    r.max_target_ratio = max_ratio;
    r.attainable = unreachable == 0;
    return r;
}

/// ‖F p − T'‖² in double (one application of F).
template <class Model>
double least_squares_objective(const Model& model, const Image& p, const Image& target_scaled) {
    detail::validate_baseline_target(target_scaled, model.extent(), "least_squares_objective");
    const Image fp = model.apply(p);
    return detail::squared_distance(fp, target_scaled);
}

/// max_i |projected gradient of ½‖F p − T'‖²| over the box [0, 1]: g_i inside, min(g_i, 0) at p = 0,
/// max(g_i, 0) at p = 1, g = Fᵀ(F p − T'). Zero exactly at a KKT point (two applications).
template <class Model>
double projected_gradient_max(const Model& model, const Image& p, const Image& target_scaled) {
    detail::validate_baseline_target(target_scaled, model.extent(), "projected_gradient_max");
    Image r = model.apply(p);
    for (std::size_t i = 0; i < r.size(); ++i) r[i] -= target_scaled[i];
    const Image g = model.adjoint(r);
    double m = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i) {
        double v = g[i];
        if (p[i] <= 0.0f) v = std::min(v, 0.0);
        if (p[i] >= 1.0f) v = std::max(v, 0.0);
        m = std::max(m, std::fabs(v));
    }
    return m;
}

PRODEB_END_NAMESPACE
