// prodeb — a runtime description of a set of planes in the halo layout, for kernels.
//
// Layers know channel counts at compile time; kernels take them as runtime values so one
// compiled kernel serves every layer shape.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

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
    /// Interior row y of channel c (y = -1 and y = H are the zero halo rows).
    T* row(std::size_t c, std::ptrdiff_t y) const {
        return base + c * plane + static_cast<std::size_t>(y + 1) * stride + Layout<std::remove_const_t<T>>::pad;
    }
};

}  // namespace nn::kernels
PRODEB_END_NAMESPACE
