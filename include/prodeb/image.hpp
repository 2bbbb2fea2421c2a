// SPDX-License-Identifier: MIT
// prodeb — single-channel images for the imaging side (I/O, forward model, metrics, baselines).
//
// Row-major, contiguous (stride = width), 64-byte aligned heap storage. The network uses the
// halo layout of tensor.hpp; to_tensor/from_tensor convert between the two.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE

template <class T = float>
class BasicImage {
public:
    using value_type = T;
    BasicImage() = default;
    BasicImage(std::size_t h, std::size_t w, T value = T(0)) { resize(h, w, value); }
    explicit BasicImage(Extent e, T value = T(0)) : BasicImage(e.h, e.w, value) {}

    void resize(std::size_t h, std::size_t w, T value = T(0)) {
        if (h == 0 || w == 0) throw std::invalid_argument("prodeb: image size must be non-zero, got " + to_string(Extent{h, w}));
        if (h > (std::size_t(1) << 31) || w > (std::size_t(1) << 31) || h * w > (std::size_t(1) << 34))
            throw std::length_error("prodeb: image " + to_string(Extent{h, w}) + " is too large");
        buf_ = AlignedBuffer<T>(h * w);
        h_ = h;
        w_ = w;
        if (value != T(0)) fill(value);
    }
    void fill(T v) { for (std::size_t i = 0; i < size(); ++i) buf_.data()[i] = v; }

    std::size_t height() const noexcept { return h_; }
    std::size_t width() const noexcept { return w_; }
    Extent extent() const noexcept { return {h_, w_}; }
    std::size_t size() const noexcept { return h_ * w_; }
    bool empty() const noexcept { return size() == 0; }
    T* data() noexcept { return buf_.data(); }
    const T* data() const noexcept { return buf_.data(); }
    T* row(std::size_t y) noexcept { return buf_.data() + y * w_; }
    const T* row(std::size_t y) const noexcept { return buf_.data() + y * w_; }
    T& operator()(std::size_t y, std::size_t x) noexcept { return buf_.data()[y * w_ + x]; }
    const T& operator()(std::size_t y, std::size_t x) const noexcept { return buf_.data()[y * w_ + x]; }
    T& operator[](std::size_t i) noexcept { return buf_.data()[i]; }
    const T& operator[](std::size_t i) const noexcept { return buf_.data()[i]; }

private:
    AlignedBuffer<T> buf_;
    std::size_t h_ = 0, w_ = 0;
};

using Image = BasicImage<float>;

/// Throws std::invalid_argument unless a and b have the same size ("what" names the caller).
template <class A, class B>
void require_same_size(const BasicImage<A>& a, const BasicImage<B>& b, const std::string& what) {
    if (a.height() != b.height() || a.width() != b.width())
        throw std::invalid_argument("prodeb: " + what + ": image sizes differ (" + to_string(a.extent()) + " vs " + to_string(b.extent()) + ")");
}

/// s·img, each pixel computed in double and rounded once to T: the compensation target T' = S·T
/// (DESIGN §5), written once so that the loss, validation, evaluation and the CLI agree to the bit.
template <class T>
BasicImage<T> scaled_target(const BasicImage<T>& img, double s) {
    BasicImage<T> out(img.extent());
    for (std::size_t i = 0; i < img.size(); ++i) out[i] = static_cast<T>(s * static_cast<double>(img[i]));
    return out;
}

/// Throws std::domain_error naming the first non-finite pixel.
template <class T>
void check_finite(const BasicImage<T>& img, const std::string& what) {
    for (std::size_t i = 0; i < img.size(); ++i)
        if (!std::isfinite(img[i]))
            throw std::domain_error("prodeb: " + what + " contains " + (std::isnan(img[i]) ? "NaN" : "an infinite value") + " at row " +
                                    std::to_string(i / img.width()) + ", column " + std::to_string(i % img.width()));
}

/// Image → one-channel tensor (halo layout).
template <class T>
Tensor<1, T> to_tensor(const BasicImage<T>& img) {
    Tensor<1, T> t(img.extent());
    for (std::size_t y = 0; y < img.height(); ++y) std::memcpy(t.view().row(0, static_cast<std::ptrdiff_t>(y)), img.row(y), img.width() * sizeof(T));
    return t;
}

/// One channel of a tensor → image.
template <std::size_t C, class T>
BasicImage<std::remove_const_t<T>> from_tensor(TensorView<C, T> t, std::size_t channel = 0) {
    BasicImage<std::remove_const_t<T>> img(t.extent());
    for (std::size_t y = 0; y < img.height(); ++y)
        std::memcpy(img.row(y), t.row(channel, static_cast<std::ptrdiff_t>(y)), img.width() * sizeof(T));
    return img;
}

PRODEB_END_NAMESPACE
