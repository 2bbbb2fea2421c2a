// SPDX-License-Identifier: MIT
// prodeb — the classical methods behind one name (docs/design.md §4, §7 `prodeb baseline <method>`):
// none, closed-form, zhang-nayar, upper-limit, wiener.
//
// "none" is the uncompensated projection P = T' (clipped into [0, 1] where T' exceeds it, which the
// bound report counts): the reference every method should beat. Every method returns a
// BaselineResult with ‖F P − T'‖² and the bound report, so the CLI and evaluation treat them alike.
#pragma once

#include "prodeb/baselines/closed_form.hpp"
#include "prodeb/baselines/result.hpp"
#include "prodeb/baselines/upper_limit.hpp"
#include "prodeb/baselines/wiener.hpp"
#include "prodeb/baselines/zhang_nayar.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <array>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

PRODEB_BEGIN_NAMESPACE

enum class Baseline { none, closed_form, zhang_nayar, upper_limit, wiener };

inline constexpr std::array<Baseline, 5> all_baselines = {Baseline::none, Baseline::closed_form, Baseline::zhang_nayar, Baseline::upper_limit,
                                                          Baseline::wiener};

/// The CLI name: "none", "closed-form", "zhang-nayar", "upper-limit", "wiener".
inline const char* baseline_name(Baseline m) {
    switch (m) {
        case Baseline::none: return "none";
        case Baseline::closed_form: return "closed-form";
        case Baseline::zhang_nayar: return "zhang-nayar";
        case Baseline::upper_limit: return "upper-limit";
        case Baseline::wiener: return "wiener";
    }
    return "?";
}

/// "none|closed-form|zhang-nayar|upper-limit|wiener".
inline std::string baseline_names(const char* separator = "|") {
    std::string s;
    for (Baseline m : all_baselines) {
        if (!s.empty()) s += separator;
        s += baseline_name(m);
    }
    return s;
}

/// The method with that CLI name (exact, case-sensitive), or nothing.
inline std::optional<Baseline> find_baseline(std::string_view name) {
    for (Baseline m : all_baselines)
        if (name == baseline_name(m)) return m;
    return std::nullopt;
}

/// Like find_baseline, but throws std::invalid_argument listing the valid names.
inline Baseline parse_baseline(std::string_view name) {
    if (auto m = find_baseline(name)) return *m;
    throw std::invalid_argument("prodeb: unknown baseline method '" + std::string(name) + "' (expected one of " + baseline_names(", ") + ")");
}

/// The uncompensated projection P = clip(T') with its objective (one application of F).
template <class Model>
BaselineResult uncompensated(const Image& target_scaled, const Model& model) {
    detail::validate_baseline_target(target_scaled, model.extent(), "uncompensated");
    BaselineResult res;
    std::size_t clipped = 0;
    res.projector = detail::clipped_copy(target_scaled, &clipped);
    res.objective = least_squares_objective(model, res.projector, target_scaled);
    res.objective_history.push_back(res.objective);
    res.forward_applications = 1;
    res.bounds = bound_report(res.projector, target_scaled, model.attenuation(), clipped);
    return res;
}

/// The options of every method (each method reads its own).
struct BaselineOptions {
    ZhangNayarOptions zhang_nayar;
    UpperLimitOptions upper_limit;
    WienerOptions wiener;
};

/// Wiener pre-conditioning (wiener.hpp) wrapped into a BaselineResult; its clipping happens inside
/// the tiles, so clipped_fraction counts the pixels of P at a bound.
template <class Model>
BaselineResult wiener_baseline(const Image& target_scaled, const Model& model, const WienerOptions& o = {}) {
    detail::validate_baseline_target(target_scaled, model.extent(), "wiener");
    BaselineResult res;
    res.projector = wiener_precondition(target_scaled, model.sigma(), model.attenuation(), o);
    detail::validate_baseline_target(res.projector, model.extent(), "wiener output");
    std::size_t at_bound = 0;
    for (std::size_t i = 0; i < res.projector.size(); ++i) {
        const float v = res.projector[i];
        if (v > 1.0f) throw std::logic_error("prodeb: wiener_precondition returned a value above 1");
        at_bound += v == 0.0f || v == 1.0f;
    }
    res.objective = least_squares_objective(model, res.projector, target_scaled);
    res.objective_history.push_back(res.objective);
    res.forward_applications = 1;
    res.bounds = bound_report(res.projector, target_scaled, model.attenuation(), at_bound);
    return res;
}

/// Runs method m against the scaled target T' with the known forward model.
template <class Model>
BaselineResult run_baseline(Baseline m, const Image& target_scaled, const Model& model, const BaselineOptions& o = {}) {
    switch (m) {
        case Baseline::none: return uncompensated(target_scaled, model);
        case Baseline::closed_form: return closed_form(target_scaled, model);
        case Baseline::zhang_nayar: return zhang_nayar(target_scaled, model, o.zhang_nayar);
        case Baseline::upper_limit: return upper_limit(target_scaled, model, o.upper_limit);
        case Baseline::wiener: return wiener_baseline(target_scaled, model, o.wiener);
    }
    throw std::invalid_argument("prodeb: run_baseline: unknown method");
}

PRODEB_END_NAMESPACE
