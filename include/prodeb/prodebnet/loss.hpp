// SPDX-License-Identifier: MIT
// prodeb — ProDebNet's training loss through the differentiable forward model (docs/design.md §6):
//
//   L = L_A(T', F(P̂)) + λ·(1 − SSIM(T, T̂)),   T' = s·T
//   L_A ∈ { 1 − SSIM,  L1 = mean|F(P̂) − T'|,  L1 + (1 − SSIM) }   (paper Table 2)
//
// F's backward is Fᵀ applied to the upstream gradient, so any forward-model type with
// apply(p, out) and adjoint(u, out) on BasicImage<T> works (ForwardModel, a Scene, or an
// exact double-precision operator in tests).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/metrics/ssim.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

enum class ReconstructionLoss { ssim, l1, l1_ssim };

inline const char* to_string(ReconstructionLoss l) {
    switch (l) {
        case ReconstructionLoss::ssim: return "ssim";
        case ReconstructionLoss::l1: return "l1";
        case ReconstructionLoss::l1_ssim: return "l1+ssim";
    }
    return "?";
}
inline ReconstructionLoss parse_reconstruction_loss(const std::string& s) {
    if (s == "ssim") return ReconstructionLoss::ssim;
    if (s == "l1") return ReconstructionLoss::l1;
    if (s == "l1+ssim" || s == "l1_ssim") return ReconstructionLoss::l1_ssim;
    throw std::invalid_argument("prodeb: unknown reconstruction loss '" + s + "' (ssim, l1, l1+ssim)");
}

struct LossOptions {
    ReconstructionLoss reconstruction = ReconstructionLoss::ssim;
    double lambda = 1.0;                        // weight of the T̂ term
    double target_scale = 1.0 / (1.15 * 1.15);  // s in T' = s·T
};

template <class T>
struct LossValue {
    double total = 0, projection = 0, target = 0;  // L, L_A, (1 − SSIM(T, T̂))
    double projection_ssim = 0;                    // SSIM(T', F(P̂)) (for progress reports)
    BasicImage<T> d_p_hat, d_t_hat;                // ∂L/∂P̂, ∂L/∂T̂
};

/// Loss and its gradients with respect to P̂ and T̂ (t_hat may be empty when λ = 0).
template <class T, class Forward>
LossValue<T> loss_and_gradient(const Forward& F, const BasicImage<T>& p_hat, const BasicImage<T>& t_hat, const BasicImage<T>& target,
                               const LossOptions& opt = {}) {
    if (!(opt.lambda >= 0) || !std::isfinite(opt.lambda)) throw std::invalid_argument("prodeb: loss weight lambda must be finite and >= 0");
    if (!(opt.target_scale > 0) || !std::isfinite(opt.target_scale)) throw std::invalid_argument("prodeb: target scale must be finite and > 0");
    require_same_size(p_hat, target, "ProDebNet loss");
    LossValue<T> out;
    const std::size_t n = target.size();
    const BasicImage<T> scaled = scaled_target(target, opt.target_scale);
    BasicImage<T> projected;
    F.apply(p_hat, projected);
    BasicImage<T> d_proj(target.extent());
    if (opt.reconstruction != ReconstructionLoss::l1) {
        BasicImage<T> g;
        out.projection_ssim = ssim(scaled, projected, nullptr, &g);
        out.projection += 1.0 - out.projection_ssim;
        for (std::size_t i = 0; i < n; ++i) d_proj[i] = -g[i];
    } else {
        out.projection_ssim = ssim(scaled, projected);
    }
    if (opt.reconstruction != ReconstructionLoss::ssim) {
        double l1 = 0;
        const double inv = 1.0 / double(n);
        for (std::size_t i = 0; i < n; ++i) {
            const double d = double(projected[i]) - double(scaled[i]);
            l1 += std::abs(d);
            d_proj[i] = static_cast<T>(double(d_proj[i]) + (d > 0 ? inv : d < 0 ? -inv : 0.0));
        }
        out.projection += l1 * inv;
    }
    F.adjoint(d_proj, out.d_p_hat);
    out.total = out.projection;
    if (opt.lambda > 0) {
        require_same_size(t_hat, target, "ProDebNet loss (T-hat)");
        BasicImage<T> g;
        out.target = 1.0 - ssim(target, t_hat, nullptr, &g);
        out.d_t_hat = BasicImage<T>(target.extent());
        for (std::size_t i = 0; i < n; ++i) out.d_t_hat[i] = static_cast<T>(-opt.lambda * double(g[i]));
        out.total += opt.lambda * out.target;
    }
    return out;
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
