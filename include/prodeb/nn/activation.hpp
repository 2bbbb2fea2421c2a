// SPDX-License-Identifier: MIT
// prodeb — activation policies, fusable into a layer's epilogue.
//
// Each policy gives the vector and scalar function and its derivative expressed through
// the *output* y (so backward needs y, not the pre-activation): `gradient(y, dy)` is
// dy ⊙ act'(y) on vectors, `derivative_from_output(y)` is act'(y) on scalars.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/simd.hpp"

#include <cmath>

PRODEB_BEGIN_NAMESPACE
namespace nn {
namespace act {

struct Identity {
    static constexpr const char* name = "identity";
    static constexpr bool needs_output = false;
    template <class V>
    static V apply(const V& v) { return v; }
    template <class T>
    static T apply_scalar(T v) { return v; }
    template <class T>
    static T derivative_from_output(T) { return T(1); }
    template <class V>
    static V gradient(const V&, const V& dy) { return dy; }
};

struct ReLU {
    static constexpr const char* name = "relu";
    static constexpr bool needs_output = true;
    template <class V>
    static V apply(const V& v) { return simd::relu(v); }
    template <class T>
    static T apply_scalar(T v) { return v > T(0) ? v : T(0); }
    template <class T>
    static T derivative_from_output(T y) { return y > T(0) ? T(1) : T(0); }
    template <class V>
    static V gradient(const V& y, const V& dy) { return simd::keep_where_positive(y, dy); }
};

struct Sigmoid {
    static constexpr const char* name = "sigmoid";
    static constexpr bool needs_output = true;
    template <class V>
    static V apply(const V& v) { return simd::sigmoid(v); }
    template <class T>
    static T apply_scalar(T v) { return T(1) / (T(1) + std::exp(-v)); }
    template <class T>
    static T derivative_from_output(T y) { return y * (T(1) - y); }
    template <class V>
    static V gradient(const V& y, const V& dy) { return dy * (y - y * y); }
};

template <class A>
concept Activation = requires(float f) {
    { A::name } -> std::convertible_to<const char*>;
    { A::needs_output } -> std::convertible_to<bool>;
    { A::apply_scalar(f) } -> std::same_as<float>;
    { A::derivative_from_output(f) } -> std::same_as<float>;
};

}  // namespace act
}  // namespace nn
PRODEB_END_NAMESPACE
