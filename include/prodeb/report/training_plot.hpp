// SPDX-License-Identifier: MIT
// prodeb — the validation curve of a training run as an SVG (`prodeb train --plot F.svg`): SSIM and
// PSNR of F(P) against T' on the validation scenes, and those of the uncompensated projection,
// against the training step, from the run's log CSV (every run joined by --resume appends to it).
//
// The log's header names the columns; rows without validation numbers (the steps in between) are
// skipped. The plot is eval's (svg_plot.hpp) with a linear step axis.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/eval/results.hpp"
#include "prodeb/report/svg_plot.hpp"

#include <cstddef>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// The two curves (compensated, uncompensated) of a training log. std::invalid_argument when the
/// header lacks a column the plot needs.
inline std::vector<eval::PlotSeries> training_plot_series(const std::string& log_csv) {
    std::istringstream in(log_csv);
    std::string line;
    if (!std::getline(in, line)) throw std::invalid_argument("prodeb: training log: empty");
    auto split = [](const std::string& l) {
        std::vector<std::string> f;
        std::size_t a = 0;
        for (std::size_t b; (b = l.find(',', a)) != std::string::npos; a = b + 1) f.push_back(l.substr(a, b - a));
        f.push_back(l.substr(a));
        return f;
    };
    const std::vector<std::string> head = split(line);
    auto column = [&](const char* name) {
        for (std::size_t k = 0; k < head.size(); ++k)
            if (head[k] == name) return k;
        throw std::invalid_argument(std::string("prodeb: training log: no column '") + name + "'");
    };
    const std::size_t c_step = column("step"), c_p = column("val_psnr"), c_s = column("val_ssim"), c_pu = column("val_psnr_uncompensated"),
                      c_su = column("val_ssim_uncompensated");
    eval::PlotSeries net{"ProDebNet (validation)", {}, true}, none{"uncompensated", {}, true};
    auto number = [](const std::string& t, double& v) {
        if (t.empty()) return false;
        char* end = nullptr;
        v = std::strtod(t.c_str(), &end);
        return end == t.c_str() + t.size();
    };
    while (std::getline(in, line)) {
        const std::vector<std::string> f = split(line);
        if (f.size() < head.size()) continue;
        double step, p, s, pu, su;
        if (!number(f[c_step], step) || !number(f[c_p], p) || !number(f[c_s], s)) continue;
        eval::PlotPoint a;
        a.ms = step;
        a.psnr = p;
        a.ssim = s;
        a.show_label = false;
        net.points.push_back(a);
        if (number(f[c_pu], pu) && number(f[c_su], su)) {
            eval::PlotPoint b = a;
            b.psnr = pu;
            b.ssim = su;
            none.points.push_back(b);
        }
    }
    return {net, none};
}

/// The SVG of a training log (std::invalid_argument when it has no validation row).
inline std::string render_training_plot(const std::string& log_csv, const std::string& title) {
    return render_svg_plot(training_plot_series(log_csv), title, PlotXAxis{false, "training step"});
}

}  // namespace report
PRODEB_END_NAMESPACE
