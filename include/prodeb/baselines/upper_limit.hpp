// SPDX-License-Identifier: MIT
// prodeb — the least-squares quality ceiling (docs/design.md §4 "upper limit"): the Zhang–Nayar problem
// min ‖F p − T'‖², 0 ≤ p ≤ 1, solved to convergence.
//
// Solver: FISTA (Beck & Teboulle) with gradient-based adaptive restart (O'Donoghue & Candès):
//   y = x_k + β_k (x_k − x_{k−1}),  x_{k+1} = clip(y − ∇f(y)/L),  ∇f(y) = Fᵀ(F y − T'),
//   t_{k+1} = (1 + √(1 + 4 t_k²))/2,  β_k = (t_k − 1)/t_{k+1},
// and the momentum restarts (t = 1) whenever (y − x_{k+1})·(x_{k+1} − x_k) > 0, i.e. when the step
// goes against the momentum. Start x_0 = clip(T'). Stops when ‖x_{k+1} − x_k‖ ≤ tol·‖x_k‖ (default
// 1e-7) on a step without restart (a restart step can land near x_k by the momentum's reversal,
// far from the solution), or at the iteration cap (default 2000). Two applications (F, Fᵀ) per
// iteration. In float the rounding floor of the relative change is near 1e-7, so the default
// tolerance is reached only on easy scenes; kkt_residual says how close the cap got.
//
// Step 1/L with L ≥ λmax(FᵀF) = ‖F‖₂²: power iteration on FᵀF from the all-ones image gives the
// Rayleigh quotient ‖F v‖²/‖v‖², a lower bound that rises towards λmax; it is multiplied by a
// safety factor (default 1.1, covering an estimate up to 9% low) and capped by the proven bound
// ‖F‖₂² ≤ ‖F‖₁‖F‖∞ = max(Fᵀ1)·max(F1) (F is non-negative), so L never exceeds what is provably
// enough: L = max(λ, min(safety·λ, bound)).
#pragma once

#include "prodeb/baselines/result.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE

struct UpperLimitOptions {
    int max_iterations = 2000;      ///< FISTA iteration cap (≥ 0)
    double tolerance = 1e-7;        ///< stop when ‖Δx‖ ≤ tol·‖x‖ (finite, ≥ 0)
    int power_iterations = 50;      ///< cap on power iterations for L (≥ 1; stops once λ settles to 1e-6)
    double lipschitz_safety = 1.1;  ///< factor on the power estimate (finite, ≥ 1)
    bool record_objective = false;  ///< fill objective_history (one more application of F per iteration)
};

/// Throws std::invalid_argument naming the first invalid option.
inline void validate(const UpperLimitOptions& o) {
    if (o.max_iterations < 0)
        throw std::invalid_argument("prodeb: upper_limit: max_iterations = " + std::to_string(o.max_iterations) + " must be >= 0");
    if (!std::isfinite(o.tolerance) || o.tolerance < 0.0)
        throw std::invalid_argument("prodeb: upper_limit: tolerance = " + std::to_string(o.tolerance) + " must be finite and >= 0");
    if (o.power_iterations < 1)
        throw std::invalid_argument("prodeb: upper_limit: power_iterations = " + std::to_string(o.power_iterations) + " must be >= 1");
    if (!std::isfinite(o.lipschitz_safety) || o.lipschitz_safety < 1.0)
        throw std::invalid_argument("prodeb: upper_limit: lipschitz_safety = " + std::to_string(o.lipschitz_safety) + " must be finite and >= 1");
}

/// The Lipschitz constant of ∇½‖F p − T'‖² = FᵀF(p) − FᵀT' as used by upper_limit.
struct LipschitzEstimate {
    double power = 0.0;  ///< Rayleigh quotient after the power iteration (≤ λmax)
    double bound = 0.0;  ///< max(Fᵀ1)·max(F1) (≥ λmax)
    double L = 0.0;      ///< max(power, min(safety·power, bound))
    int iterations = 0;  ///< power iterations done
    int applications = 0;  ///< applications of F or Fᵀ spent
};

template <class Model>
LipschitzEstimate lipschitz_estimate(const Model& model, int max_iterations = 50, double safety = 1.1) {
    if (max_iterations < 1) throw std::invalid_argument("prodeb: lipschitz_estimate: max_iterations must be >= 1");
    if (!std::isfinite(safety) || safety < 1.0) throw std::invalid_argument("prodeb: lipschitz_estimate: safety must be finite and >= 1");
    LipschitzEstimate e;
    const Extent ext = model.extent();
    Image v(ext, 1.0f), u, wv;
    {
        const Image col = model.adjoint(v);  // Fᵀ1: column sums of F
        ++e.applications;
        double cmax = 0.0;
        for (std::size_t i = 0; i < col.size(); ++i) cmax = std::max(cmax, static_cast<double>(col[i]));
        model.apply(v, u);  // F1: row sums (also the first power step)
        ++e.applications;
        double rmax = 0.0;
        for (std::size_t i = 0; i < u.size(); ++i) rmax = std::max(rmax, static_cast<double>(u[i]));
        e.bound = cmax * rmax;
    }
    double lambda = 0.0;
    for (int k = 0; k < max_iterations; ++k) {
        if (k > 0) {
            model.apply(v, u);
            ++e.applications;
        }
        const double vv = detail::dot(v, v);
        const double next = detail::dot(u, u) / vv;
        e.iterations = k + 1;
        const bool settled = k > 0 && next - lambda <= 1e-6 * next;
        lambda = std::max(lambda, next);
        if (settled || k + 1 == max_iterations) break;
        model.adjoint(u, wv);
        ++e.applications;
        float m = 0.0f;
        for (std::size_t i = 0; i < wv.size(); ++i) m = std::max(m, std::fabs(wv[i]));
        if (!(m > 0.0f)) break;  // F v = 0: nothing more to learn
        const float inv = 1.0f / m;  // rescale (the quotient does not depend on the scale)
        for (std::size_t i = 0; i < wv.size(); ++i) v[i] = wv[i] * inv;
    }
    e.power = lambda;
    e.L = std::max(lambda, std::min(safety * lambda, e.bound));
    return e;
}

