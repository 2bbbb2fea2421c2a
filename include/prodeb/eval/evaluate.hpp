// SPDX-License-Identifier: MIT
// prodeb — the comparison harness behind `prodeb eval`: every method on every scene, the
// quality of what lands on the surface and the time it takes to compute P.
//
// Per scene (target T, depth map D, focus h): F from D and h (docs/design.md §3, exact blur), T' = s·T.
//   blur family        options.blur (blur_family.hpp) is the surface's true F, a ⊙ K(A p) with the
//                      family's PSF and scattering: it makes ProDebNet's observation R and scores every
//                      method. The classical methods (and the calibration) are given the Gaussian F of
//                      the same σ-map — what a user of them calibrates. For gauss both are the same F.
//   quality            PSNR and SSIM (docs/design.md §5) of F(P) against T', mean over the scenes;
//   "with noise"       camera noise n ~ N(0, σn²) on every capture: ProDebNet gets R = F(T) + n1
//                      instead of F(T), and every method is scored on F(P) + n2 against T' (n2 the
//                      same for all methods of a scene; n1, n2 seeded from (seed, scene)). The
//                      classical methods are given the true σ-map, so only n2 reaches them.
//   time               wall time of producing P from its inputs (the library call; for the classical
//                      methods it includes their own evaluations of ‖F P − T'‖²), `repeats` runs on
//                      each thread count (prodeb::set_num_threads), median over all runs of all
//                      scenes; a run longer than repeat_budget_ms is not repeated on that scene.
//                      P must be the same on every thread count (the difference is reported).
//   calibration        the σ-map from the 17×17 dot pattern (calibrate_sigma_map with noise σn,
//                      partial fits allowed), once per scene on threads[0]: the time of the fit and
//                      the interpolation (the simulated capture is not counted), median over scenes.
//   plot               optional sweeps on threads[0], one run per scene: Zhang–Nayar after 1…200
//                      iterations and Wiener over K; for every network listed with prodebnet+zn,
//                      Zhang–Nayar after the same counts warm-started from its P ("network +
//                      refinement", its time includes the network's); plus one point per network (connected by width)
//                      and single points for closed form, upper limit and none (from the table).
//                      With upper-limit in the list, a note says after how many iterations each
//                      Zhang–Nayar curve comes within 0.5 dB of the upper limit's PSNR.
// Everything except the times is deterministic for a given seed.
#pragma once

#include "prodeb/calibration/calibrate.hpp"
#include "prodeb/config.hpp"
#include "prodeb/eval/eval_samples.hpp"
#include "prodeb/eval/methods.hpp"
#include "prodeb/eval/results.hpp"
#include "prodeb/eval/scene_list.hpp"
#include "prodeb/eval/statistics.hpp"
#include "prodeb/image.hpp"
#include "prodeb/metrics/psnr.hpp"
#include "prodeb/metrics/ssim.hpp"
#include "prodeb/scene/blur_family.hpp"
#include "prodeb/scene/forward_model.hpp"
#include "prodeb/scene/noise.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

/// What the progress callback is told: a scene starts (step empty), a step of it starts, or the
/// scene is done.
struct ProgressEvent {
    std::size_t scene = 0, scenes = 0;  ///< 0-based index, total
    std::string scene_name;
    std::string step;  ///< method or sweep name; empty at the start of the scene
    bool scene_done = false;
    double scene_seconds = 0.0;  ///< with scene_done: the scene's wall time
};

struct EvalOptions {
    std::vector<std::size_t> threads{1, 2};  ///< thread counts to time (each ≥ 1)
    int repeats = 3;                          ///< timed runs per thread count and scene (≥ 1)
    double repeat_budget_ms = 1000.0;         ///< a first run longer than this is not repeated
    double noise_sigma = 0.01;                ///< σn of the "with noise" columns (≥ 0)
    std::uint64_t seed = 0;
    SceneParams params;                       ///< blur gain, attenuation, target scale s
    BlurModel blur{};                         ///< the surface's true blur (default: the Gaussian F)
    std::string blur_name = "gauss";          ///< its name in the result (EvalResult::blur)
    bool calibration = true;                  ///< time the σ-map calibration per scene
    bool sweeps = false;                      ///< run the plot's sweeps
    std::vector<int> zhang_nayar_sweep{1, 2, 3, 5, 10, 20, 50, 100, 200};
    std::vector<double> wiener_sweep{1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1};
    std::size_t wiener_tile = 64;             ///< tile of the Wiener sweep
    std::function<void(const ProgressEvent&)> progress;
};

