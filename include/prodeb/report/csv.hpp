// SPDX-License-Identifier: MIT
// prodeb — the evaluation as CSV (`prodeb eval --csv F`), for scripts and spreadsheets.
//
// One header line, then one row per table method (kind "method") and one per plot point (kind
// "plot"). Columns:
//   kind, name, label, scenes, psnr_db, ssim, psnr_db_noisy, ssim_noisy,
//   ms_<t>_threads for every timed thread count t, calibration_ms, noise_sigma, target_scale, blur (the family)
// Plot rows carry their time in the column of EvalResult::plot_threads and leave the noisy columns
// empty. Unavailable numbers are empty fields; an infinite PSNR (an exact result) is "inf".
// Numbers use up to 7 significant digits; fields with a comma, quote or line break are quoted
// (RFC 4180).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/eval/results.hpp"
#include "prodeb/io/file_io.hpp"

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// A CSV field: quoted (with doubled quotes) when it holds a comma, quote, CR or LF.
inline std::string csv_field(const std::string& s) {
    if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) {
        if (c == '"') q += '"';
        q += c;
    }
    return q + "\"";
}

/// A number for CSV: empty for NaN, "inf"/"-inf", otherwise %.7g.
inline std::string csv_number(double v) {
    if (std::isnan(v)) return "";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.7g", v);
    return buf;
}

/// The whole CSV text (LF line ends); without `header` only the rows (to append another blur
/// family's result to a file with the same columns).
inline std::string format_csv(const eval::EvalResult& r, bool header = true) {
    std::string out;
    if (header) {
        out = "kind,name,label,scenes,psnr_db,ssim,psnr_db_noisy,ssim_noisy";
        for (std::size_t t : r.threads) out += ",ms_" + std::to_string(t) + (t == 1 ? "_thread" : "_threads");
        out += ",calibration_ms,noise_sigma,target_scale,blur\n";
    }
    auto line = [&](const std::vector<std::string>& f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            if (i) out += ',';
            out += csv_field(f[i]);
        }
        out += '\n';
    };
    for (const eval::MethodSummary& m : r.methods) {
        std::vector<std::string> f{"method", m.name, "", std::to_string(m.scenes), csv_number(m.psnr), csv_number(m.ssim), csv_number(m.psnr_noisy),
                                   csv_number(m.ssim_noisy)};
        for (std::size_t k = 0; k < r.threads.size(); ++k) f.push_back(k < m.ms.size() ? csv_number(m.ms[k]) : "");
        f.push_back(m.needs_calibration ? csv_number(r.calibration_ms) : "");
        f.push_back(csv_number(r.noise_sigma));
        f.push_back(csv_number(r.target_scale));
        f.push_back(r.blur);
        line(f);
    }
    for (const eval::PlotSeries& s : r.series)
        for (const eval::PlotPoint& p : s.points) {
            std::vector<std::string> f{"plot", s.name, p.label, std::to_string(r.scenes), csv_number(p.psnr), csv_number(p.ssim), "", ""};
            for (std::size_t t : r.threads) f.push_back(t == r.plot_threads ? csv_number(p.ms) : "");
            f.push_back("");
            f.push_back(csv_number(r.noise_sigma));
            f.push_back(csv_number(r.target_scale));
            f.push_back(r.blur);
            line(f);
        }
    return out;
}

/// Writes text to a file atomically (no half-written file on any error; std::runtime_error naming it).
inline void write_text_file(const std::string& path, const std::string& text) {
    const auto* b = reinterpret_cast<const unsigned char*>(text.data());
    io_detail::write_file_atomic(path, std::span<const unsigned char>(b, text.size()));
}

}  // namespace report
PRODEB_END_NAMESPACE
