// SPDX-License-Identifier: MIT
// prodeb — the Zhang–Nayar baseline (docs/design.md §4, paper ref. 7): minimise ‖F p − T'‖² subject to
// 0 ≤ p ≤ 1 by projected steepest descent from p0 = T' (clipped into [0, 1] should T' exceed 1, e.g.
// with a target scale above 1; the paper runs 10 iterations), or from a given start (options.start:
// e.g. ProDebNet's P: "network + refinement").
//
// One iteration, with g = Fᵀ(F p − T'):
//   1. hold the pixels at a bound whose gradient points out of the box: g_i = 0 where p_i = 0 and
//      g_i > 0, or p_i = 1 and g_i < 0;
//   2. exact line search along −g for the quadratic: α = g·g / (F g)·(F g);
//   3. p ← clip(p − α g, 0, 1).
// Dot products are accumulated in double. g = 0 stops (a KKT point); (F g)·(F g) = 0 with g ≠ 0, or a
// non-finite α, stops as "stalled" instead of dividing by zero.
//
// Monotone safeguard (option `monotone`, on by default): α is exact for the unconstrained
// quadratic, but the clipping in step 3 can, with the large steps of an ill-conditioned problem,
// land on a worse point than p. Then α is halved (at most max_backtracks times) until the objective
// does not increase; with every halving refused the method stops as "stalled" and keeps p. On
// well-posed scenes (σ of a few pixels) the first α is accepted and the iteration is exactly the
// one above; result.backtracks counts the halvings.
//
// Cost: per iteration one Fᵀ and one F (for F g), plus F p for the next gradient. With
// `incremental_forward` (default) F p_new is derived by linearity instead of applied again:
//   F p_new = F p − α F g + F δ,  δ = p_new − (p − α g) (non-zero only where clipping happened),
// where F δ is an application of F to a sparse image, which the scatter-form exact blur does in time
// proportional to δ's non-zeros. It is used only when the clipped pixels are few (≤ n/4) and the
// step is small (max |α g| ≤ 2, so rounding stays at float level); otherwise F p_new is computed
// directly. result.forward_applications and sparse_applications count both kinds honestly.
#pragma once

#include "prodeb/baselines/result.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/gaussian_taps.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

struct ZhangNayarOptions {
    int iterations = 10;              ///< iterations to run (≥ 0; 0 returns clip(T'))
    double tolerance = 0.0;           ///< stop when ‖Δp‖ ≤ tol·‖p‖ or ‖g‖ ≤ tol·‖g0‖ (0: never early)
    bool incremental_forward = true;  ///< derive F p_new by linearity where that is exact
    bool monotone = true;             ///< halve α when clipping would increase the objective
    int max_backtracks = 10;          ///< halvings per iteration before stopping as stalled (≥ 0)
    const Image* start = nullptr;     ///< p0 (the model's size, finite, in [0, 1]); null: clip(T')
};

/// Throws std::invalid_argument for iterations < 0, a tolerance that is NaN, infinite or < 0, or
/// max_backtracks < 0.
inline void validate(const ZhangNayarOptions& o) {
    if (o.iterations < 0) throw std::invalid_argument("prodeb: zhang_nayar: iterations = " + std::to_string(o.iterations) + " must be >= 0");
    if (!std::isfinite(o.tolerance) || o.tolerance < 0.0)
        throw std::invalid_argument("prodeb: zhang_nayar: tolerance = " + std::to_string(o.tolerance) + " must be finite and >= 0");
    if (o.max_backtracks < 0)
        throw std::invalid_argument("prodeb: zhang_nayar: max_backtracks = " + std::to_string(o.max_backtracks) + " must be >= 0");
}

