// SPDX-License-Identifier: MIT
// prodeb — the colour comparison's result (eval/colour_evaluate.hpp) as a markdown table and as CSV.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/eval/colour_evaluate.hpp"
#include "prodeb/report/csv.hpp"
#include "prodeb/report/markdown_table.hpp"

#include <array>
#include <cstddef>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace report {

/// The result as markdown: a few lines that define the columns, the table, and for every method with
/// more than one mode each mode's difference from the first (error and time).
inline std::string format_colour_table(const eval::ColourEvalResult& r) {
    std::string s = "Colour evaluation on " + std::to_string(r.scenes);
    s += r.scenes == 1 ? " scene" : " scenes";
    s += ": what the camera sees, M [F_k P_k], against T' = " + fixed(r.target_scale, 4) +
         " T. PSNR over all channels' pixels, SSIM the mean over the channels, dE00 the mean CIEDE2000 "
         "(planes read as sRGB); ms: median time to compute P on " + std::to_string(r.threads);
    s += r.threads == 1 ? " thread" : " threads";
    s += "; clamped: luma mode's values of P clamped into [0,1].";
    if (!r.setup.mixing.is_identity()) {
        s += " Colour mixing M =";
        for (std::size_t i = 0; i < 9; ++i) {
            s += i == 0 ? " " : i % 3 == 0 ? "; " : ", ";  // appended on their own: GCC 12's -Wrestrict misfires on "literal" + string
            s += fixed(r.setup.mixing.matrix()[i], 3);
        }
        s += " (condition " + fixed(r.setup.mixing.condition(), 2) + ").";
    }
    if (r.setup.blur_scale != std::array<double, 3>{1, 1, 1})
        s += " Per-channel blur scale " + fixed(r.setup.blur_scale[0], 2) + ", " + fixed(r.setup.blur_scale[1], 2) + ", " +
             fixed(r.setup.blur_scale[2], 2) + ".";
    const bool mixing = !r.setup.mixing.is_identity();
    if (mixing) s += " Out of gamut: values of M^-1 T outside [0,1] (colours the projector cannot mix), clipped.";
    s += "\n\n";
    std::vector<std::vector<std::string>> rows;
    for (const eval::ColourRow& row : r.rows) {
        rows.push_back({row.method, std::string(to_string(row.mode)), fixed(row.psnr, 2), fixed(row.ssim, 4), fixed(row.delta_e, 2),
                        milliseconds(row.ms), row.mode == ColourMode::luma ? fixed(row.clamped_percent, 2) + "%" : "-"});
        if (mixing) rows.back().push_back(row.mode == ColourMode::grey ? "-" : fixed(row.out_of_gamut_percent, 2) + "%");
    }
    std::vector<std::string> header{"method", "colour", "PSNR dB", "SSIM", "dE00", "ms", "clamped"};
    if (mixing) header.push_back("out of gamut");
    s += markdown_table(header, rows, {false, false, true, true, true, true, true, true});
    // Modes against each other, per method: the later modes minus the first.
    std::vector<std::vector<std::string>> diffs;
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
        const eval::ColourRow& first = r.rows[i];
        std::size_t j = i + 1;
        for (; j < r.rows.size() && r.rows[j].method == first.method; ++j) {
            const eval::ColourRow& row = r.rows[j];
            diffs.push_back({row.method, std::string(to_string(row.mode)) + " - " + std::string(to_string(first.mode)),
                             fixed(row.psnr - first.psnr, 2), fixed(row.ssim - first.ssim, 4), fixed(row.delta_e - first.delta_e, 2),
                             fixed(first.ms > 0 ? row.ms / first.ms : 0.0, 2) + "x"});
        }
        i = j - 1;
    }
    if (!diffs.empty()) {
        s += "\nModes against each other (difference, and time ratio):\n\n";
        s += markdown_table({"method", "modes", "PSNR dB", "SSIM", "dE00", "time"}, diffs, {false, false, true, true, true, true});
    }
    return s;
}

/// The rows as CSV (header: method,colour,psnr,ssim,delta_e00,ms,clamped_percent,out_of_gamut_percent).
inline std::string format_colour_csv(const eval::ColourEvalResult& r) {
    std::string s = "method,colour,psnr,ssim,delta_e00,ms,clamped_percent,out_of_gamut_percent\n";
    for (const eval::ColourRow& row : r.rows)
        s += csv_field(row.method) + "," + std::string(to_string(row.mode)) + "," + csv_number(row.psnr) + "," + csv_number(row.ssim) + "," +
             csv_number(row.delta_e) + "," + csv_number(row.ms) + "," + csv_number(row.clamped_percent) + "," + csv_number(row.out_of_gamut_percent) + "\n";
    return s;
}

}  // namespace report
PRODEB_END_NAMESPACE
