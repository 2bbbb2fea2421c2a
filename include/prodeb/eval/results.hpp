// SPDX-License-Identifier: MIT
// prodeb — what an evaluation produces: one summary per method (the table), and the series of the
// quality-vs-time plot. Made by the harness (evaluate.hpp); the report writers (prodeb/report/:
// tables, CSV, the plot) take it, or hand-made results.
#pragma once

#include "prodeb/config.hpp"

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

inline constexpr double not_available = std::numeric_limits<double>::quiet_NaN();

/// One row of the table: a method's means over the scenes and its run times.
struct MethodSummary {
    std::string name;
    bool needs_calibration = false;  ///< a classical method (needs the σ-map): the calibration column applies
    std::size_t scenes = 0;
    double psnr = not_available, ssim = not_available;              ///< mean of metric(F(P), T')
    double psnr_noisy = not_available, ssim_noisy = not_available;  ///< the same with camera noise (see EvalResult)
    std::vector<double> ms;  ///< median ms per image of producing P, one per EvalResult::threads entry
    double max_thread_difference = 0.0;  ///< max |P(threads[k]) − P(threads[0])| over scenes and pixels
};

/// A point of the plot: run time (ms, log axis) against the two qualities.
struct PlotPoint {
    double ms = not_available;
    double psnr = not_available, ssim = not_available;
    std::string label;     ///< the point's parameter (e.g. the iteration count), may be empty; always in the CSV
    bool show_label = true;  ///< whether the plot writes the label next to the point
};

/// A plot series: a curve (connected) or a single marker.
struct PlotSeries {
    std::string name;
    std::vector<PlotPoint> points;
    bool connected = true;
};

struct EvalResult {
    std::size_t scenes = 0;
    std::size_t height = 0, width = 0;  ///< the scenes' image size
    std::vector<std::size_t> threads;  ///< the thread counts of MethodSummary::ms
    double noise_sigma = 0.0;          ///< σn of the "with noise" columns
    double target_scale = 0.0;         ///< s in T' = s·T
    std::string blur = "gauss";        ///< the surface's blur family (EvalOptions::blur_name)
    std::vector<MethodSummary> methods;
    double calibration_ms = not_available;  ///< median over scenes of the σ-map calibration time (fit + interpolation)
    std::size_t calibration_failures = 0;   ///< scenes whose calibration failed (not in the median)
    std::size_t plot_threads = 0;           ///< the thread count of the plot's times
    std::vector<PlotSeries> series;         ///< the plot
    std::vector<std::string> notes;         ///< warnings worth showing with the table
};

}  // namespace eval
PRODEB_END_NAMESPACE
