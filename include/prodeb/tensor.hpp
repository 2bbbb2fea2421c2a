// SPDX-License-Identifier: MIT
// prodeb — tensors: compile-time channel count, runtime height and width.
//
// Layout (chosen for the direct 3×3 convolution that dominates the run time):
//   planar channels (CHW), each plane surrounded by a zero halo:
//     - one zero row above and one below the H interior rows;
//     - `pad` = 64 bytes of zero columns left of the interior (so every interior row starts
//       64-byte aligned) and at least `pad` zero columns right of it;
//     - row stride = round_up(W, pad) + 2·pad elements, plane stride = (H + 2)·row stride.
//   The halo *is* the convolution's zero padding: kernels read neighbours without bounds
//   checks and vectorise over whole rows, spilling into the right halo, which they re-zero.
//   Invariant kept by every kernel: halo elements are 0.
// Why planar rather than blocked (NCHW16c): channel counts here are 1, 2, 8, 17, ... — not
// multiples of a SIMD width — and vectorising along rows keeps all lanes busy for any
// channel count while blocking over output channels in registers still gives the register
// reuse a blocked layout would. Planes of consecutive channels are contiguous, so a channel
// range is a view, and two views that are adjacent in memory concatenate without a copy.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE

/// Height × width of an image or feature map (stored h first; printed W×H, see to_string).
struct Extent {
    std::size_t h = 0;
    std::size_t w = 0;
    constexpr bool operator==(const Extent&) const = default;
};

/// W×H ("640x480" for 640 columns and 480 rows): the order image sizes are given in everywhere.
inline std::string to_string(Extent e) { return std::to_string(e.w) + "x" + std::to_string(e.h); }

/// Geometry of the halo layout for element type T.
template <class T>
struct Layout {
    static constexpr std::size_t pad = alignment / sizeof(T);  // 16 floats, 8 doubles
    static constexpr std::size_t row_stride(std::size_t w) { return (w + pad - 1) / pad * pad + 2 * pad; }
    static constexpr std::size_t plane_stride(Extent e) { return (e.h + 2) * row_stride(e.w); }
    /// Offset of interior element (0, 0) from the plane start.
    static constexpr std::size_t origin(std::size_t w) { return row_stride(w) + pad; }
};

/// Non-owning view of C channels sharing one Extent and stride. T may be const.
template <std::size_t C, class T>
class TensorView {
public:
    using value_type = std::remove_const_t<T>;
    using L = Layout<value_type>;
    static constexpr std::size_t channels = C;

    TensorView() = default;
    TensorView(T* planes, Extent e) : base_(planes), e_(e), stride_(L::row_stride(e.w)), plane_(L::plane_stride(e)) {}
    /// A view with explicit row and plane strides (a band of another view's rows). With an
    /// origin, the planes hold only rows origin − 1 … of an image of extent e, and row(c, y) is
    /// image row y (a window of rows, nn/bands.hpp: its user reads only the rows it holds).
    TensorView(T* planes, Extent e, std::size_t stride, std::size_t plane, std::size_t origin = 0)
        : base_(planes), e_(e), stride_(stride), plane_(plane), origin_(origin) {}
    /// A const view from a mutable one.
    template <class U>
        requires(std::is_const_v<T> && std::is_same_v<U, value_type>)
    TensorView(const TensorView<C, U>& o)
        : base_(o.planes()), e_(o.extent()), stride_(o.stride()), plane_(o.plane_stride()), origin_(o.origin()) {}

    Extent extent() const noexcept { return e_; }
    std::size_t height() const noexcept { return e_.h; }
    std::size_t width() const noexcept { return e_.w; }
    std::size_t stride() const noexcept { return stride_; }
    std::size_t plane_stride() const noexcept { return plane_; }
    /// The image row that row 0 of the planes holds (0 but for windows of rows).
    std::size_t origin() const noexcept { return origin_; }
    bool empty() const noexcept { return base_ == nullptr; }
    /// Start of channel 0's plane (halo included).
    T* planes() const noexcept { return base_; }
    T* plane(std::size_t c) const noexcept { return base_ + c * plane_; }
    /// Interior row y (y may be -1 or H: the zero halo rows).
    T* row(std::size_t c, std::ptrdiff_t y) const noexcept {
        return base_ + c * plane_ + static_cast<std::size_t>(y + 1 - static_cast<std::ptrdiff_t>(origin_)) * stride_ + L::pad;
    }
    T& operator()(std::size_t c, std::size_t y, std::size_t x) const noexcept { return row(c, static_cast<std::ptrdiff_t>(y))[x]; }

    /// Channels [B, B+N) as a view (no copy).
    template <std::size_t B, std::size_t N>
    TensorView<N, T> channels_view() const noexcept {
        static_assert(B + N <= C, "prodeb: channel range out of bounds");
        return TensorView<N, T>(base_ + B * plane_, e_, stride_, plane_, origin_);
    }
    /// Rows [y0, y0 + n) as a view of height n (no copy). Its rows −1 and n are the rows next to
    /// the band — the zero halo only where the band touches the edge — so a 3×3 kernel run on
    /// the band reads exactly what it reads on the whole view.
    TensorView rows(std::size_t y0, std::size_t n) const noexcept {
        return TensorView(base_ + (y0 - origin_) * stride_, Extent{n, e_.w}, stride_, plane_);
    }

private:
    T* base_ = nullptr;
    Extent e_{};
    std::size_t stride_ = 0;
    std::size_t plane_ = 0;
    std::size_t origin_ = 0;
};

