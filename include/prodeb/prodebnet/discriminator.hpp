// SPDX-License-Identifier: MIT
// prodeb — the GAN term of the paper's Table 2: a patch discriminator composed
// from the same layer types as ProDebNet, and the adversarial losses on what the camera sees.
//
// D looks at a projection-sized image (T' for "real", F(P̂) for "fake") and gives one logit per
// 8×8 patch: three levels of conv3 + ReLU and 2×2 max-pooling at widths C, 2C, 4C, then a conv3 to
// one channel without activation. The losses work on logits (binary cross-entropy, numerically
// stable for any logit):
//     bce(z, y)   = mean over patches of softplus(z) − y·z,   ∂/∂z = (sigmoid(z) − y) / patches
//     L_D         = bce(D(T'), 1) + bce(D(F(P̂)), 0)                  (the discriminator's step)
//     L_adv       = bce(D(F(P̂)), 1)  (non-saturating)                 (added to the generator's loss)
// ∂L_adv/∂P̂ = Fᵀ(∂L_adv/∂F(P̂)), the inner gradient from D's backward with D held fixed
// (adversarial_gradient). Everything is a Layer, so nn::check_gradients runs on D, and the whole
// GAN step is checked against finite differences (tests/test_discriminator.cpp).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/nn/conv3x3.hpp"
#include "prodeb/nn/maxpool2.hpp"
#include "prodeb/nn/sequential.hpp"
#include "prodeb/tensor.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

/// The patch discriminator at width C: 1 channel in, one logit per 8×8 patch out.
template <std::size_t C, class T = float>
using Discriminator = nn::Sequential<nn::Conv3x3<1, C, nn::act::ReLU, T>, nn::MaxPool2,              //
                                     nn::Conv3x3<C, 2 * C, nn::act::ReLU, T>, nn::MaxPool2,          //
                                     nn::Conv3x3<2 * C, 4 * C, nn::act::ReLU, T>, nn::MaxPool2,      //
                                     nn::Conv3x3<4 * C, 1, nn::act::Identity, T>>;

/// softplus(z) = log(1 + e^z) without overflow.
inline double softplus(double z) { return z > 0 ? z + std::log1p(std::exp(-z)) : std::log1p(std::exp(z)); }

/// Mean binary cross-entropy of logits z against label y ∈ {0, 1}; dz (same extent) receives its gradient.
template <class T>
double bce_with_logits(TensorView<1, const T> z, double y, TensorView<1, T> dz) {
    const std::size_t h = z.height(), w = z.width();
    if (h == 0 || w == 0) throw std::invalid_argument("prodeb: bce_with_logits: empty logits");
    const double inv = 1.0 / static_cast<double>(h * w);
    double loss = 0.0;
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j) {
            const double v = static_cast<double>(z(0, i, j));
            if (!std::isfinite(v)) throw std::domain_error("prodeb: bce_with_logits: a logit is not finite");
            loss += softplus(v) - y * v;
            const double s = v >= 0 ? 1.0 / (1.0 + std::exp(-v)) : std::exp(v) / (1.0 + std::exp(v));
            dz(0, i, j) = static_cast<T>((s - y) * inv);
        }
    return loss * inv;
}

/// Image ↔ one-channel tensor.
template <class T>
Tensor<1, T> image_tensor(const BasicImage<T>& img) {
    Tensor<1, T> t(img.extent());
    for (std::size_t i = 0; i < img.height(); ++i) std::memcpy(t.view().row(0, static_cast<std::ptrdiff_t>(i)), img.row(i), img.width() * sizeof(T));
    return t;
}

/// What one pass of D with its loss gives: the loss, and (when asked) its gradient w.r.t. D's input.
template <class T>
struct AdversarialValue {
    double loss = 0.0;
    BasicImage<T> d_input;
};

/// bce(D(x), label) and, with `input_gradient`, ∂/∂x. D's parameter gradients are accumulated (the
/// layer contract), so a discriminator step sums its real and fake passes. x's sides must be
/// multiples of 8.
template <class D, class T>
AdversarialValue<T> discriminator_pass(D& disc, const BasicImage<T>& x, double label, bool input_gradient, nn::Context<T>& ctx) {
    if (x.height() % D::input_multiple != 0 || x.width() % D::input_multiple != 0)
        throw std::invalid_argument("prodeb: discriminator input " + to_string(x.extent()) + " must have sides that are multiples of " +
                                    std::to_string(D::input_multiple));
    const Tensor<1, T> xt = image_tensor(x);
    Tensor<1, T> z(D::out_extent(x.extent())), dz(D::out_extent(x.extent()));
    typename D::Cache cache{};
    disc.forward_train(xt.cview(), z.view(), cache, ctx);
    AdversarialValue<T> out;
    out.loss = bce_with_logits<T>(z.cview(), label, dz.view());
    Tensor<1, T> dx;
    if (input_gradient) dx = Tensor<1, T>(x.extent());
    disc.backward(xt.cview(), z.cview(), dz.view(), input_gradient ? dx.view() : TensorView<1, T>{}, cache, ctx, nn::GradMode::overwrite);
    if (input_gradient) {
        out.d_input = BasicImage<T>(x.extent());
        for (std::size_t i = 0; i < x.height(); ++i)
            std::memcpy(out.d_input.row(i), dx.cview().row(0, static_cast<std::ptrdiff_t>(i)), x.width() * sizeof(T));
    }
    return out;
}

/// The generator's adversarial term through the forward model: L_adv = bce(D(F p), 1) and
/// ∂L_adv/∂p = Fᵀ(∂L_adv/∂(F p)). D is held fixed: its parameter gradients are cleared afterwards,
/// so run it before (not between) the discriminator's own passes of a step.
/// `fp` is F p, computed by the caller (the trainer reuses it for the discriminator's own pass).
template <class D, class T, class Forward>
AdversarialValue<T> adversarial_gradient_of_projection(D& disc, const Forward& F, const BasicImage<T>& fp, nn::Context<T>& ctx) {
    AdversarialValue<T> a = discriminator_pass(disc, fp, 1.0, true, ctx);
    disc.zero_grad();
    BasicImage<T> dp;
    F.adjoint(a.d_input, dp);
    a.d_input = std::move(dp);
    return a;
}

/// The same from p: computes F p first.
template <class D, class T, class Forward>
AdversarialValue<T> adversarial_gradient(D& disc, const Forward& F, const BasicImage<T>& p, nn::Context<T>& ctx) {
    BasicImage<T> fp;
    F.apply(p, fp);
    return adversarial_gradient_of_projection(disc, F, fp, ctx);
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
