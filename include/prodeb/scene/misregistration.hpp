// SPDX-License-Identifier: MIT
// prodeb — small projector–camera misregistration as a scene stage (training only, docs/design.md §3).
//
// A coaxial set-up is registered only up to a fraction of a pixel. Training on slightly shifted
// observations keeps the network from relying on exact alignment. The camera image is the
// projection shifted by (dy, dx) pixels (positive: down, right), sampled bilinearly:
//
//     out(i, j) = Σ_{a,b∈{0,1}} wy_a·wx_b·in(i − ky − a, j − kx − b),
//     ky = floor(dy), ty = dy − ky, wy_0 = 1 − ty, wy_1 = ty   (likewise for x),
//
// with zero outside the image (the camera sees no projected light there). An integer shift moves
// pixels exactly. The adjoint is the transposed gather, exact. It is observation-only: it perturbs
// the recorded R, not the forward model F that the loss and the compensation use.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/stage_traits.hpp"
#include "prodeb/thread_pool.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

PRODEB_BEGIN_NAMESPACE

class Misregistration {
public:
    static constexpr std::string_view name = "misregistration";
    static constexpr StageOrder order = StageOrder::misregistration;
    static constexpr bool linear = true;
    static constexpr bool observation_only = true;
    static constexpr bool training_only = true;

    /// Largest accepted |shift| in pixels (a larger one is taken to be a unit error).
    static constexpr double max_shift = 1024.0;

    Misregistration() = default;
    Misregistration(double dy, double dx) { set(dy, dx); }

    /// Throws std::invalid_argument unless both shifts are finite with |shift| ≤ max_shift.
    void set(double dy, double dx) {
        for (double d : {dy, dx})
            if (!std::isfinite(d) || std::fabs(d) > max_shift)
                throw std::invalid_argument("prodeb: Misregistration: shift " + std::to_string(d) + " must be finite with |shift| <= " +
                                            std::to_string(max_shift) + " px");
        dy_ = dy;
        dx_ = dx;
    }
    double shift_y() const noexcept { return dy_; }
    double shift_x() const noexcept { return dx_; }

    bool is_identity() const noexcept { return dy_ == 0.0 && dx_ == 0.0; }
    std::optional<Extent> extent() const { return std::nullopt; }

    /// out = M in. out is resized if needed and may be in itself.
    void apply(const Image& in, Image& out) const { run(in, out, false); }
    /// out = Mᵀ in. out is resized if needed and may be in itself.
    void adjoint(const Image& in, Image& out) const { run(in, out, true); }
    Image apply(const Image& in) const { Image out; apply(in, out); return out; }
    Image adjoint(const Image& in) const { Image out; adjoint(in, out); return out; }

private:
    // Forward: out(i) = Σa w_a in(i − k − a). Adjoint: out(p) = Σa w_a in(p + k + a).
    void run(const Image& input, Image& out, bool adjoint) const {
        if (input.empty()) throw std::invalid_argument("prodeb: Misregistration: the input image is empty");
        if (is_identity()) {
            detail::copy_image(input, out);
            return;
        }
        const Image& in = detail::unaliased_input<Misregistration>(input, out);
        const std::ptrdiff_t H = static_cast<std::ptrdiff_t>(in.height()), W = static_cast<std::ptrdiff_t>(in.width());
        const double fy = std::floor(dy_), fx = std::floor(dx_);
        const float ty = static_cast<float>(dy_ - fy), tx = static_cast<float>(dx_ - fx);
        const float wy[2] = {1.0f - ty, ty}, wx[2] = {1.0f - tx, tx};
        const std::ptrdiff_t ky = static_cast<std::ptrdiff_t>(fy), kx = static_cast<std::ptrdiff_t>(fx);
        const std::ptrdiff_t sgn = adjoint ? 1 : -1;  // source offset direction
        Image& res = out;  // not aliased with in
        detail::ensure_stage_extent(res, in.extent());
        std::memset(res.data(), 0, res.size() * sizeof(float));
        parallel_for(in.height(), [&](std::size_t b, std::size_t e) {
            for (std::size_t iu = b; iu < e; ++iu) {
                const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(iu);
                float* o = res.row(iu);
                for (int a = 0; a < 2; ++a) {
                    if (wy[a] == 0.0f) continue;
                    const std::ptrdiff_t si = i + sgn * (ky + a);
                    if (si < 0 || si >= H) continue;
                    const float* src = in.row(static_cast<std::size_t>(si));
                    for (int c = 0; c < 2; ++c) {
                        if (wx[c] == 0.0f) continue;
                        const float w = wy[a] * wx[c];
                        const std::ptrdiff_t off = sgn * (kx + c);  // source column = j + off
                        const std::ptrdiff_t j0 = std::max<std::ptrdiff_t>(0, -off), j1 = std::min<std::ptrdiff_t>(W, W - off);
                        for (std::ptrdiff_t j = j0; j < j1; ++j) o[j] += w * src[j + off];
                    }
                }
            }
        });
    }

    double dy_ = 0.0, dx_ = 0.0;
};

PRODEB_END_NAMESPACE
