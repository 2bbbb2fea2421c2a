// SPDX-License-Identifier: MIT
// Helpers shared by the image-operator suites (blur, shapes, forward model, scene, baselines):
// reproducible random images from the raw, standard-specified mt19937 output, and a tilted-plane
// scene for the model tests.
// Include it after prodeb's header.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>

namespace test_helpers {

/// Uniform in [0, 1) from the raw mt19937 output (the same numbers on every standard library).
inline float uniform01(std::mt19937& g) { return static_cast<float>(g() >> 8) * (1.0f / 16777216.0f); }

/// An h×w image of values uniform in [lo, hi).
inline prodeb::Image random_image(std::size_t h, std::size_t w, std::uint32_t seed, float lo = 0.0f, float hi = 1.0f) {
    std::mt19937 g(seed);
    prodeb::Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = lo + (hi - lo) * uniform01(g);
    return img;
}

/// A tilted-plane scene for checking a compensation: a textured target T, blur from 0 to 3 px across
/// the image, attenuation from 1 (top) to 1/1.15² (bottom), the observation R = F(T) and the scaled
/// target T' = T/1.15² a compensation is scored against.
struct TiltedPlaneScene {
    prodeb::Image target, sigma, atten;
    prodeb::ForwardModel forward;
    prodeb::Image observed, scaled_target;
};
inline TiltedPlaneScene tilted_plane_scene(std::size_t h = 96, std::size_t w = 128) {
    prodeb::Image t(h, w), sigma(h, w), atten(h, w);
    for (std::size_t r = 0; r < h; ++r)
        for (std::size_t q = 0; q < w; ++q) {
            t(r, q) = 0.5f + 0.45f * float(std::sin(0.37 * double(q)) * std::cos(0.21 * double(r)));
            sigma(r, q) = 3.0f * float(q) / float(w - 1);
            const double ri = 1.0 + 0.15 * double(r) / double(h - 1);
            atten(r, q) = float(1.0 / (ri * ri));
        }
    prodeb::ForwardModel f(sigma, atten);
    prodeb::Image observed = f.apply(t), ts = t;
    for (std::size_t i = 0; i < ts.size(); ++i) ts[i] *= float(1.0 / (1.15 * 1.15));
    return {std::move(t), std::move(sigma), std::move(atten), std::move(f), std::move(observed), std::move(ts)};
}

/// max |a[i] − b[i]| in double over two sequences (images, std::vector<double>); infinity when their
/// sizes differ (or, for two images, their extents: a transposed image has the same size), and NaN
/// when any difference is NaN, so that a CHECK against a tolerance fails.
template <class A, class B>
double max_abs_diff(const A& a, const B& b) {
    if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
    if constexpr (requires { a.extent() == b.extent(); })
        if (!(a.extent() == b.extent())) return std::numeric_limits<double>::infinity();
    double m = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const double d = std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
        if (std::isnan(d)) return d;
        m = std::max(m, d);
    }
    return m;
}

/// A float forward model (ForwardModel, SurfaceScene, ...) used on double images, for gradient
/// checks in double: inputs rounded to float, outputs widened.
template <class Model>
struct InDouble {
    const Model& model;
    void apply(const prodeb::BasicImage<double>& x, prodeb::BasicImage<double>& out) const { run(x, out, false); }
    void adjoint(const prodeb::BasicImage<double>& x, prodeb::BasicImage<double>& out) const { run(x, out, true); }
    void run(const prodeb::BasicImage<double>& x, prodeb::BasicImage<double>& out, bool adj) const {
        prodeb::Image xf(x.height(), x.width());
        for (std::size_t i = 0; i < x.size(); ++i) xf[i] = static_cast<float>(x[i]);
        const prodeb::Image y = adj ? model.adjoint(xf) : model.apply(xf);
        out = prodeb::BasicImage<double>(x.height(), x.width());
        for (std::size_t i = 0; i < y.size(); ++i) out[i] = y[i];
    }
};

}  // namespace test_helpers
