// SPDX-License-Identifier: MIT
// prodeb — the methods an evaluation compares (docs/design.md §4; `prodeb eval --methods LIST`) and how
// one of them produces P for one scene.
//
// Names in a method list (comma-separated):
//   none                 uncompensated: P = T' (clipped into [0, 1] if T' exceeds it)
//   closed-form          edge intensification P = clip(T'² / (A T') / a)
//   zhang-nayar[:N]      projected steepest descent, N iterations (default 10)
//   upper-limit[:N]      FISTA to convergence, at most N iterations (default MethodDefaults: 300,
//                        relative-change tolerance 1e-6: within ~0.2 dB of the 2000-iteration solution
//                        on 256×256 scenes, at a seventh of its time)
//   wiener[:K]           tiled Wiener pre-conditioning with constant K (default 0.01, tile 64)
//   prodebnet            every ProDebNet model the caller supplies (one row per model); with none
//                        available the entry is skipped with a note, not an error
//   prodebnet+zn[:N]     network + refinement: each model's P, then N Zhang–Nayar
//                        iterations warm-started from it (default 10); it needs the σ-map
// Every classical method uses the scene's true σ-map and attenuation (their calibration cost is
// reported separately); ProDebNet sees only T and the observation R = F(T) (+ noise).
#pragma once

#include "prodeb/baselines/method.hpp"
#include "prodeb/config.hpp"
#include "prodeb/decimal.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/forward_model.hpp"

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <functional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

enum class MethodKind { none, closed_form, zhang_nayar, upper_limit, wiener, network, network_refined };

/// A ProDebNet model loaded by the caller: run(T, R) → P.
struct NetworkModel {
    std::string name;       ///< row label, e.g. "prodebnet-C32"
    std::size_t width = 0;  ///< base width C (orders the points of its plot series)
    std::string series = "ProDebNet";  ///< the plot series its point joins (e.g. one per precision)
    std::function<Image(const Image& target, const Image& observed)> run;
};

/// Defaults for the methods' parameters when the list does not give them.
struct MethodDefaults {
    int zhang_nayar_iterations = 10;
    int upper_limit_iterations = 300;
    double upper_limit_tolerance = 1e-6;
    WienerOptions wiener;  ///< tile 64, K 0.01
};

struct MethodSpec {
    MethodKind kind = MethodKind::none;
    std::string name;              ///< row label
    int iterations = 0;            ///< zhang-nayar, network_refined: iterations; upper-limit: the cap
    double tolerance = 0.0;        ///< upper-limit
    WienerOptions wiener;          ///< wiener
    std::size_t network = 0;       ///< network, network_refined: index into the NetworkModel list
    std::size_t network_width = 0; ///< network, network_refined: C

    /// Whether the method needs the σ-map (and so the calibration step) to run.
    bool needs_calibration() const { return kind != MethodKind::none && kind != MethodKind::network; }
};

inline constexpr const char* default_method_list = "none,closed-form,zhang-nayar,wiener,upper-limit,prodebnet";
inline constexpr const char* method_list_help =
    "none, closed-form, zhang-nayar[:ITERS], upper-limit[:ITERS], wiener[:K], prodebnet, prodebnet+zn[:ITERS]";

namespace detail {
inline std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

inline int parse_iterations(const std::string& item, const std::string& arg) {
    char* end = nullptr;
    const long v = std::strtol(arg.c_str(), &end, 10);
    if (arg.empty() || end != arg.c_str() + arg.size() || v < 0 || v > 100000000)
        throw std::invalid_argument("prodeb: method '" + item + "': '" + arg + "' is not an iteration count in [0, 100000000]");
    return static_cast<int>(v);
}
}  // namespace detail

/// Zhang–Nayar with n iterations.
inline MethodSpec zhang_nayar_spec(int n) {
    MethodSpec m;
    m.kind = MethodKind::zhang_nayar;
    m.iterations = n;
    m.name = "zhang-nayar (" + std::to_string(n) + " it)";
    return m;
}

