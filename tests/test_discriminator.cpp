// SPDX-License-Identifier: MIT
// The GAN term: the patch discriminator is a Layer that passes the
// finite-difference gradient check, its losses are stable for any logit, and the whole
// generator-side GAN step, p → F p → D → bce → ∂/∂p through D's backward and Fᵀ, matches central
// differences; a discriminator step lowers its loss.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/prodebnet/discriminator.hpp"
#include "image_test_helpers.hpp"
#include "tensor_test_helpers.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

namespace test_discriminator {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::prodebnet;


TEST_CASE("discriminator: a composed Layer with one logit per 8x8 patch, gradient-checked") {
    using D = Discriminator<4, double>;
    static_assert(D::in_channels == 1 && D::out_channels == 1);
    static_assert(D::input_multiple == 8);
    static_assert(D::out_extent(Extent{128, 96}) == Extent{16, 12});
    D d;
    nn::he_initialise(d, 3);
    d.for_each_parameter([&](nn::ParameterRef<double> p) {
        if (p.is_bias)
            for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.05 * double(i % 3);
    });
    Tensor<1, double> x(16, 24);
    test_helpers::randomise(x, 4, 0.0, 1.0);
    const auto r = nn::check_gradients(d, x);
    INFO("worst: " << r.worst);
    CHECK(r.inputs_checked > 0);
    CHECK(r.parameters_checked > 0);
    CHECK(r.max_input_error < 1e-3);
    CHECK(r.max_parameter_error < 1e-3);
}

TEST_CASE("discriminator: binary cross-entropy on logits is exact and finite at the extremes") {
    Tensor<1, double> z(1, 4), dz(1, 4);
    const double zs[4] = {-800.0, -1.5, 0.0, 700.0};
    for (std::size_t j = 0; j < 4; ++j) z(0, 0, j) = zs[j];
    const double l1 = bce_with_logits<double>(z.cview(), 1.0, dz.view());
    double expect = 0.0;
    for (double v : zs) expect += softplus(v) - v;
    CHECK(l1 == doctest::Approx(expect / 4));
    CHECK(std::isfinite(l1));
    CHECK(dz(0, 0, 0) == doctest::Approx(-0.25));   // sigmoid(-800) - 1 = -1, over 4
    CHECK(dz(0, 0, 3) == doctest::Approx(0.0));
    CHECK(dz(0, 0, 2) == doctest::Approx(-0.125));
    CHECK(softplus(-800.0) == 0.0);
    CHECK(softplus(800.0) == 800.0);
    z(0, 0, 1) = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(bce_with_logits<double>(z.cview(), 0.0, dz.view()), std::domain_error);
}

TEST_CASE("discriminator: the generator's GAN step through F and D matches central differences") {
    const std::size_t n = 16;
    Image sigma(n, n), atten(n, n, 0.8f);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) sigma(i, j) = static_cast<float>(0.4 + 1.6 * double(i) / double(n));
    const ForwardModel Ff(sigma, atten);
    const test_helpers::InDouble<ForwardModel> F{Ff};
    Discriminator<2, double> d;
    nn::he_initialise(d, 11);
    nn::Context<double> ctx;
    BasicImage<double> p(n, n);
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = 0.2 + 0.6 * double((i * 7919) % 97) / 97.0;
    const AdversarialValue<double> a = adversarial_gradient(d, F, p, ctx);
    // D is held fixed: its gradients are clear afterwards.
    d.for_each_parameter([&](nn::ParameterRef<double> q) {
        for (double g : q.grads) REQUIRE(g == 0.0);
    });
    auto loss = [&](const BasicImage<double>& q) {
        BasicImage<double> fq;
        F.apply(q, fq);
        return discriminator_pass(d, fq, 1.0, false, ctx).loss;
    };
    double worst = 0.0;
    for (std::size_t k : {std::size_t(0), std::size_t(37), std::size_t(120), std::size_t(255)}) {
        const double h = 1e-4;
        BasicImage<double> up = p, dn = p;
        up[k] += h;
        dn[k] -= h;
        const double num = (loss(up) - loss(dn)) / (2 * h);
        const double err = std::fabs(a.d_input[k] - num) / std::max(std::fabs(a.d_input[k]) + std::fabs(num), 1e-7);
        worst = std::max(worst, err);
    }
    CHECK(worst < 1e-2);  // F runs in float inside: 1e-4 steps resolve the gradient to about 1 %
    d.zero_grad();
}

TEST_CASE("discriminator: a few steps on real against fake lower its loss") {
    const std::size_t n = 32;
    BasicImage<float> real(n, n), fake(n, n);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) {
            real(i, j) = ((i / 4 + j / 4) % 2) ? 0.9f : 0.1f;  // sharp checks
            fake(i, j) = 0.5f + 0.1f * static_cast<float>(std::sin(0.3 * double(i + j)));  // smooth
        }
    Discriminator<4> d;
    nn::he_initialise(d, 5);
    nn::AdamOptions ao;
    ao.lr = 1e-2;
    nn::Adam adam(ao);
    nn::Context<float> ctx;
    auto step_loss = [&](bool update) {
        d.zero_grad();
        const double l = discriminator_pass(d, real, 1.0, false, ctx).loss + discriminator_pass(d, fake, 0.0, false, ctx).loss;
        if (update) adam.step(d);
        return l;
    };
    const double before = step_loss(false);
    for (int k = 0; k < 30; ++k) step_loss(true);
    const double after = step_loss(false);
    CHECK(after < 0.5 * before);
    CHECK_THROWS_AS(discriminator_pass(d, BasicImage<float>(12, 16), 1.0, false, ctx), std::invalid_argument);  // not a multiple of 8
}

}  // namespace test_discriminator