/// Throws std::invalid_argument naming the first invalid option.
inline void validate(const EvalOptions& o) {
    if (o.threads.empty()) throw std::invalid_argument("prodeb: evaluation: the thread list is empty");
    for (std::size_t t : o.threads)
        if (t < 1 || t > 1024) throw std::invalid_argument("prodeb: evaluation: thread count " + std::to_string(t) + " must be in [1, 1024]");
    if (o.repeats < 1) throw std::invalid_argument("prodeb: evaluation: repeats = " + std::to_string(o.repeats) + " must be >= 1");
    if (!(o.repeat_budget_ms >= 0.0)) throw std::invalid_argument("prodeb: evaluation: repeat budget must be >= 0");
    if (!std::isfinite(o.noise_sigma) || o.noise_sigma < 0.0)
        throw std::invalid_argument("prodeb: evaluation: noise sigma " + std::to_string(o.noise_sigma) + " must be finite and >= 0");
    validate(o.params);
    validate(o.blur);
    for (int k : o.zhang_nayar_sweep)
        if (k < 0) throw std::invalid_argument("prodeb: evaluation: Zhang-Nayar sweep iterations must be >= 0");
    for (double K : o.wiener_sweep)
        if (!std::isfinite(K) || K < 0.0) throw std::invalid_argument("prodeb: evaluation: Wiener sweep constants must be finite and >= 0");
}

namespace detail {
inline double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// The noise seed of one capture of one scene (capture 1: ProDebNet's observation, 2: the final one).
inline std::uint64_t capture_seed(std::uint64_t seed, std::size_t scene, std::uint64_t capture) {
    return SceneRng::for_item(seed, 2000 + capture, scene).next();
}

inline double max_abs_difference(const Image& a, const Image& b) {
    double m = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i])));
    return m;
}

/// Per-method accumulators over the scenes.
inline PlotPoint summarise(const PointSamples& s, std::string label) {
    PlotPoint p;
    p.ms = median(s.ms);
    p.psnr = mean(s.psnr);
    p.ssim = mean(s.ssim);
    p.label = std::move(label);
    return p;
}

/// Restores the default pool's thread count when the evaluation ends (also on an exception).
struct ThreadCountGuard {
    std::size_t saved = num_threads();
    ~ThreadCountGuard() { set_num_threads(saved); }
};
}  // namespace detail

/// Runs the evaluation (see the file comment). `networks` are the models that MethodKind::network
/// specs index.
namespace detail {
inline bool is_network(const MethodSpec& m) { return m.kind == MethodKind::network || m.kind == MethodKind::network_refined; }

/// The networks whose refinement curves the plot gets: those listed with prodebnet+zn, in order of
/// first use (each costs as much as the Zhang–Nayar sweep, which a plot without refinement should
/// not pay); none without the sweeps.
inline std::vector<std::size_t> swept_networks(const std::vector<MethodSpec>& methods, const EvalOptions& o) {
    std::vector<std::size_t> swept;
    for (const MethodSpec& m : methods)
        if (m.kind == MethodKind::network_refined && std::find(swept.begin(), swept.end(), m.network) == swept.end()) swept.push_back(m.network);
    if (!o.sweeps) swept.clear();
    return swept;
}

inline void check_inputs(const SceneSet& set, const std::vector<MethodSpec>& methods, const EvalOptions& o) {
    validate(o);
    if (set.scenes.empty()) throw std::invalid_argument("prodeb: evaluation: no scenes");
    if (methods.empty()) throw std::invalid_argument("prodeb: evaluation: no methods");
}
}  // namespace detail