/// Network `index` of `networks`, then n Zhang–Nayar iterations warm-started from its P.
inline MethodSpec refined_network_spec(const std::vector<NetworkModel>& networks, std::size_t index, int n) {
    MethodSpec m;
    m.kind = MethodKind::network_refined;
    m.iterations = n;
    m.network = index;
    m.network_width = networks.at(index).width;
    m.name = networks[index].name + " + zhang-nayar (" + std::to_string(n) + " it)";
    return m;
}

/// Wiener with constant K and the given tile.
inline MethodSpec wiener_spec(double K, std::size_t tile) {
    MethodSpec m;
    m.kind = MethodKind::wiener;
    m.wiener.K = K;
    m.wiener.tile = tile;
    m.name = "wiener (K=" + detail::number_text(K) + ")";
    return m;
}

/// Parses a comma-separated method list (see the file comment). `prodebnet` expands to one spec per
/// network; when `networks` is empty it is dropped and a note is appended to *notes. Throws
/// std::invalid_argument for an empty list, an unknown name, a bad parameter or a repeated entry,
/// and when nothing is left to run.
inline std::vector<MethodSpec> parse_method_list(std::string_view text, const std::vector<NetworkModel>& networks, const MethodDefaults& d = {},
                                                 std::vector<std::string>* notes = nullptr) {
    std::vector<MethodSpec> out;
    std::set<std::string> seen;
    std::size_t start = 0;
    if (text.empty()) throw std::invalid_argument("prodeb: the method list is empty (expected some of " + std::string(method_list_help) + ")");
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        const std::string item(text.substr(start, comma - start));
        start = comma + 1;
        if (item.empty()) throw std::invalid_argument("prodeb: the method list '" + std::string(text) + "' has an empty entry");
        if (!seen.insert(item).second) throw std::invalid_argument("prodeb: method '" + item + "' is listed twice");
        const std::size_t colon = item.find(':');
        const std::string base = item.substr(0, colon);
        const bool has_arg = colon != std::string::npos;
        const std::string arg = has_arg ? item.substr(colon + 1) : std::string();
        auto no_arg = [&] {
            if (has_arg) throw std::invalid_argument("prodeb: method '" + base + "' takes no parameter (got '" + item + "')");
        };
        MethodSpec m;
        if (base == "none") {
            no_arg();
            m.kind = MethodKind::none;
            m.name = "none (uncompensated)";
        } else if (base == "closed-form") {
            no_arg();
            m.kind = MethodKind::closed_form;
            m.name = "closed-form";
        } else if (base == "zhang-nayar") {
            m = zhang_nayar_spec(has_arg ? detail::parse_iterations(item, arg) : d.zhang_nayar_iterations);
        } else if (base == "upper-limit") {
            m.kind = MethodKind::upper_limit;
            m.iterations = has_arg ? detail::parse_iterations(item, arg) : d.upper_limit_iterations;
            m.tolerance = d.upper_limit_tolerance;
            m.name = "upper-limit (<=" + std::to_string(m.iterations) + " it)";
        } else if (base == "wiener") {
            double K = d.wiener.K;
            if (has_arg) {
                K = parse_decimal(arg).value_or(-1.0);
                if (K < 0.0)
                    throw std::invalid_argument("prodeb: method '" + item + "': '" + arg + "' is not a Wiener constant K >= 0");
            }
            m = wiener_spec(K, d.wiener.tile);
            m.wiener.unit_dc_gain = d.wiener.unit_dc_gain;
        } else if (base == "prodebnet") {
            no_arg();
            if (networks.empty()) {
                if (notes) notes->push_back("no ProDebNet model is available (no built-in default model and no --models): skipping prodebnet");
                continue;
            }
            for (std::size_t i = 0; i < networks.size(); ++i) {
                MethodSpec n;
                n.kind = MethodKind::network;
                n.name = networks[i].name;
                n.network = i;
                n.network_width = networks[i].width;
                out.push_back(std::move(n));
            }
            continue;
        } else if (base == "prodebnet+zn") {
            const int n = has_arg ? detail::parse_iterations(item, arg) : d.zhang_nayar_iterations;
            if (networks.empty()) {
                if (notes) notes->push_back("no ProDebNet model is available (no built-in default model and no --models): skipping prodebnet+zn");
                continue;
            }
            for (std::size_t i = 0; i < networks.size(); ++i) out.push_back(refined_network_spec(networks, i, n));
            continue;
        } else {
            throw std::invalid_argument("prodeb: unknown method '" + item + "' (expected some of " + std::string(method_list_help) + ")");
        }
        out.push_back(std::move(m));
    }
    if (out.empty()) throw std::invalid_argument("prodeb: no method left to evaluate in '" + std::string(text) + "'");
    return out;
}

