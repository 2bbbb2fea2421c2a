// prodeb — reusable scratch memory for layers and composite networks.
//
// A Workspace is a growable aligned buffer that hands out tensor views of any channel count.
// Only the halo of a handed-out view is zeroed (kernels overwrite the whole interior), so
// reusing one buffer for feature maps of different shapes costs no full clear.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

#include <cstring>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// Zeroes the halo (border rows and pad columns) of every plane of v.
template <std::size_t C, class T>
void zero_halo(const TensorView<C, T>& v) {
    using L = Layout<T>;
    const std::size_t s = v.stride(), h = v.height(), w = v.width();
    for (std::size_t c = 0; c < C; ++c) {
        T* p = v.plane(c);
        std::memset(p, 0, s * sizeof(T));
        std::memset(p + (h + 1) * s, 0, s * sizeof(T));
        for (std::size_t y = 1; y <= h; ++y) {
            std::memset(p + y * s, 0, L::pad * sizeof(T));
            std::memset(p + y * s + L::pad + w, 0, (s - L::pad - w) * sizeof(T));
        }
    }
}

/// Zeroes the right-pad columns [w, w+count) of every row of every plane (kernels that store
/// whole vectors spill there).
template <std::size_t C, class T>
void zero_row_tails(const TensorView<C, T>& v, std::size_t count) {
    const std::size_t h = v.height(), w = v.width();
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < h; ++y) std::memset(v.row(c, static_cast<std::ptrdiff_t>(y)) + w, 0, count * sizeof(T));
}

template <class T>
class Workspace {
public:
    /// A view of C channels of extent e at element offset `offset` (a multiple of 64 bytes is
    /// kept by rounding); grows the buffer if needed (invalidating earlier views).
    template <std::size_t C>
    TensorView<C, T> view(Extent e, std::size_t slot_offset = 0) {
        const std::size_t need = slot_offset + elements<C>(e);
        if (buf_.size() < need) buf_ = AlignedBuffer<T>(need);
        TensorView<C, T> v(buf_.data() + slot_offset, e);
        zero_halo(v);
        return v;
    }
    /// Reserves room for `count` elements up front, so later views do not reallocate.
    void reserve(std::size_t count) {
        if (buf_.size() < count) buf_ = AlignedBuffer<T>(count);
    }
    template <std::size_t C>
    static constexpr std::size_t elements(Extent e) {
        const std::size_t n = C * Layout<T>::plane_stride(e);
        const std::size_t per_line = alignment / sizeof(T);
        return (n + per_line - 1) / per_line * per_line;
    }
    std::size_t capacity() const { return buf_.size(); }

private:
    AlignedBuffer<T> buf_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
