// SPDX-License-Identifier: MIT
// prodeb — ProDebNet inference for any image size (docs/design.md §2, §7 `prodeb compensate`).
//
// P = ProDebNet(T, R) where T is the target and R = F(T) + n the observed projection of the
// unscaled target. The network is an nn::Layer on [R | T]; nn::run_padded reflect-pads any
// size >= 4x4 to a multiple of 4 and crops back.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/nn/run_padded.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <cstring>
#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

/// The network input [R | T] (channel 0 the observation, channel 1 the target), after
/// checking that both images have one size of at least 4x4 and only finite values.
template <class T = float>
Tensor<2, T> network_input(const BasicImage<T>& target, const BasicImage<T>& observed) {
    require_same_size(target, observed, "compensate (target vs observed)");
    const Extent e = target.extent();
    if (e.h < 4 || e.w < 4) throw std::invalid_argument("prodeb: compensate needs images of at least 4x4, got " + to_string(e));
    check_finite(target, "target image");
    check_finite(observed, "observed image");
    Tensor<2, T> x(e);
    for (std::size_t y = 0; y < e.h; ++y) {
        std::memcpy(x.view().row(0, static_cast<std::ptrdiff_t>(y)), observed.row(y), e.w * sizeof(T));
        std::memcpy(x.view().row(1, static_cast<std::ptrdiff_t>(y)), target.row(y), e.w * sizeof(T));
    }
    return x;
}

/// P̂ (output channel 0) of a ProDebNet-shaped network for T and R; ctx holds the feature maps
/// (one context per thread; the network may be shared).
template <nn::Layer Net>
    requires(Net::in_channels == 2)
BasicImage<typename Net::scalar> compensate(const Net& net, const BasicImage<typename Net::scalar>& target,
                                            const BasicImage<typename Net::scalar>& observed, nn::Context<typename Net::scalar>& ctx) {
    const auto x = network_input(target, observed);
    const auto y = nn::run_padded(net, x.cview(), ctx);
    return from_tensor(y.cview(), 0);
}

/// One-shot form (allocates its feature maps afresh).
template <nn::Layer Net>
    requires(Net::in_channels == 2)
BasicImage<typename Net::scalar> compensate(const Net& net, const BasicImage<typename Net::scalar>& target,
                                            const BasicImage<typename Net::scalar>& observed) {
    nn::Context<typename Net::scalar> ctx;
    return compensate(net, target, observed, ctx);
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