/// Measures scenes [first, last) of `set` (see the file comment); progress events name the
/// scenes by their index in the whole set, and every seed derives from that index, so the
/// samples of a range are those the whole evaluation takes of it.
inline EvalSamples measure_scenes(const SceneSet& set, const std::vector<MethodSpec>& methods, const std::vector<NetworkModel>& networks,
                                  const EvalOptions& o, std::size_t first, std::size_t last) {
    detail::check_inputs(set, methods, o);
    if (first > last || last > set.scenes.size())
        throw std::invalid_argument("prodeb: evaluation: scene range [" + std::to_string(first) + ", " + std::to_string(last) + ") of " +
                                    std::to_string(set.scenes.size()) + " scenes");
    const detail::ThreadCountGuard guard;
    const std::size_t n_threads = o.threads.size();
    using detail::is_network;
    const bool any_network = std::any_of(methods.begin(), methods.end(), is_network);
    const std::vector<std::size_t> swept_networks = detail::swept_networks(methods, o);
    const bool any_classical = std::any_of(methods.begin(), methods.end(), [](const MethodSpec& m) { return m.needs_calibration(); });

    EvalSamples out;
    out.methods.resize(methods.size());
    for (auto& s : out.methods) s.ms.assign(n_threads, {});
    out.zhang_nayar.resize(o.sweeps ? o.zhang_nayar_sweep.size() : 0);
    out.wiener.resize(o.sweeps ? o.wiener_sweep.size() : 0);
    out.refined.assign(swept_networks.size(), std::vector<detail::PointSamples>(o.zhang_nayar_sweep.size()));
    std::vector<detail::MethodSamples>& samples = out.methods;
    std::vector<detail::PointSamples>& zn_points = out.zhang_nayar;
    std::vector<detail::PointSamples>& wiener_points = out.wiener;
    std::vector<std::vector<detail::PointSamples>>& refined_points = out.refined;

    auto tell = [&](std::size_t si, const std::string& name, const std::string& step, bool done, double secs) {
        if (!o.progress) return;
        ProgressEvent e;
        e.scene = si;
        e.scenes = set.scenes.size();
        e.scene_name = name;
        e.step = step;
        e.scene_done = done;
        e.scene_seconds = secs;
        o.progress(e);
    };

    for (std::size_t si = first; si < last; ++si) {
        const auto scene_t0 = std::chrono::steady_clock::now();
        const SceneRef& sc = set.scenes[si];
        const std::string scene_name = set.describe(sc);
        tell(si, scene_name, "", false, 0.0);
        const Image& T = set.targets.at(sc.target).image;
        const Image& D = set.depths.at(sc.depth).image;
        set_num_threads(o.threads.front());
        const ForwardModel F = forward_model_from_depth(D, sc.focus, o.params);  // what the classical methods are given
        std::optional<SurfaceScene> surface;                                      // the true F when it is not F
        if (!o.blur.is_gaussian()) surface.emplace(surface_scene(F.sigma(), F.attenuation(), o.blur));
        auto project = [&](const Image& p) { return surface ? surface->apply_model(p) : F.apply(p); };
        const Image Ts = scaled_target(T, o.params.target_scale);
        Image R_clean, R_noisy;
        if (any_network) {
            R_clean = project(T);
            R_noisy = R_clean;
            add_gaussian_noise(R_noisy, o.noise_sigma, detail::capture_seed(o.seed, si, 1));
        }
        Image n2(T.extent());
        add_gaussian_noise(n2, o.noise_sigma, detail::capture_seed(o.seed, si, 2));

        // Scores F(P) (and F(P) + n2) against T'.
        auto score = [&](const Image& p, double& ps, double& ss, double* ps_noisy, double* ss_noisy) {
            Image fp = project(p);
            ps = psnr(fp, Ts);
            ss = ssim(fp, Ts);
            if (ps_noisy) {
                for (std::size_t i = 0; i < fp.size(); ++i) fp[i] += n2[i];
                *ps_noisy = psnr(fp, Ts);
                *ss_noisy = ssim(fp, Ts);
            }
        };

        if (o.calibration && any_classical) {
            tell(si, scene_name, "calibration", false, 0.0);
            CalibrationOptions co;
            co.noise_sigma = o.noise_sigma;
            co.seed = detail::capture_seed(o.seed, si, 3);
            co.allow_partial = true;
            try {
                const CalibrationResult cr = calibrate_sigma_map(F, co);
                out.calibration_ms.push_back(1000.0 * (cr.times.fit + cr.times.interpolate));
            } catch (const std::exception& e) {  // too many unusable dots, or an image too small for the pattern
                ++out.calibration_failures;
                out.notes.push_back("calibration failed on scene " + std::to_string(si + 1) + " (" + scene_name + "): " + e.what());
            }
        }

        for (std::size_t mi = 0; mi < methods.size(); ++mi) {
            const MethodSpec& m = methods[mi];
            tell(si, scene_name, m.name, false, 0.0);
            const MethodInputs in{T, Ts, F, R_clean};
            detail::MethodSamples& s = samples[mi];
            Image p0;
            for (std::size_t ti = 0; ti < n_threads; ++ti) {
                set_num_threads(o.threads[ti]);
                for (int r = 0; r < o.repeats; ++r) {
                    const auto t0 = std::chrono::steady_clock::now();
                    Image p = run_method(m, in, networks);
                    const double ms = detail::ms_since(t0);
                    s.ms[ti].push_back(ms);
                    if (p0.empty()) p0 = std::move(p);
                    else if (r == 0) s.max_thread_difference = std::max(s.max_thread_difference, detail::max_abs_difference(p, p0));
                    if (ms > o.repeat_budget_ms) break;
                }
            }
            set_num_threads(o.threads.front());
            double ps, ss, psn, ssn;
            if (is_network(m)) {
                score(p0, ps, ss, nullptr, nullptr);
                const Image pn = run_method(m, MethodInputs{T, Ts, F, R_noisy}, networks);
                double clean_p, clean_s;  // of P from the noisy observation: not reported
                score(pn, clean_p, clean_s, &psn, &ssn);
            } else {
                score(p0, ps, ss, &psn, &ssn);
            }
            s.psnr.push_back(ps);
            s.ssim.push_back(ss);
            s.psnr_noisy.push_back(psn);
            s.ssim_noisy.push_back(ssn);
        }

        if (o.sweeps) {
            set_num_threads(o.threads.front());
            const MethodInputs in{T, Ts, F, R_clean};
            auto sweep_point = [&](const MethodSpec& m, detail::PointSamples& ps) {
                const auto t0 = std::chrono::steady_clock::now();
                const Image p = run_method(m, in, networks);
                ps.ms.push_back(detail::ms_since(t0));
                double q, s;
                score(p, q, s, nullptr, nullptr);
                ps.psnr.push_back(q);
                ps.ssim.push_back(s);
            };
            tell(si, scene_name, "zhang-nayar sweep", false, 0.0);
            for (std::size_t k = 0; k < o.zhang_nayar_sweep.size(); ++k) sweep_point(zhang_nayar_spec(o.zhang_nayar_sweep[k]), zn_points[k]);
            tell(si, scene_name, "wiener sweep", false, 0.0);
            for (std::size_t k = 0; k < o.wiener_sweep.size(); ++k) sweep_point(wiener_spec(o.wiener_sweep[k], o.wiener_tile), wiener_points[k]);
            for (std::size_t n = 0; n < swept_networks.size(); ++n) {
                tell(si, scene_name, "refinement sweep of " + networks.at(swept_networks[n]).name, false, 0.0);
                for (std::size_t k = 0; k < o.zhang_nayar_sweep.size(); ++k)
                    sweep_point(refined_network_spec(networks, swept_networks[n], o.zhang_nayar_sweep[k]), refined_points[n][k]);
            }
        }
        tell(si, scene_name, "", true, detail::ms_since(scene_t0) / 1000.0);
    }
    return out;
}

