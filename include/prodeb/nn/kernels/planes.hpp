// SPDX-License-Identifier: MIT
// prodeb — a runtime description of a set of planes in the halo layout, for kernels.
//
// Layers know channel counts at compile time; kernels take them as runtime values so one
// compiled kernel serves every layer shape.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

#include <algorithm>
#include <cstddef>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE
namespace nn::kernels {

template <class T>
struct Planes {
    T* base = nullptr;
    std::size_t channels = 0;
    std::size_t plane = 0;   // elements between channel planes
    std::size_t stride = 0;  // elements between rows
    Extent extent{};

    template <std::size_t C, class U>
    static Planes of(const TensorView<C, U>& v) {
        return {v.planes(), C, v.plane_stride(), v.stride(), v.extent()};
    }
    bool empty() const { return base == nullptr; }
    /// Channels [c, c + n).
    Planes slice(std::size_t c, std::size_t n) const { return {base + c * plane, n, plane, stride, extent}; }
    /// Interior row y of channel c (y = -1 and y = H are the zero halo rows).
    T* row(std::size_t c, std::ptrdiff_t y) const {
        return base + c * plane + static_cast<std::size_t>(y + 1) * stride + Layout<std::remove_const_t<T>>::pad;
    }
};

/// Asks for rows [y_begin, y_end) (clipped to the interior) of every channel, columns [x0, x0 + n),
/// to be brought into the L2 cache. A kernel that walks many planes reads each in short runs
/// (a row or a band per channel) that the hardware prefetcher does not pick up; prefetching the
/// next task's rows while the current one computes hides the wait on memory.
template <class T>
inline void prefetch_rows(const Planes<T>& p, std::ptrdiff_t y_begin, std::ptrdiff_t y_end, std::ptrdiff_t x0, std::size_t n) {
    y_begin = std::max<std::ptrdiff_t>(y_begin, 0);
    y_end = std::min<std::ptrdiff_t>(y_end, static_cast<std::ptrdiff_t>(p.extent.h));
    constexpr std::size_t line = 64;
    for (std::size_t c = 0; c < p.channels; ++c)
        for (std::ptrdiff_t y = y_begin; y < y_end; ++y) {
            const char* r = reinterpret_cast<const char*>(p.row(c, y) + x0);
            for (std::size_t b = 0; b < n * sizeof(T); b += line) __builtin_prefetch(r + b, 0, 2);
        }
}

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