template <std::size_t C, class T>
using ConstView = TensorView<C, const T>;

/// Concatenates two views along channels without copying when b's planes directly follow
/// a's in memory; returns nullopt otherwise (the caller then copies).
template <std::size_t A, std::size_t B, class T>
std::optional<TensorView<A + B, T>> concat_views(const TensorView<A, T>& a, const TensorView<B, T>& b) {
    if (a.extent() == b.extent() && a.stride() == b.stride() && a.plane_stride() == b.plane_stride() && a.origin() == b.origin() &&
        a.planes() + A * a.plane_stride() == b.planes())
        return TensorView<A + B, T>(a.planes(), a.extent(), a.stride(), a.plane_stride(), a.origin());
    return std::nullopt;
}

/// Owning tensor of C channels, heap storage 64-byte aligned, zero-initialised.
template <std::size_t C, class T = float>
class Tensor {
public:
    using value_type = T;
    using L = Layout<T>;
    static constexpr std::size_t channels = C;
    static_assert(C > 0, "prodeb: a tensor needs at least one channel");
    static_assert(std::is_floating_point_v<T>, "prodeb: tensors hold float or double");

    Tensor() = default;
    explicit Tensor(Extent e) { resize(e); }
    Tensor(std::size_t h, std::size_t w) : Tensor(Extent{h, w}) {}

    /// Resizes; all values (and the halo) become 0.
    void resize(Extent e) {
        if (e.h == 0 || e.w == 0) throw std::invalid_argument("prodeb: tensor extent must be non-zero, got " + to_string(e));
        buf_.reserve_zeroed(C * L::plane_stride(e));
        e_ = e;
    }
    Extent extent() const noexcept { return e_; }
    std::size_t height() const noexcept { return e_.h; }
    std::size_t width() const noexcept { return e_.w; }
    std::size_t size() const noexcept { return C * e_.h * e_.w; }

    TensorView<C, T> view() noexcept { return {buf_.data(), e_}; }
    ConstView<C, T> view() const noexcept { return {buf_.data(), e_}; }
    ConstView<C, T> cview() const noexcept { return {buf_.data(), e_}; }
    operator TensorView<C, T>() noexcept { return view(); }
    operator ConstView<C, T>() const noexcept { return view(); }

    T& operator()(std::size_t c, std::size_t y, std::size_t x) noexcept { return view()(c, y, x); }
    const T& operator()(std::size_t c, std::size_t y, std::size_t x) const noexcept { return view()(c, y, x); }

    /// Fills the interior with v (the halo stays 0).
    void fill(T v) {
        for (std::size_t c = 0; c < C; ++c)
            for (std::size_t y = 0; y < e_.h; ++y) {
                T* r = view().row(c, static_cast<std::ptrdiff_t>(y));
                for (std::size_t x = 0; x < e_.w; ++x) r[x] = v;
            }
    }

private:
    AlignedBuffer<T> buf_;
    Extent e_{};
};

/// Copies the interior of src into dst (same extent).
template <std::size_t C, class T>
void copy(ConstView<C, T> src, TensorView<C, T> dst) {
    if (!(src.extent() == dst.extent()))
        throw std::invalid_argument("prodeb::copy: extent " + to_string(src.extent()) + " vs " + to_string(dst.extent()));
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < src.height(); ++y)
            std::memcpy(dst.row(c, static_cast<std::ptrdiff_t>(y)), src.row(c, static_cast<std::ptrdiff_t>(y)), src.width() * sizeof(T));
}

/// dst += src over the interior.
template <std::size_t C, class T>
void add_to(ConstView<C, T> src, TensorView<C, T> dst) {
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < src.height(); ++y) {
            const T* s = src.row(c, static_cast<std::ptrdiff_t>(y));
            T* d = dst.row(c, static_cast<std::ptrdiff_t>(y));
            for (std::size_t x = 0; x < src.width(); ++x) d[x] += s[x];
        }
}

/// Throws std::domain_error naming the first NaN or infinity in `v` ("what" names the tensor).
template <std::size_t C, class T>
void check_finite(const TensorView<C, T>& v, const std::string& what) {
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < v.height(); ++y) {
            const T* r = v.row(c, static_cast<std::ptrdiff_t>(y));
            for (std::size_t x = 0; x < v.width(); ++x)
                if (!std::isfinite(r[x]))
                    throw std::domain_error("prodeb: " + what + " contains " + (std::isnan(r[x]) ? "NaN" : "an infinite value") +
                                            " at channel " + std::to_string(c) + ", row " + std::to_string(y) + ", column " +
                                            std::to_string(x));
        }
}

/// Largest |a-b| over the interiors (for tests and diagnostics).
template <std::size_t C, class T, class U>
double max_abs_diff(const TensorView<C, T>& a, const TensorView<C, U>& b) {
    double m = 0;
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < a.height(); ++y)
            for (std::size_t x = 0; x < a.width(); ++x) {
                const double d = std::abs(double(a(c, y, x)) - double(b(c, y, x)));
                if (!(d <= m)) m = d;  // NaN propagates as the maximum
            }
    return m;
}

PRODEB_END_NAMESPACE