/// The least-squares upper limit against the scaled target T' (finite, ≥ 0, the model's size).
/// result.kkt_residual is max |projected gradient| at the returned P (two more applications).
template <class Model>
BaselineResult upper_limit(const Image& target_scaled, const Model& model, const UpperLimitOptions& o = {}) {
    validate(o);
    detail::validate_baseline_target(target_scaled, model.extent(), "upper_limit");
    const Image& t = target_scaled;
    const std::size_t h = t.height(), w = t.width();
    BaselineResult res;
    const LipschitzEstimate le = lipschitz_estimate(model, o.power_iterations, o.lipschitz_safety);
    res.forward_applications += le.applications;
    res.lipschitz = le.L;
    const double inv_l = 1.0 / le.L;

    Image x = detail::clipped_copy(t, nullptr), x_prev = x, x_next(t.extent()), y(t.extent()), fy, g, fx;
    if (o.record_objective) {
        model.apply(x, fx);
        ++res.forward_applications;
        res.objective_history.push_back(detail::squared_distance(fx, t));
    }
    double tk = 1.0;
    res.stop = StopReason::iteration_limit;
    for (int k = 0; k < o.max_iterations; ++k) {
        const double t_next = 0.5 * (1.0 + std::sqrt(1.0 + 4.0 * tk * tk));
        const double beta = (tk - 1.0) / t_next;
        detail::for_rows(h, w, [&](std::size_t i) {
            const float *a = x.row(i), *b = x_prev.row(i);
            float* d = y.row(i);
            for (std::size_t j = 0; j < w; ++j)
                d[j] = static_cast<float>(static_cast<double>(a[j]) + beta * (static_cast<double>(a[j]) - static_cast<double>(b[j])));
        });
        model.apply(y, fy);
        for (std::size_t i = 0; i < fy.size(); ++i) fy[i] -= t[i];
        model.adjoint(fy, g);
        res.forward_applications += 2;
        // x_next = clip(y − g/L), and the restart test (y − x_next)·(x_next − x) in the same pass.
        const double against = detail::sum_over_rows(h, w, [&](std::size_t i) {
            const float *yr = y.row(i), *gr = g.row(i), *xr = x.row(i);
            float* nr = x_next.row(i);
            for (std::size_t j = 0; j < w; ++j)
                nr[j] = detail::clip01(static_cast<float>(static_cast<double>(yr[j]) - inv_l * static_cast<double>(gr[j])));
            return detail::lane_sum(w, [&](std::size_t j) {
                return (static_cast<double>(yr[j]) - static_cast<double>(nr[j])) * (static_cast<double>(nr[j]) - static_cast<double>(xr[j]));
            });
        });
        const double change2 = detail::squared_distance(x_next, x);
        const double norm2 = detail::dot(x, x);
        std::swap(x_prev, x);
        std::swap(x, x_next);
        res.iterations = k + 1;
        if (o.record_objective) {
            model.apply(x, fx);
            ++res.forward_applications;
            res.objective_history.push_back(detail::squared_distance(fx, t));
        }
        if (against > 0.0) {
            tk = 1.0;
            ++res.restarts;
        } else {
            tk = t_next;
        }
        // A restart step is not tested: there the new point can land close to x_k by the
        // momentum's reversal, far from a stationary point.
        if (against <= 0.0 && std::sqrt(change2) <= o.tolerance * std::sqrt(norm2)) {
            res.stop = StopReason::tolerance;
            break;
        }
    }
    // Final objective, gradient and the KKT residual at x.
    model.apply(x, fx);
    res.objective = detail::squared_distance(fx, t);
    for (std::size_t i = 0; i < fx.size(); ++i) fx[i] -= t[i];
    model.adjoint(fx, g);
    res.forward_applications += 2;
    std::size_t binding = 0;
    double kkt = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i) {
        double v = g[i];
        if (x[i] <= 0.0f) {
            binding += v > 0.0;
            v = std::min(v, 0.0);
        } else if (x[i] >= 1.0f) {
            binding += v < 0.0;
            v = std::max(v, 0.0);
        }
        kkt = std::max(kkt, std::fabs(v));
    }
    res.kkt_residual = kkt;
    res.bounds = bound_report(x, t, model.attenuation(), binding);
    res.projector = std::move(x);
    return res;
}

PRODEB_END_NAMESPACE
