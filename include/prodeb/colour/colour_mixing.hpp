// SPDX-License-Identifier: MIT
// prodeb — projector→camera colour mixing (radiometric compensation, after Grossberg and Nayar):
// camera channel c sees Σ_k M[c][k]·(the light of projector channel k). The identity by default;
// per-channel compensation undoes M (compensates M⁻¹·T in the projector's colours).
#pragma once

#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE

class ColourMixing {
public:
    /// Matrices whose condition number (∞-norm) is above this are refused: undoing them would
    /// amplify the camera's noise and rounding by more than a million.
    static constexpr double max_condition = 1e6;

    ColourMixing() = default;  // identity

    /// M in row-major order (m[3c + k]: camera channel c, projector channel k). std::invalid_argument
    /// for a non-finite entry, a singular matrix or one above max_condition.
    explicit ColourMixing(const std::array<double, 9>& m) : m_(m) {
        for (std::size_t i = 0; i < 9; ++i)
            if (!std::isfinite(m[i])) throw std::invalid_argument("prodeb: colour mixing matrix entry " + std::to_string(i + 1) + " is not finite");
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
        const double norm = inf_norm(m);
        // Relative to the matrix's scale: det of s·M is s³·det M.
        if (norm == 0.0 || std::abs(det) <= 1e-15 * norm * norm * norm)
            throw std::invalid_argument("prodeb: the colour mixing matrix is singular (determinant " + format(det) +
                                        "): its colours cannot be undone");
        const std::array<double, 9> inv{(m[4] * m[8] - m[5] * m[7]) / det, (m[2] * m[7] - m[1] * m[8]) / det, (m[1] * m[5] - m[2] * m[4]) / det,
                                        (m[5] * m[6] - m[3] * m[8]) / det, (m[0] * m[8] - m[2] * m[6]) / det, (m[2] * m[3] - m[0] * m[5]) / det,
                                        (m[3] * m[7] - m[4] * m[6]) / det, (m[1] * m[6] - m[0] * m[7]) / det, (m[0] * m[4] - m[1] * m[3]) / det};
        inv_ = inv;
        condition_ = norm * inf_norm(inv);
        if (!(condition_ <= max_condition))
            throw std::invalid_argument("prodeb: the colour mixing matrix is ill-conditioned (condition number " + format(condition_) +
                                        ", above " + format(max_condition) + "): undoing it would amplify noise too much");
    }

    const std::array<double, 9>& matrix() const noexcept { return m_; }
    const std::array<double, 9>& inverse() const noexcept { return inv_; }
    double condition() const noexcept { return condition_; }
    bool is_identity() const noexcept { return m_ == identity(); }

    /// M·x at every pixel (what the camera sees of projector light x).
    RgbImage apply(const RgbImage& x) const { return transform(m_, x, "colour mixing"); }
    /// M⁻¹·y at every pixel.
    RgbImage undo(const RgbImage& y) const { return transform(inv_, y, "colour unmixing"); }

    static constexpr std::array<double, 9> identity() noexcept { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }

private:
    static double inf_norm(const std::array<double, 9>& m) noexcept {
        double n = 0.0;
        for (std::size_t r = 0; r < 3; ++r) n = std::max(n, std::abs(m[3 * r]) + std::abs(m[3 * r + 1]) + std::abs(m[3 * r + 2]));
        return n;
    }
    static std::string format(double v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.3g", v);
        return buf;
    }
    static RgbImage transform(const std::array<double, 9>& m, const RgbImage& x, const std::string& what) {
        require_rgb_planes(x, what);
        if (m == identity()) return x;
        const Extent e = x[0].extent();
        RgbImage out{Image(e), Image(e), Image(e)};
        for (std::size_t i = 0; i < out[0].size(); ++i) {
            const double a = x[0][i], b = x[1][i], c = x[2][i];
            for (std::size_t r = 0; r < 3; ++r) out[r][i] = static_cast<float>(m[3 * r] * a + m[3 * r + 1] * b + m[3 * r + 2] * c);
        }
        return out;
    }

    std::array<double, 9> m_ = identity();
    std::array<double, 9> inv_ = identity();
    double condition_ = 1.0;
};

PRODEB_END_NAMESPACE
