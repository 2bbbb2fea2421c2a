// SPDX-License-Identifier: MIT
// prodeb — the closed-form "edge intensification" baseline (docs/design.md §4):
//
//   P = clip(T'² / (A T') / a, 0, 1),   P = 0 where T' = 0 or A T' = 0,
//
// i.e. each pixel scaled by T'/(A T'): where the blur spreads a bright pixel's light away (A T' < T',
// the bright side of an edge) it is brightened, where it receives light from its neighbours (the
// dark side) it is dimmed, and the division by a undoes the attenuation. One application of A, no
// iterations. Computed in double per pixel; the objective ‖F P − T'‖² costs one application of F.
#pragma once

#include "prodeb/baselines/result.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <cstddef>
#include <utility>

PRODEB_BEGIN_NAMESPACE

/// The edge-intensification pre-compensation against T' (finite, ≥ 0, the model's size). The model
/// must provide blur() (the operator A) and attenuation() (a), as ForwardModel does.
template <class Model>
BaselineResult closed_form(const Image& target_scaled, const Model& model) {
    detail::validate_baseline_target(target_scaled, model.extent(), "closed_form");
    const Image& t = target_scaled;
    const Image& a = model.attenuation();
    BaselineResult res;
    const Image at = model.blur().apply(t);
    ++res.forward_applications;
    Image p(t.extent());
    std::size_t clipped = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        const double ti = t[i], ai = at[i];
        if (!(ti > 0.0) || !(ai > 0.0)) {
            p[i] = 0.0f;
            continue;
        }
        const double v = ti * ti / ai / static_cast<double>(a[i]);
        clipped += v > 1.0;
        p[i] = v > 1.0 ? 1.0f : static_cast<float>(v);
    }
    const Image fp = model.apply(p);
    ++res.forward_applications;
    res.objective = detail::squared_distance(fp, t);
    res.objective_history.push_back(res.objective);
    res.bounds = bound_report(p, t, a, clipped);
    res.projector = std::move(p);
    return res;
}

PRODEB_END_NAMESPACE
