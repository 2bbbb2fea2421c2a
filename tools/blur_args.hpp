// SPDX-License-Identifier: MIT
// prodeb CLI — the blur family of the surface, shared by `project`, `eval` and `train`:
//
//     --blur F                 gauss (default), pillbox, anisotropic, subsurface or mixture
//                              (prodeb/scene/blur_family.hpp); eval and train take a list F1,F2,...,
//                              train also 'random' (every family, drawn per sample)
//     --blur-aspect Q          anisotropic: sigma across / along the major axis, in (0, 1] (default 0.5)
//     --blur-angle DEG         anisotropic: direction of the major axis, degrees (default 30)
//     --pillbox-share M        mixture: the pillbox's share, in [0, 1] (default 0.5)
//     --subsurface-fraction F  subsurface, mixture: share of the light that scatters, in [0, 1]
//                              (defaults 0.3 and 0.15)
//
// A parameter option is a usage error unless a chosen family uses it (it would be ignored), and
// train draws the parameters itself (SceneSampler), so it takes only --blur. The options, their
// ranges and their help lines are this table, once.
#pragma once

#include "command.hpp"

#include <prodeb/scene/blur_family.hpp>

#include <cstdio>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace prodeb_cli {

namespace blur_args_detail {
struct Parameter {
    const char* name;
    const char* help;
    double lo, hi;
    bool lo_open;
    std::vector<prodeb::BlurFamily> used_by;
    void (*set)(prodeb::BlurModel&, double);
};
inline const std::vector<Parameter>& parameters() {
    using prodeb::BlurFamily;
    static const std::vector<Parameter> p = {
        {"blur-aspect", "anisotropic: sigma across / along the major axis, in (0, 1] (default 0.5)", 0.0, 1.0, true, {BlurFamily::anisotropic},
         [](prodeb::BlurModel& m, double v) { m.shape.aspect = v; }},
        {"blur-angle", "anisotropic: direction of the major axis in degrees from +x towards +y (default 30)", -1e6, 1e6, false,
         {BlurFamily::anisotropic}, [](prodeb::BlurModel& m, double v) { m.shape.angle_degrees = v; }},
        {"pillbox-share", "mixture: the pillbox's share of the defocus PSF, in [0, 1] (default 0.5)", 0.0, 1.0, false, {BlurFamily::mixture},
         [](prodeb::BlurModel& m, double v) { m.shape.pillbox_share = v; }},
        {"subsurface-fraction", "subsurface, mixture: share of the light that scatters, in [0, 1] (defaults 0.3, 0.15)", 0.0, 1.0, false,
         {BlurFamily::subsurface, BlurFamily::mixture}, [](prodeb::BlurModel& m, double v) { m.subsurface.fraction = v; }},
    };
    return p;
}
inline std::string family_names() {
    std::string s;
    for (prodeb::BlurFamily f : prodeb::blur_families) {
        if (!s.empty()) s += '|';
        s += prodeb::to_string(f);
    }
    return s;
}
}  // namespace blur_args_detail

/// How a command may use --blur.
enum class BlurUse { one, list, training };

/// The command's valued options plus --blur (and, except for training, its parameters).
inline std::set<std::string> with_blur_options(std::set<std::string> own, BlurUse use) {
    own.insert("blur");
    if (use != BlurUse::training)
        for (const auto& p : blur_args_detail::parameters()) own.insert(p.name);
    return own;
}

/// The chosen families and the parameters given for them.
struct BlurChoice {
    std::vector<prodeb::BlurFamily> families{prodeb::BlurFamily::gauss};
    std::vector<std::pair<const blur_args_detail::Parameter*, double>> overrides;

    /// A family's model: its defaults (blur_family.hpp) with the options that apply to it.
    prodeb::BlurModel model(prodeb::BlurFamily f) const {
        prodeb::BlurModel m = prodeb::blur_model(f);
        for (const auto& [p, v] : overrides)
            for (prodeb::BlurFamily u : p->used_by)
                if (u == f) p->set(m, v);
        return m;
    }
};

/// Checks --blur and its parameters; UsageError naming the problem, no file read.
inline BlurChoice parse_blur_choice(const Args& args, BlurUse use) {
    BlurChoice c;
    if (const std::optional<std::string> text = args.get("blur")) {
        c.families.clear();
        if (use == BlurUse::training && *text == "random") {
            c.families.assign(prodeb::blur_families.begin(), prodeb::blur_families.end());
        } else {
            for (const std::string& name : split_list(*text, "blur")) {
                try {
                    const prodeb::BlurFamily f = prodeb::parse_blur_family(name);
                    for (prodeb::BlurFamily g : c.families)
                        if (g == f) throw UsageError("option --blur: '" + name + "' is listed twice");
                    c.families.push_back(f);
                } catch (const std::invalid_argument& e) {
                    throw UsageError("option --blur: " + bare(e));
                }
            }
            if (use == BlurUse::one && c.families.size() > 1) throw UsageError("option --blur: this command takes one family, not a list");
        }
    }
    if (use == BlurUse::training) return c;
    for (const auto& p : blur_args_detail::parameters()) {
        if (!args.has(p.name)) continue;
        bool used = false;
        for (prodeb::BlurFamily f : c.families)
            for (prodeb::BlurFamily u : p.used_by) used = used || f == u;
        if (!used) throw UsageError(std::string("option --") + p.name + " goes with --blur " + std::string(prodeb::to_string(p.used_by.front())) +
                                    (p.used_by.size() > 1 ? " (or " + std::string(prodeb::to_string(p.used_by.back())) + ")" : ""));
        const double v = args.number(p.name, 0.0, p.lo, p.hi);
        if (p.lo_open && !(v > p.lo)) throw UsageError(std::string("option --") + p.name + ": '" + *args.get(p.name) + "' must be > 0");
        c.overrides.emplace_back(&p, v);
    }
    return c;
}

/// Help lines for --blur and its parameters (`column`: where the text starts).
inline std::string blur_options_help(std::size_t column, BlurUse use) {
    std::string what = "the surface's blur family: " + blur_args_detail::family_names() + " (default gauss";
    if (use == BlurUse::list) what += "; a comma-separated list: one table each";
    if (use == BlurUse::training) what += "; a list, or random = all, drawn per sample with random parameters";
    what += ")";
    std::string s = option_line("--blur F", what, column);
    if (use != BlurUse::training)
        for (const auto& p : blur_args_detail::parameters()) s += option_line(std::string("--") + p.name + " V", p.help, column);
    return s;
}

}  // namespace prodeb_cli