/// What a method may use for one scene.
struct MethodInputs {
    const Image& target;         ///< T
    const Image& target_scaled;  ///< T' = s·T
    const ForwardModel& model;   ///< F (the true σ-map and a)
    const Image& observed;       ///< R = F(T) (+ noise): ProDebNet's second input
};

/// P for one scene. Throws std::runtime_error when a method returns P of the wrong size, or with
/// a value that is not finite or outside [0, 1] (never clamped here).
inline Image run_method(const MethodSpec& m, const MethodInputs& in, const std::vector<NetworkModel>& networks) {
    Image p;
    switch (m.kind) {
        case MethodKind::none: {
            std::size_t clipped = 0;
            p = prodeb::detail::clipped_copy(in.target_scaled, &clipped);
            break;
        }
        case MethodKind::closed_form: p = closed_form(in.target_scaled, in.model).projector; break;
        case MethodKind::zhang_nayar: {
            ZhangNayarOptions o;
            o.iterations = m.iterations;
            p = zhang_nayar(in.target_scaled, in.model, o).projector;
            break;
        }
        case MethodKind::upper_limit: {
            UpperLimitOptions o;
            o.max_iterations = m.iterations;
            o.tolerance = m.tolerance;
            p = upper_limit(in.target_scaled, in.model, o).projector;
            break;
        }
        case MethodKind::wiener: p = wiener_precondition(in.target_scaled, in.model.sigma(), in.model.attenuation(), m.wiener); break;
        case MethodKind::network:
        case MethodKind::network_refined: {
            if (m.network >= networks.size() || !networks[m.network].run)
                throw std::invalid_argument("prodeb: method '" + m.name + "': no such network model");
            p = networks[m.network].run(in.target, in.observed);
            if (m.kind == MethodKind::network) break;
            for (std::size_t i = 0; i < p.size(); ++i)  // the network's own contract, checked before it seeds the solver
                if (!(p[i] >= 0.0f && p[i] <= 1.0f))
                    throw std::runtime_error("prodeb: method '" + m.name + "': the network returned P = " + std::to_string(p[i]) + " at " +
                                             prodeb::detail::pixel_position(i, p.width()) + ", outside [0, 1]");
            ZhangNayarOptions o;
            o.iterations = m.iterations;
            o.start = &p;
            p = zhang_nayar(in.target_scaled, in.model, o).projector;
            break;
        }
    }
    if (p.extent() != in.target.extent())
        throw std::runtime_error("prodeb: method '" + m.name + "' returned P of size " + to_string(p.extent()) + " for a " + to_string(in.target.extent()) +
                                 " target");
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!(p[i] >= 0.0f && p[i] <= 1.0f))
            throw std::runtime_error("prodeb: method '" + m.name + "' returned P = " + std::to_string(p[i]) + " at " +
                                     prodeb::detail::pixel_position(i, p.width()) + ", outside [0, 1]");
    return p;
}

}  // namespace eval
PRODEB_END_NAMESPACE
