// SPDX-License-Identifier: MIT
// prodeb — the evaluation as a markdown table (what `prodeb eval` and `prodeb demo` print).
//
// markdown_table: any table, columns padded to a common width so the text also reads well
// unrendered; numeric columns right-aligned ("---:"). format_eval_table: the evaluation with a
// few lines above the table that define every column (what is measured against what, what "with
// noise" means, which threads).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/eval/results.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// A markdown table; right_align[i] right-aligns column i (missing entries: left). A '|' inside a
/// cell is escaped. std::invalid_argument when a row has a different number of cells than the header.
inline std::string markdown_table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                                  const std::vector<bool>& right_align = {}) {
    if (header.empty()) throw std::invalid_argument("prodeb: markdown_table: no columns");
    auto escape = [](const std::string& s) {
        std::string o;
        for (char c : s) {
            if (c == '|') o += '\\';
            o += (c == '\n' || c == '\r') ? ' ' : c;
        }
        return o;
    };
    const std::size_t n = header.size();
    std::vector<std::vector<std::string>> cells{header};
    for (const auto& r : rows) {
        if (r.size() != n)
            throw std::invalid_argument("prodeb: markdown_table: a row has " + std::to_string(r.size()) + " cells, the header " + std::to_string(n));
        cells.push_back(r);
    }
    std::vector<std::size_t> w(n, 3);
    for (auto& r : cells)
        for (std::size_t i = 0; i < n; ++i) {
            r[i] = escape(r[i]);
            w[i] = std::max(w[i], r[i].size());
        }
    auto right = [&](std::size_t i) { return i < right_align.size() && right_align[i]; };
    auto row_text = [&](const std::vector<std::string>& r) {
        // Appended piece by piece (GCC 12 warns falsely about `"x" + std::string&&`).
        std::string s = "|";
        for (std::size_t i = 0; i < n; ++i) {
            const std::string pad(w[i] - r[i].size(), ' ');
            s += ' ';
            if (right(i)) s.append(pad).append(r[i]);
            else s.append(r[i]).append(pad);
            s += " |";
        }
        s += '\n';
        return s;
    };
    std::string out = row_text(cells[0]) + "|";
    for (std::size_t i = 0; i < n; ++i) {
        out += ' ';
        if (right(i)) out.append(w[i] - 1, '-').append(1, ':');
        else out.append(w[i], '-');
        out += " |";
    }
    out += '\n';
    for (std::size_t k = 1; k < cells.size(); ++k) out += row_text(cells[k]);
    return out;
}

/// A number with a fixed count of decimals; "n/a" for NaN, "inf" for +∞.
inline std::string fixed(double v, int decimals) {
    if (std::isnan(v)) return "n/a";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

/// Milliseconds: 3 significant digits, at least 2 decimals below 1 ms ("0.021", "3.47", "212", "40100").
inline std::string milliseconds(double ms) {
    if (std::isnan(ms)) return "n/a";
    char buf[48];
    if (ms < 1.0) std::snprintf(buf, sizeof buf, "%.3f", ms);
    else if (ms < 100.0) std::snprintf(buf, sizeof buf, "%.3g", ms);
    else std::snprintf(buf, sizeof buf, "%.0f", ms);
    return buf;
}

/// The evaluation table with its definitions (markdown).
inline std::string format_eval_table(const eval::EvalResult& r) {
    char buf[640];
    std::string out;
    std::snprintf(buf, sizeof buf,
                  "Evaluation on %zu scene%s of %zux%zu px. Quality: mean over the scenes of PSNR (dB) and SSIM of F(P) against T' = %.4g*T "
                  "(docs/design.md §5).\n",
                  r.scenes, r.scenes == 1 ? "" : "s", r.width, r.height, r.target_scale);
    out += buf;
    std::snprintf(buf, sizeof buf,
                  "\"+noise\": camera noise N(0, %.3g^2) on every capture: ProDebNet computes P from R = F(T) + n1 instead of F(T), and "
                  "every method is scored on F(P) + n2 (the same n2 for all methods of a scene); the classical methods use the true "
                  "sigma-map, so only n2 reaches them.\n",
                  r.noise_sigma);
    out += buf;
    if (r.blur != "gauss")
        out += "Blur family " + r.blur + ": F is the surface's true blur (prodeb/scene/blur_family.hpp); the classical methods are given the "
               "Gaussian F of the same sigma-map (what they calibrate), ProDebNet only T and R.\n";
    std::string threads;
    for (std::size_t t : r.threads) threads += (threads.empty() ? "" : ", ") + std::to_string(t);
    out += "Times: median ms per image of computing P on " + threads +
           " thread(s). \"calib. ms\": the sigma-map calibration from the dot pattern (fit + interpolation, median per scene) that the "
           "classical methods need before they can run (ProDebNet and the uncompensated projection do not).\n\n";

    std::vector<std::string> header{"method", "PSNR", "SSIM", "PSNR +noise", "SSIM +noise"};
    for (std::size_t t : r.threads) header.push_back("ms, " + std::to_string(t) + (t == 1 ? " thread" : " threads"));
    header.push_back("calib. ms");
    std::vector<std::vector<std::string>> rows;
    for (const eval::MethodSummary& m : r.methods) {
        std::vector<std::string> row{m.name, fixed(m.psnr, 2), fixed(m.ssim, 4), fixed(m.psnr_noisy, 2), fixed(m.ssim_noisy, 4)};
        for (std::size_t k = 0; k < r.threads.size(); ++k) row.push_back(k < m.ms.size() ? milliseconds(m.ms[k]) : "n/a");
        row.push_back(m.needs_calibration ? milliseconds(r.calibration_ms) : "-");
        rows.push_back(std::move(row));
    }
    std::vector<bool> right(header.size(), true);
    right[0] = false;
    out += markdown_table(header, rows, right);
    if (r.calibration_failures > 0)
        out += "\nCalibration failed on " + std::to_string(r.calibration_failures) + " scene(s); the calibration time is the median of the others.\n";
    return out;
}

}  // namespace report
PRODEB_END_NAMESPACE
