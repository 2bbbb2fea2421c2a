// SPDX-License-Identifier: MIT
// prodeb — a numerical gradient check any Layer can be run through.
//
// The loss is L = Σ r ⊙ f(x) for a fixed random r, so ∂L/∂y = r. The analytic gradients from
// backward are compared against central finite differences
//   (L(θ + h) − L(θ − h)) / 2h
// for a sample of input elements and parameters. Run the layer in double for a meaningful
// check (docs/design.md: relative error < 1e-3); the error measure is
//   |analytic − numeric| / max(|analytic| + |numeric|, floor).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/tensor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

struct GradientCheckResult {
    double max_input_error = 0;      // worst relative error over checked input elements
    double max_parameter_error = 0;  // worst relative error over checked parameters
    std::size_t inputs_checked = 0, parameters_checked = 0;
    std::string worst;  // description of the worst element
    double max_error() const { return std::max(max_input_error, max_parameter_error); }
};

struct GradientCheckOptions {
    double step = 1e-5;
    double floor = 1e-6;             // denominator floor for tiny gradients
    std::size_t max_inputs = 64;     // sampled input elements
    std::size_t max_parameters = 96; // sampled parameters (per whole network)
    std::uint64_t seed = 7;
};

template <Layer L>
GradientCheckResult check_gradients(L& layer, Tensor<L::in_channels, typename L::scalar>& x, const GradientCheckOptions& opt = {}) {
    using T = typename L::scalar;
    constexpr std::size_t CI = L::in_channels, CO = L::out_channels;
    const Extent eo = L::out_extent(x.extent());
    std::mt19937_64 rng(opt.seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Tensor<CO, T> r(eo), y(eo);
    for (std::size_t c = 0; c < CO; ++c)
        for (std::size_t i = 0; i < eo.h; ++i)
            for (std::size_t j = 0; j < eo.w; ++j) r(c, i, j) = static_cast<T>(u(rng));

    Context<T> ctx;
    auto loss = [&] {
        layer.forward(x.cview(), y.view(), ctx);
        double s = 0;
        for (std::size_t c = 0; c < CO; ++c)
            for (std::size_t i = 0; i < eo.h; ++i)
                for (std::size_t j = 0; j < eo.w; ++j) s += double(r(c, i, j)) * double(y(c, i, j));
        return s;
    };

    // Analytic gradients.
    typename L::Cache cache{};
    layer.zero_grad();
    layer.forward_train(x.cview(), y.view(), cache, ctx);
    Tensor<CI, T> dx(x.extent());
    Tensor<CO, T> dy(eo);
    copy<CO, T>(r.cview(), dy.view());  // backward may overwrite dy
    layer.backward(x.cview(), y.cview(), dy.view(), dx.view(), cache, ctx, GradMode::overwrite);
    std::vector<std::vector<double>> grads;
    layer.for_each_parameter([&](ParameterRef<T> p) { grads.emplace_back(p.grads.begin(), p.grads.end()); });

    GradientCheckResult res;
    auto rel = [&](double a, double n) { return std::abs(a - n) / std::max(std::abs(a) + std::abs(n), opt.floor); };
    auto numeric = [&](T& v) {
        const T saved = v;
        v = static_cast<T>(saved + opt.step);
        const double lp = loss();
        v = static_cast<T>(saved - opt.step);
        const double lm = loss();
        v = saved;
        return (lp - lm) / (2 * opt.step);
    };
    // Input elements: a random sample (always including a corner).
    const std::size_t total_in = CI * x.height() * x.width();
    for (std::size_t k = 0; k < std::min(opt.max_inputs, total_in); ++k) {
        const std::size_t idx = k == 0 ? 0 : static_cast<std::size_t>(rng() % total_in);
        const std::size_t c = idx / (x.height() * x.width()), rem = idx % (x.height() * x.width());
        const std::size_t i = rem / x.width(), j = rem % x.width();
        const double e = rel(double(dx(c, i, j)), numeric(x(c, i, j)));
        ++res.inputs_checked;
        if (e > res.max_input_error) {
            res.max_input_error = e;
            res.worst = "input (" + std::to_string(c) + "," + std::to_string(i) + "," + std::to_string(j) + ")";
        }
    }
    // Parameters: spread the budget over all parameter tensors.
    std::size_t tensors = grads.size(), t = 0;
    if (tensors > 0) {
        const std::size_t per = std::max<std::size_t>(2, opt.max_parameters / tensors);
        layer.for_each_parameter([&](ParameterRef<T> p) {
            const auto& g = grads[t++];
            for (std::size_t k = 0; k < std::min(per, p.values.size()); ++k) {
                const std::size_t idx = k == 0 ? 0 : static_cast<std::size_t>(rng() % p.values.size());
                const double e = rel(g[idx], numeric(p.values[idx]));
                ++res.parameters_checked;
                if (e > res.max_parameter_error) {
                    res.max_parameter_error = e;
                    res.worst = p.name + "[" + std::to_string(idx) + "]";
                }
            }
        });
    }
    return res;
}

}  // namespace nn
PRODEB_END_NAMESPACE