/// Zhang–Nayar projected steepest descent against the scaled target T' = s·T (finite, ≥ 0, the
/// model's size) with the known forward model (ForwardModel, FastForwardModel, or any type with
/// extent(), apply(p, out), adjoint(u, out) and attenuation()). The objective history holds
/// ‖F p_k − T'‖² for k = 0 … iterations.
template <class Model>
BaselineResult zhang_nayar(const Image& target_scaled, const Model& model, const ZhangNayarOptions& o = {}) {
    validate(o);
    detail::validate_baseline_target(target_scaled, model.extent(), "zhang_nayar");
    const Image& t = target_scaled;
    const std::size_t h = t.height(), w = t.width(), n = t.size();
    BaselineResult res;
    std::size_t clipped = 0;
    Image p;
    if (o.start) {
        const Image& p0 = *o.start;
        if (p0.extent() != t.extent())
            throw std::invalid_argument("prodeb: zhang_nayar: the start is " + to_string(p0.extent()) + ", the target " + to_string(t.extent()));
        check_finite(p0, "zhang_nayar: start");
        for (std::size_t i = 0; i < n; ++i) {
            if (p0[i] < 0.0f || p0[i] > 1.0f)
                throw std::domain_error("prodeb: zhang_nayar: start value " + std::to_string(p0[i]) + " at " + detail::pixel_position(i, w) +
                                        " is outside [0, 1]");
            clipped += p0[i] == 0.0f || p0[i] == 1.0f;
        }
        p = p0;
    } else {
        p = detail::clipped_copy(t, &clipped);
    }
    Image fp;
    model.apply(p, fp);
    ++res.forward_applications;
    double f = detail::squared_distance(fp, t);
    res.objective_history.push_back(f);

    Image r(t.extent()), g, fg, pn(t.extent()), fpn(t.extent()), delta(t.extent()), fdelta;
    std::vector<std::size_t> row_count(h);
    std::vector<float> row_max(h);
    double g0_norm = 0.0;
    res.stop = StopReason::iteration_limit;
    for (int k = 0; k < o.iterations; ++k) {
        detail::for_rows(h, w, [&](std::size_t i) {
            const float *a = fp.row(i), *b = t.row(i);
            float* d = r.row(i);
            for (std::size_t j = 0; j < w; ++j) d[j] = a[j] - b[j];
        });
        model.adjoint(r, g);
        ++res.forward_applications;
        // Hold the pixels at a bound whose gradient points outward.
        const double gg = detail::sum_over_rows(h, w, [&](std::size_t i) {
            const float* pr = p.row(i);
            float* gr = g.row(i);
            std::size_t held = 0;
            for (std::size_t j = 0; j < w; ++j) {
                const bool out = (pr[j] <= 0.0f && gr[j] > 0.0f) || (pr[j] >= 1.0f && gr[j] < 0.0f);
                held += out;
                gr[j] = out ? 0.0f : gr[j];
            }
            row_count[i] = held;
            return detail::lane_sum(w, [&](std::size_t j) { return static_cast<double>(gr[j]) * static_cast<double>(gr[j]); });
        });
        std::size_t held = 0;
        for (std::size_t c : row_count) held += c;
        clipped = held;
        const double g_norm = std::sqrt(gg);
        if (k == 0) g0_norm = g_norm;
        if (gg == 0.0) { res.stop = StopReason::optimal; break; }
        if (o.tolerance > 0.0 && g_norm <= o.tolerance * g0_norm) { res.stop = StopReason::tolerance; break; }
        model.apply(g, fg);
        ++res.forward_applications;
        const double curvature = detail::dot(fg, fg);
        double alpha = gg / curvature;
        if (!(curvature > 0.0) || !std::isfinite(curvature) || !std::isfinite(alpha)) { res.stop = StopReason::stalled; break; }

        bool accepted = false;
        std::size_t newly_clipped = 0;
        double fn = 0.0;
        for (int bt = 0;; ++bt) {
            // pn = clip(p − α g); delta = pn − (p − α g) where clipped.
            detail::for_rows(h, w, [&](std::size_t i) {
                const float *pr = p.row(i), *gr = g.row(i);
                float *pnr = pn.row(i), *dr = delta.row(i);
                std::size_t c = 0;
                float m = 0.0f;
                for (std::size_t j = 0; j < w; ++j) {
                    const float step = static_cast<float>(alpha * static_cast<double>(gr[j]));
                    const float q = static_cast<float>(static_cast<double>(pr[j]) - alpha * static_cast<double>(gr[j]));
                    const float v = detail::clip01(q);
                    pnr[j] = v;
                    dr[j] = v - q;
                    c += v != q;
                    m = std::max(m, std::fabs(step));
                }
                row_count[i] = c;
                row_max[i] = m;
            });
            newly_clipped = 0;
            float max_step = 0.0f;
            for (std::size_t i = 0; i < h; ++i) {
                newly_clipped += row_count[i];
                max_step = std::max(max_step, row_max[i]);
            }
            if (o.incremental_forward && max_step <= 2.0f && newly_clipped * 4 <= n) {
                if (newly_clipped > 0) {
                    model.apply(delta, fdelta);
                    ++res.sparse_applications;
                }
                const bool sparse = newly_clipped > 0;
                // fpn = fp − α fg (+ F δ), and its objective in the same pass.
                fn = detail::sum_over_rows(h, w, [&](std::size_t i) {
                    const float *a = fp.row(i), *b = fg.row(i), *c = sparse ? fdelta.row(i) : nullptr, *tr = t.row(i);
                    float* d = fpn.row(i);
                    for (std::size_t j = 0; j < w; ++j) d[j] = static_cast<float>(static_cast<double>(a[j]) - alpha * static_cast<double>(b[j]));
                    if (sparse)
                        for (std::size_t j = 0; j < w; ++j) d[j] += c[j];
                    return detail::lane_sum(w, [&](std::size_t j) {
                        const double e = static_cast<double>(d[j]) - static_cast<double>(tr[j]);
                        return e * e;
                    });
                });
            } else {
                model.apply(pn, fpn);
                ++res.forward_applications;
                fn = detail::squared_distance(fpn, t);
            }
            if (!o.monotone || fn <= f) { accepted = true; break; }
            if (bt >= o.max_backtracks) break;
            alpha *= 0.5;
            ++res.backtracks;
        }
        if (!accepted) { res.stop = StopReason::stalled; break; }
        const bool test_change = o.tolerance > 0.0;
        const double change2 = test_change ? detail::squared_distance(pn, p) : 0.0;
        const double norm2 = test_change ? detail::dot(p, p) : 0.0;
        std::swap(p, pn);
        std::swap(fp, fpn);
        f = fn;
        res.objective_history.push_back(f);
        res.iterations = k + 1;
        clipped = held + newly_clipped;
        if (test_change && std::sqrt(change2) <= o.tolerance * std::sqrt(norm2)) { res.stop = StopReason::tolerance; break; }
    }
    res.objective = f;
    res.bounds = bound_report(p, t, model.attenuation(), clipped);
    res.projector = std::move(p);
    return res;
}

PRODEB_END_NAMESPACE
