// SPDX-License-Identifier: MIT
// prodeb — dz = dy ⊙ act'(y) over a feature map: the one place every layer with a fused or
// stand-alone activation gets its backward through the activation from. Vectorised along
// rows and threaded over (channel, row); dz may be dy itself (in place).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/activation.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/tensor.hpp"
#include "prodeb/thread_pool.hpp"

#include <cstddef>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// dz = dy ⊙ act'(y) (GradMode-free: always writes dz). With accumulate, dz += instead.
template <class Act, std::size_t C, class T>
void activation_gradient(ConstView<C, T> y, ConstView<C, T> dy, TensorView<C, T> dz, bool accumulate = false) {
    constexpr std::size_t W = simd::width<T>;
    const std::size_t H = dy.height(), Wd = dy.width(), vec_end = Wd / W * W;
    parallel_for(C * H, [&](std::size_t b, std::size_t e) {
        for (std::size_t t = b; t < e; ++t) {
            const std::size_t c = t / H;
            const auto r = static_cast<std::ptrdiff_t>(t % H);
            const T* g = dy.row(c, r);
            const T* yr = Act::needs_output ? y.row(c, r) : g;
            T* o = dz.row(c, r);
            std::size_t i = 0;
            for (; i < vec_end; i += W) {
                auto v = Act::gradient(simd::load(yr + i), simd::load(g + i));
                if (accumulate) v = v + simd::load(o + i);
                simd::store(o + i, v);
            }
            for (; i < Wd; ++i) {
                const T v = g[i] * Act::derivative_from_output(yr[i]);
                o[i] = accumulate ? o[i] + v : v;
            }
        }
    });
}

}  // namespace nn
PRODEB_END_NAMESPACE
