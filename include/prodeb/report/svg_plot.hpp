// SPDX-License-Identifier: MIT
// prodeb — the quality-vs-time plot of an evaluation as a self-contained SVG (`prodeb eval --plot`).
//
// Two panels side by side, SSIM and PSNR against the run time in ms on a log axis (a major tick
// and label at every decade, minor ticks at 2…9), each with a linear quality axis on "nice" steps;
// a legend below. Connected series are polylines with round markers and a label at each point
// (e.g. the iteration count); single points get a marker of their own shape. Points whose time is
// not a positive finite number, or whose value is not finite (an exact result's infinite PSNR),
// are left out of that panel. Hand-written SVG 1.1, no scripts and no external references, so any
// browser shows it.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/eval/results.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// Text safe inside SVG/XML character data and attribute values.
inline std::string xml_escape(const std::string& s) {
    std::string o;
    for (char c : s) switch (c) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            case '\'': o += "&apos;"; break;
            default: o += c;
        }
    return o;
}

namespace detail {

inline std::string svg_num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

/// A "nice" tick step (1, 2 or 5 × 10^k) for about `target` intervals over `range`.
inline double nice_step(double range, int target) {
    const double raw = range / std::max(1, target);
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double f = raw / mag;
    return (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * mag;
}

/// A decade's label: "0.01", "0.1", "1", "10", …, "1e+06".
inline std::string decade_label(int k) {
    char buf[32];
    if (k >= -4 && k <= 5) std::snprintf(buf, sizeof buf, "%.*f", k < 0 ? -k : 0, std::pow(10.0, k));
    else std::snprintf(buf, sizeof buf, "1e%+d", k);
    return buf;
}

struct Panel {
    double x0, y0, w, h;  // plot area in SVG units
    int dec_lo, dec_hi;   // log10 range of the time axis
    double v_lo, v_hi;    // value range
    bool log_x = true;    // false: x linear in [x_lo, x_hi]
    double x_lo = 0, x_hi = 1;
    double px(double ms) const {
        return log_x ? x0 + (std::log10(ms) - dec_lo) / (dec_hi - dec_lo) * w : x0 + (ms - x_lo) / (x_hi - x_lo) * w;
    }
    double py(double v) const { return y0 + h - (v - v_lo) / (v_hi - v_lo) * h; }
};

inline const std::array<const char*, 10>& palette() {
    static const std::array<const char*, 10> c{"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e",
                                                "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
    return c;
}

/// A marker centred at (x, y): 0 circle, 1 square, 2 diamond, 3 triangle, 4 inverted triangle.
inline std::string marker(int shape, double x, double y, const char* colour) {
    const double r = 4.5;
    auto pt = [](double a, double b) { return svg_num(a) + "," + svg_num(b); };
    switch (shape % 5) {
        case 1: return "<rect x=\"" + svg_num(x - r) + "\" y=\"" + svg_num(y - r) + "\" width=\"" + svg_num(2 * r) + "\" height=\"" + svg_num(2 * r) +
                       "\" fill=\"" + colour + "\" stroke=\"black\" stroke-width=\"0.6\"/>";
        case 2: return "<polygon points=\"" + pt(x, y - 1.3 * r) + " " + pt(x + 1.3 * r, y) + " " + pt(x, y + 1.3 * r) + " " + pt(x - 1.3 * r, y) +
                       "\" fill=\"" + colour + "\" stroke=\"black\" stroke-width=\"0.6\"/>";
        case 3: return "<polygon points=\"" + pt(x, y - 1.3 * r) + " " + pt(x + 1.2 * r, y + 0.8 * r) + " " + pt(x - 1.2 * r, y + 0.8 * r) +
                       "\" fill=\"" + colour + "\" stroke=\"black\" stroke-width=\"0.6\"/>";
        case 4: return "<polygon points=\"" + pt(x, y + 1.3 * r) + " " + pt(x + 1.2 * r, y - 0.8 * r) + " " + pt(x - 1.2 * r, y - 0.8 * r) +
                       "\" fill=\"" + colour + "\" stroke=\"black\" stroke-width=\"0.6\"/>";
        default: return "<circle cx=\"" + svg_num(x) + "\" cy=\"" + svg_num(y) + "\" r=\"" + svg_num(r * 0.8) + "\" fill=\"" + colour +
                        "\" stroke=\"black\" stroke-width=\"0.6\"/>";
    }
}

inline bool plottable_time(double ms) { return std::isfinite(ms) && ms > 0.0; }

}  // namespace detail

/// The horizontal axis: the run time in ms on a log scale (the default), or any quantity on a
/// linear one (e.g. training steps: eval::PlotPoint::ms then holds the step).
struct PlotXAxis {
    bool log = true;
    std::string label = "run time per image (ms, log scale)";
};

/// The SVG document for the series (see the file comment). std::invalid_argument when no point has
/// a plottable time and value.
inline std::string render_svg_plot(const std::vector<eval::PlotSeries>& series, const std::string& title = "Quality vs run time", const PlotXAxis& axis = {}) {
    using detail::svg_num;
    auto plottable_x = [&](double x) { return axis.log ? detail::plottable_time(x) : std::isfinite(x); };
    // The shared time axis.
    double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
    for (const eval::PlotSeries& s : series)
        for (const eval::PlotPoint& p : s.points)
            if (plottable_x(p.ms) && (std::isfinite(p.ssim) || std::isfinite(p.psnr))) {
                t_min = std::min(t_min, p.ms);
                t_max = std::max(t_max, p.ms);
            }
    if (!(t_min <= t_max)) throw std::invalid_argument("prodeb: render_svg_plot: no point with a positive run time and a finite quality to plot");
    int dec_lo = 0, dec_hi = 1;
    double x_lo = 0.0, x_hi = 1.0, x_step = 1.0;
    if (axis.log) {
        dec_lo = static_cast<int>(std::floor(std::log10(t_min)));
        dec_hi = static_cast<int>(std::ceil(std::log10(t_max)));
        if (dec_hi <= dec_lo) dec_hi = dec_lo + 1;
    } else {
        x_step = detail::nice_step(std::max(t_max - t_min, 1e-9), 6);
        x_lo = std::floor(t_min / x_step) * x_step;
        x_hi = std::ceil(t_max / x_step) * x_step;
        if (x_hi <= x_lo) x_hi = x_lo + x_step;
    }

    const double W = 1200, panel_w = 470, panel_h = 380, top = 84, left0 = 90, gap = 140;
    const std::size_t legend_cols = 3;
    const std::size_t legend_rows = (series.size() + legend_cols - 1) / legend_cols;
    const double legend_top = top + panel_h + 70;
    const double H = legend_top + 22.0 * static_cast<double>(legend_rows) + 20;

    std::string o;
    o += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    o += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + svg_num(W) + "\" height=\"" + svg_num(H) + "\" viewBox=\"0 0 " + svg_num(W) +
         " " + svg_num(H) + "\" font-family=\"DejaVu Sans, Arial, Helvetica, sans-serif\">\n";
    o += "<title>" + xml_escape(title) + "</title>\n";
    o += "<rect x=\"0\" y=\"0\" width=\"" + svg_num(W) + "\" height=\"" + svg_num(H) + "\" fill=\"white\"/>\n";
    o += "<text x=\"" + svg_num(W / 2) + "\" y=\"28\" text-anchor=\"middle\" font-size=\"18\" font-weight=\"bold\">" + xml_escape(title) + "</text>\n";

    for (int panel = 0; panel < 2; ++panel) {
        const bool is_ssim = panel == 0;
        auto value = [&](const eval::PlotPoint& p) { return is_ssim ? p.ssim : p.psnr; };
        double v_lo = std::numeric_limits<double>::infinity(), v_hi = -v_lo;
        for (const eval::PlotSeries& s : series)
            for (const eval::PlotPoint& p : s.points)
                if (plottable_x(p.ms) && std::isfinite(value(p))) {
                    v_lo = std::min(v_lo, value(p));
                    v_hi = std::max(v_hi, value(p));
                }
        if (!(v_lo <= v_hi)) v_lo = 0.0, v_hi = 1.0;
        if (v_hi - v_lo < 1e-9) {
            const double pad = std::max(std::fabs(v_hi) * 0.01, is_ssim ? 0.001 : 0.1);
            v_lo -= pad;
            v_hi += pad;
        }
        // Headroom of 4% at both ends, so that markers and labels at the extremes stay inside.
        const double headroom = 0.04 * (v_hi - v_lo);
        v_lo -= headroom;
        v_hi += headroom;
        if (is_ssim) v_hi = std::min(v_hi, std::max(1.0, v_hi - headroom));  // no tick above SSIM 1; labels may stand out
        const double step = detail::nice_step(v_hi - v_lo, 6);
        v_lo = std::floor(v_lo / step) * step;
        v_hi = std::ceil(v_hi / step) * step;
        const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
        const detail::Panel P{left0 + panel * (panel_w + gap), top, panel_w, panel_h, dec_lo, dec_hi, v_lo, v_hi, axis.log, x_lo, x_hi};

        o += "<g class=\"panel\" id=\"" + std::string(is_ssim ? "panel-ssim" : "panel-psnr") + "\">\n";
        o += "<text x=\"" + svg_num(P.x0 + P.w / 2) + "\" y=\"" + svg_num(P.y0 - 24) + "\" text-anchor=\"middle\" font-size=\"15\">" +
             std::string(is_ssim ? "SSIM of F(P) vs T'" : "PSNR of F(P) vs T' (dB)") + "</text>\n";
        // Grid and ticks of the horizontal axis.
        const int x_steps = axis.log ? 0 : static_cast<int>(std::lround((x_hi - x_lo) / x_step));
        for (int k = 0; k <= x_steps; ++k) {
            const double xv = x_lo + k * x_step, x = P.px(xv);
            char lab[48];
            std::snprintf(lab, sizeof lab, "%g", xv);
            o += "<line class=\"grid\" x1=\"" + svg_num(x) + "\" y1=\"" + svg_num(P.y0) + "\" x2=\"" + svg_num(x) + "\" y2=\"" + svg_num(P.y0 + P.h) +
                 "\" stroke=\"#dddddd\" stroke-width=\"1\"/>\n";
            o += "<line class=\"tick\" x1=\"" + svg_num(x) + "\" y1=\"" + svg_num(P.y0 + P.h) + "\" x2=\"" + svg_num(x) + "\" y2=\"" + svg_num(P.y0 + P.h + 7) +
                 "\" stroke=\"black\" stroke-width=\"1\"/>\n";
            o += "<text class=\"tick-label\" x=\"" + svg_num(x) + "\" y=\"" + svg_num(P.y0 + P.h + 22) + "\" text-anchor=\"middle\" font-size=\"12\">" + lab +
                 "</text>\n";
        }
        for (int k = dec_lo; axis.log && k <= dec_hi; ++k) {
            const double x = P.px(std::pow(10.0, k));
            o += "<line class=\"grid\" x1=\"" + svg_num(x) + "\" y1=\"" + svg_num(P.y0) + "\" x2=\"" + svg_num(x) + "\" y2=\"" + svg_num(P.y0 + P.h) +
                 "\" stroke=\"#dddddd\" stroke-width=\"1\"/>\n";
            o += "<line class=\"tick\" x1=\"" + svg_num(x) + "\" y1=\"" + svg_num(P.y0 + P.h) + "\" x2=\"" + svg_num(x) + "\" y2=\"" + svg_num(P.y0 + P.h + 7) +
                 "\" stroke=\"black\" stroke-width=\"1\"/>\n";
            o += "<text class=\"tick-label\" x=\"" + svg_num(x) + "\" y=\"" + svg_num(P.y0 + P.h + 22) + "\" text-anchor=\"middle\" font-size=\"12\">" +
                 detail::decade_label(k) + "</text>\n";
            if (k < dec_hi)
                for (int m = 2; m <= 9; ++m) {
                    const double xm = P.px(m * std::pow(10.0, k));
                    o += "<line class=\"minor-tick\" x1=\"" + svg_num(xm) + "\" y1=\"" + svg_num(P.y0 + P.h) + "\" x2=\"" + svg_num(xm) + "\" y2=\"" +
                         svg_num(P.y0 + P.h + 4) + "\" stroke=\"black\" stroke-width=\"0.7\"/>\n";
                }
        }
        // Grid and ticks of the value axis.
        const int n_steps = static_cast<int>(std::lround((v_hi - v_lo) / step));
        for (int i = 0; i <= n_steps; ++i) {
            const double v = v_lo + i * step, y = P.py(v);
            char lab[48];
            std::snprintf(lab, sizeof lab, "%.*f", decimals, v);
            o += "<line class=\"grid\" x1=\"" + svg_num(P.x0) + "\" y1=\"" + svg_num(y) + "\" x2=\"" + svg_num(P.x0 + P.w) + "\" y2=\"" + svg_num(y) +
                 "\" stroke=\"#eeeeee\" stroke-width=\"1\"/>\n";
            o += "<line class=\"tick\" x1=\"" + svg_num(P.x0 - 6) + "\" y1=\"" + svg_num(y) + "\" x2=\"" + svg_num(P.x0) + "\" y2=\"" + svg_num(y) +
                 "\" stroke=\"black\" stroke-width=\"1\"/>\n";
            o += "<text class=\"tick-label\" x=\"" + svg_num(P.x0 - 10) + "\" y=\"" + svg_num(y + 4) + "\" text-anchor=\"end\" font-size=\"12\">" + lab +
                 "</text>\n";
        }
        o += "<rect x=\"" + svg_num(P.x0) + "\" y=\"" + svg_num(P.y0) + "\" width=\"" + svg_num(P.w) + "\" height=\"" + svg_num(P.h) +
             "\" fill=\"none\" stroke=\"black\" stroke-width=\"1.2\"/>\n";
        o += "<text x=\"" + svg_num(P.x0 + P.w / 2) + "\" y=\"" + svg_num(P.y0 + P.h + 44) +
             "\" text-anchor=\"middle\" font-size=\"13\">" + xml_escape(axis.label) + "</text>\n";
        o += "<text x=\"" + svg_num(P.x0 - 62) + "\" y=\"" + svg_num(P.y0 + P.h / 2) + "\" text-anchor=\"middle\" font-size=\"13\" transform=\"rotate(-90 " +
             svg_num(P.x0 - 62) + " " + svg_num(P.y0 + P.h / 2) + ")\">" + std::string(is_ssim ? "SSIM" : "PSNR (dB)") + "</text>\n";
        // The series.
        o += "<g class=\"data\">\n";
        int single = 0;
        for (std::size_t si = 0; si < series.size(); ++si) {
            const eval::PlotSeries& s = series[si];
            const char* colour = detail::palette()[si % detail::palette().size()];
            const int shape = s.connected ? 0 : 1 + (single++ % 4);
            std::vector<std::pair<double, double>> pts;
            std::vector<std::string> labels;
            for (const eval::PlotPoint& p : s.points)
                if (plottable_x(p.ms) && std::isfinite(value(p))) {
                    pts.emplace_back(P.px(p.ms), P.py(value(p)));
                    labels.push_back(p.show_label ? p.label : std::string());
                }
            o += "<g class=\"series\" data-name=\"" + xml_escape(s.name) + "\">\n";
            if (s.connected && pts.size() > 1) {
                o += "<polyline fill=\"none\" stroke=\"" + std::string(colour) + "\" stroke-width=\"2\" points=\"";
                for (std::size_t k = 0; k < pts.size(); ++k) o += (k ? " " : "") + svg_num(pts[k].first) + "," + svg_num(pts[k].second);
                o += "\"/>\n";
            }
            for (std::size_t k = 0; k < pts.size(); ++k) {
                o += detail::marker(shape, pts[k].first, pts[k].second, colour) + "\n";
                if (!labels[k].empty())
                    o += "<text x=\"" + svg_num(pts[k].first + 6) + "\" y=\"" + svg_num(pts[k].second - 7) + "\" font-size=\"10\" fill=\"" + colour + "\">" +
                         xml_escape(labels[k]) + "</text>\n";
            }
            o += "</g>\n";
        }
        o += "</g>\n</g>\n";
    }

    // The legend.
    o += "<g class=\"legend\">\n";
    int single = 0;
    for (std::size_t si = 0; si < series.size(); ++si) {
        const eval::PlotSeries& s = series[si];
        const char* colour = detail::palette()[si % detail::palette().size()];
        const int shape = s.connected ? 0 : 1 + (single++ % 4);
        const double x = left0 + static_cast<double>(si % legend_cols) * 360.0, y = legend_top + 22.0 * static_cast<double>(si / legend_cols);
        if (s.connected)
            o += "<line x1=\"" + svg_num(x) + "\" y1=\"" + svg_num(y) + "\" x2=\"" + svg_num(x + 30) + "\" y2=\"" + svg_num(y) + "\" stroke=\"" + colour +
                 "\" stroke-width=\"2\"/>\n";
        o += detail::marker(shape, x + 15, y, colour) + "\n";
        o += "<text x=\"" + svg_num(x + 40) + "\" y=\"" + svg_num(y + 4) + "\" font-size=\"13\">" + xml_escape(s.name) + "</text>\n";
    }
    o += "</g>\n</svg>\n";
    return o;
}

}  // namespace report
PRODEB_END_NAMESPACE