/// The table's and the plot's numbers from the samples of every scene of `set`, joined in scene
/// order (measure_scenes, EvalSamples::append).
inline EvalResult summarise_evaluation(const SceneSet& set, const std::vector<MethodSpec>& methods, const std::vector<NetworkModel>& networks,
                                       const EvalOptions& o, const EvalSamples& all) {
    detail::check_inputs(set, methods, o);
    const std::size_t n_threads = o.threads.size();
    const std::vector<std::size_t> swept_networks = detail::swept_networks(methods, o);
    if (all.methods.size() != methods.size()) throw std::invalid_argument("prodeb: evaluation: samples of another method list");
    for (const auto& m : all.methods)
        if (m.psnr.size() != set.scenes.size()) throw std::invalid_argument("prodeb: evaluation: samples of another scene set");
    const std::vector<detail::MethodSamples>& samples = all.methods;
    const std::vector<detail::PointSamples>& zn_points = all.zhang_nayar;
    const std::vector<detail::PointSamples>& wiener_points = all.wiener;
    const std::vector<std::vector<detail::PointSamples>>& refined_points = all.refined;
    EvalResult res;
    res.scenes = set.scenes.size();
    res.height = set.targets.front().image.height();
    res.width = set.targets.front().image.width();
    res.threads = o.threads;
    res.noise_sigma = o.noise_sigma;
    res.target_scale = o.params.target_scale;
    res.plot_threads = o.threads.front();
    res.blur = o.blur_name;
    res.calibration_failures = all.calibration_failures;
    res.notes = all.notes;

    for (std::size_t mi = 0; mi < methods.size(); ++mi) {
        const detail::MethodSamples& s = samples[mi];
        MethodSummary ms;
        ms.name = methods[mi].name;
        ms.needs_calibration = methods[mi].needs_calibration();
        ms.scenes = s.psnr.size();
        // PSNR is infinite for an exact result; the mean then is too, which the writers show as "inf".
        auto mean_or_inf = [](const std::vector<double>& v) {
            for (double x : v)
                if (std::isinf(x)) return x;
            return mean(v);
        };
        ms.psnr = mean_or_inf(s.psnr);
        ms.ssim = mean(s.ssim);
        ms.psnr_noisy = mean_or_inf(s.psnr_noisy);
        ms.ssim_noisy = mean(s.ssim_noisy);
        for (std::size_t ti = 0; ti < n_threads; ++ti) ms.ms.push_back(median(s.ms[ti]));
        ms.max_thread_difference = s.max_thread_difference;
        if (ms.max_thread_difference > 0.0) {
            char buf[160];
            std::snprintf(buf, sizeof buf, "%s: P differs between thread counts by up to %.3g", ms.name.c_str(), ms.max_thread_difference);
            res.notes.push_back(buf);
        }
        res.methods.push_back(std::move(ms));
    }
    if (!all.calibration_ms.empty()) res.calibration_ms = median(all.calibration_ms);

    // The plot: sweeps, networks by width, single points.
    if (o.sweeps) {
        PlotSeries zn{"Zhang-Nayar (1-" + std::to_string(o.zhang_nayar_sweep.empty() ? 0 : o.zhang_nayar_sweep.back()) + " it)", {}, true};
        for (std::size_t k = 0; k < zn_points.size(); ++k) zn.points.push_back(detail::summarise(zn_points[k], std::to_string(o.zhang_nayar_sweep[k])));
        PlotSeries wi{"Wiener (K sweep)", {}, true};
        // The plot labels only the ends: K does not change the cost, so the points sit close together.
        for (std::size_t k = 0; k < wiener_points.size(); ++k) {
            wi.points.push_back(detail::summarise(wiener_points[k], "K=" + detail::number_text(o.wiener_sweep[k])));
            wi.points.back().show_label = k == 0 || k + 1 == wiener_points.size();
        }
        // Iterations to come within 0.5 dB of the upper limit's PSNR, cold and warm-started.
        const auto ul = std::find_if(methods.begin(), methods.end(), [](const MethodSpec& m) { return m.kind == MethodKind::upper_limit; });
        auto reach = [&](const PlotSeries& curve, const std::string& what) {
            if (ul == methods.end() || curve.points.empty()) return;
            const double goal = res.methods[static_cast<std::size_t>(ul - methods.begin())].psnr - 0.5;
            std::string when = "not within the sweep (at most " + std::to_string(o.zhang_nayar_sweep.back()) + ")";
            for (std::size_t k = 0; k < curve.points.size(); ++k)
                if (curve.points[k].psnr >= goal) {
                    when = std::to_string(o.zhang_nayar_sweep[k]);
                    break;
                }
            res.notes.push_back("Zhang-Nayar " + what + " comes within 0.5 dB of the upper limit's PSNR (" + detail::number_text(goal + 0.5) +
                                " dB) after " + when + " iterations");
        };
        reach(zn, "from T' (cold start)");
        if (!zn.points.empty()) res.series.push_back(std::move(zn));
        if (!wi.points.empty()) res.series.push_back(std::move(wi));
        for (std::size_t n = 0; n < swept_networks.size() && !o.zhang_nayar_sweep.empty(); ++n) {
            const std::size_t width = networks[swept_networks[n]].width;
            PlotSeries rs{"ProDebNet C=" + std::to_string(width) + " + Zhang-Nayar (" + std::to_string(o.zhang_nayar_sweep.front()) + "-" +
                              std::to_string(o.zhang_nayar_sweep.back()) + " it)",
                          {},
                          true};
            for (std::size_t k = 0; k < refined_points[n].size(); ++k)
                rs.points.push_back(detail::summarise(refined_points[n][k], std::to_string(o.zhang_nayar_sweep[k])));
            reach(rs, "warm-started from " + networks[swept_networks[n]].name);
            res.series.push_back(std::move(rs));
        }
    }
    std::vector<std::size_t> nets;
    for (std::size_t mi = 0; mi < methods.size(); ++mi)
        if (methods[mi].kind == MethodKind::network) nets.push_back(mi);
    std::stable_sort(nets.begin(), nets.end(), [&](std::size_t a, std::size_t b) { return methods[a].network_width < methods[b].network_width; });
    // One connected series per NetworkModel::series (in the order the networks are listed), its
    // points by width.
    std::vector<std::string> series_names;
    for (std::size_t mi = 0; mi < methods.size(); ++mi)
        if (methods[mi].kind == MethodKind::network) {
            const std::string& name = networks.at(methods[mi].network).series;
            if (std::find(series_names.begin(), series_names.end(), name) == series_names.end()) series_names.push_back(name);
        }
    for (const std::string& name : series_names) {
        PlotSeries ns{name, {}, true};
        for (std::size_t mi : nets) {
            if (networks.at(methods[mi].network).series != name) continue;
            const MethodSummary& s = res.methods[mi];
            ns.points.push_back({s.ms.front(), s.psnr, s.ssim, "C=" + std::to_string(methods[mi].network_width)});
        }
        res.series.push_back(std::move(ns));
    }
    for (std::size_t mi = 0; mi < methods.size(); ++mi) {
        const MethodKind k = methods[mi].kind;
        if (k == MethodKind::none || k == MethodKind::closed_form || k == MethodKind::upper_limit) {
            const MethodSummary& s = res.methods[mi];
            res.series.push_back({s.name, {{s.ms.front(), s.psnr, s.ssim, ""}}, false});
        }
    }
    return res;
}

/// Every method on every scene of `set` (the file comment).
inline EvalResult evaluate(const SceneSet& set, const std::vector<MethodSpec>& methods, const std::vector<NetworkModel>& networks,
                           const EvalOptions& o) {
    detail::check_inputs(set, methods, o);
    return summarise_evaluation(set, methods, networks, o, measure_scenes(set, methods, networks, o, 0, set.scenes.size()));
}

}  // namespace eval
PRODEB_END_NAMESPACE
