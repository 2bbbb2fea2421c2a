// SPDX-License-Identifier: MIT
// prodeb — the public inference entry point for any input size (docs/design.md §2).
//
// Inside a network, H and W must be multiples of Net::input_multiple (4 for ProDebNet's two
// poolings). run_padded accepts any size >= 4x4: it checks the input for NaN/Inf, pads by
// reflection (mirror without repeating the edge, periodically for pads wider than the
// image) up to the next multiple, runs the network, and crops the output back.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/tensor.hpp"

#include <cstddef>
#include <cstring>
#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// Index into [0, n) by mirror reflection: ..., 2, 1, 0, 1, 2, ..., n-1, n-2, ...
inline std::size_t reflect_index(std::ptrdiff_t i, std::size_t n) {
    if (n == 1) return 0;
    const std::ptrdiff_t period = 2 * static_cast<std::ptrdiff_t>(n) - 2;
    std::ptrdiff_t k = i % period;
    if (k < 0) k += period;
    return static_cast<std::size_t>(k < static_cast<std::ptrdiff_t>(n) ? k : period - k);
}

/// Copies src into the top-left of dst and fills the rest of dst by reflection.
template <std::size_t C, class T>
void reflect_pad(ConstView<C, T> src, TensorView<C, T> dst) {
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < dst.height(); ++y) {
            const T* s = src.row(c, static_cast<std::ptrdiff_t>(reflect_index(static_cast<std::ptrdiff_t>(y), src.height())));
            T* d = dst.row(c, static_cast<std::ptrdiff_t>(y));
            for (std::size_t x = 0; x < dst.width(); ++x) d[x] = s[reflect_index(static_cast<std::ptrdiff_t>(x), src.width())];
        }
}

inline std::size_t round_up_to(std::size_t v, std::size_t m) { return (v + m - 1) / m * m; }

/// y = net(x) for any x of at least 4x4 (output extent = net's output for x's extent when
/// that is defined, i.e. for size-preserving networks the input's extent). The padded copy
/// and the uncropped output are borrowed from ctx; only the returned tensor is allocated.
template <Layer Net>
Tensor<Net::out_channels, typename Net::scalar> run_padded(const Net& net, ConstView<Net::in_channels, typename Net::scalar> x,
                                                            Context<typename Net::scalar>& ctx) {
    using T = typename Net::scalar;
    const Extent e = x.extent();
    if (e.h < 4 || e.w < 4) throw std::invalid_argument("prodeb: network input must be at least 4x4, got " + to_string(e));
    check_finite(x, "network input");
    constexpr std::size_t m = Net::input_multiple;
    const Extent padded{round_up_to(e.h, m), round_up_to(e.w, m)};
    const Extent out_padded = Net::out_extent(padded);
    // Output size for the unpadded input, by the network's scale (exact for size-preserving nets).
    const Extent out{out_padded.h * e.h / padded.h, out_padded.w * e.w / padded.w};
    Tensor<Net::out_channels, T> result(out);
    if (padded == e) {
        net.forward(x, result.view(), ctx);
        return result;
    }
    auto xp = ctx.template map<Net::in_channels>(padded);
    reflect_pad<Net::in_channels, T>(x, xp.view);
    auto y = ctx.template map<Net::out_channels>(out_padded);
    net.forward(ConstView<Net::in_channels, T>(xp.view), y.view, ctx);
    for (std::size_t c = 0; c < Net::out_channels; ++c)
        for (std::size_t r = 0; r < out.h; ++r)
            std::memcpy(result.view().row(c, static_cast<std::ptrdiff_t>(r)), y.view.row(c, static_cast<std::ptrdiff_t>(r)), out.w * sizeof(T));
    return result;
}

/// One-shot form with a context of its own (it allocates every feature map afresh).
template <Layer Net>
Tensor<Net::out_channels, typename Net::scalar> run_padded(const Net& net, ConstView<Net::in_channels, typename Net::scalar> x) {
    Context<typename Net::scalar> ctx;
    return run_padded(net, x, ctx);
}

}  // namespace nn
PRODEB_END_NAMESPACE
