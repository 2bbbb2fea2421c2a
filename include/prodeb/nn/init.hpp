// SPDX-License-Identifier: MIT
// prodeb — parameter initialisation: He (Kaiming) normal for weights, zero biases.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"

#include <cmath>
#include <cstdint>
#include <random>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// He initialisation N(0, 2/fan_in) for every weight, 0 for biases; reproducible from `seed`
/// (std::mt19937_64 and a Box–Muller transform written out, so the values do not depend on
/// the standard library's distribution implementation).
template <class Net>
void he_initialise(Net& net, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    auto uniform = [&] { return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0); };
    net.for_each_parameter([&](ParameterRef<typename Net::scalar> p) {
        if (p.is_bias) {
            for (auto& v : p.values) v = 0;
            return;
        }
        const double sd = std::sqrt(2.0 / static_cast<double>(p.fan_in));
        for (auto& v : p.values) {
            const double u1 = uniform(), u2 = uniform();
            v = static_cast<typename Net::scalar>(sd * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
        }
    });
    net.prepare();
}

/// Total number of scalar parameters of a network.
template <class Net>
std::size_t parameter_count(Net& net) {
    std::size_t n = 0;
    net.for_each_parameter([&](ParameterRef<typename Net::scalar> p) { n += p.values.size(); });
    return n;
}

}  // namespace nn
PRODEB_END_NAMESPACE
