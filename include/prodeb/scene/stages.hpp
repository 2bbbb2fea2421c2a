// SPDX-License-Identifier: MIT
// prodeb — the stages a scene is composed from (docs/design.md §3; the stage contract: stage_traits.hpp).
//
//   Defocus          A, the spatially varying blur of a σ-map, exact (ShapedSpatialBlur: the
//                    Gaussian SpatialBlur by default, or another PSF shape, blur_shape.hpp);
//   FastDefocus      the same with the K-level FastSpatialBlur (an option for training);
//   Subsurface       uniform scattering, a heavy-tailed invariant kernel (subsurface.hpp);
//   Attenuation      a ⊙ x, a = 1/Ri² (inverse-square law);
//   Misregistration  a small sub-pixel shift, training only (misregistration.hpp);
//   Noise            + σn·N(0,1), σn a scalar or a per-pixel map (not linear).
//
// A default-constructed stage is the identity (no σ-map, no attenuation map, f = 0, no shift,
// σn = 0); a scene skips a stage whose parameters make it the identity.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/blur_exact.hpp"
#include "prodeb/scene/blur_fast.hpp"
#include "prodeb/scene/blur_shape.hpp"
#include "prodeb/scene/blur_shaped.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/misregistration.hpp"
#include "prodeb/scene/noise.hpp"
#include "prodeb/scene/stage_traits.hpp"
#include "prodeb/scene/subsurface.hpp"
#include "prodeb/simd.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

PRODEB_BEGIN_NAMESPACE

namespace detail {
/// What a defocus stage's blur needs besides the σ-map: nothing for the Gaussian SpatialBlur.
template <class Blur>
struct DefocusOptions {};
/// The exact blur of any shape: the PSF shape (default Gaussian).
template <>
struct DefocusOptions<ShapedSpatialBlur> {
    BlurShape shape{};
};
/// The fast blur's level count K (docs/design.md §3: an option for training; error vs K in blur_fast.hpp).
template <>
struct DefocusOptions<FastSpatialBlur> {
    int levels = 8;
};
}  // namespace detail

/// Defocus for a blur operator type with SpatialBlur's interface (SpatialBlur, FastSpatialBlur).
template <class Blur>
class BasicDefocus {
public:
    static constexpr std::string_view name = "defocus";
    static constexpr StageOrder order = StageOrder::defocus;
    static constexpr bool linear = true;
    static constexpr bool observation_only = false;
    static constexpr bool training_only = false;
    using Options = detail::DefocusOptions<Blur>;

    BasicDefocus() = default;
    explicit BasicDefocus(Options o) : options_(o) {}
    explicit BasicDefocus(Image sigma, Options o = {}) : options_(o) { set_sigma(std::move(sigma)); }

    /// Options for the blurs built from now on (Defocus: the PSF shape; FastDefocus: the level count).
    void set_options(Options o) { options_ = o; }
    const Options& options() const noexcept { return options_; }

    /// Builds the blur of a σ-map in pixels (checked by the blur: std::domain_error for NaN, Inf,
    /// negative or too large σ).
    void set_sigma(Image sigma) {
        if constexpr (std::is_same_v<Blur, FastSpatialBlur>) blur_.emplace(sigma, options_.levels);
        else if constexpr (std::is_same_v<Blur, ShapedSpatialBlur>) blur_.emplace(sigma, options_.shape);
        else blur_.emplace(sigma);
        sigma_ = std::move(sigma);
    }
    /// σ = (blur_gain/255)·|D − h| (sigma_map_from_depth).
    void set_from_depth(const Image& depth, double focus_h, const SceneParams& p) { set_sigma(sigma_map_from_depth(depth, focus_h, p)); }
    /// Back to the identity.
    void clear() {
        blur_.reset();
        sigma_ = Image();
    }

    /// The σ-map (empty when none is set).
    const Image& sigma() const noexcept { return sigma_; }
    /// The blur operator, nullptr when none is set.
    const Blur* blur() const noexcept { return blur_ ? &*blur_ : nullptr; }

    bool is_identity() const noexcept { return !blur_ || blur_->is_identity(); }
    std::optional<Extent> extent() const {
        if (!blur_) return std::nullopt;
        return blur_->extent();
    }

    /// out = A in (in copied when no blur is set). out may be in itself.
    void apply(const Image& in, Image& out) const {
        if (blur_) blur_->apply(in, out);
        else detail::copy_image(in, out);
    }
    /// out = Aᵀ in.
    void adjoint(const Image& in, Image& out) const {
        if (blur_) blur_->adjoint(in, out);
        else detail::copy_image(in, out);
    }
    /// out = scale ⊙ (A in) in one pass (a following attenuation stage); requires a blur.
    void apply_scaled(const Image& in, const Image& scale, Image& out) const { required().apply_and_scale(in, scale, out); }
    /// out = Aᵀ (scale ⊙ in) in one pass; requires a blur.
    void scaled_adjoint(const Image& in, const Image& scale, Image& out) const { required().scale_and_adjoint(in, scale, out); }

private:
    const Blur& required() const {
        if (!blur_) throw std::logic_error("prodeb: Defocus: no sigma map is set");
        return *blur_;
    }
    Options options_{};
    Image sigma_;
    std::optional<Blur> blur_;
};

/// Defocus with the exact blur (the reference, docs/design.md §3), Gaussian unless options().shape
/// says otherwise.
using Defocus = BasicDefocus<ShapedSpatialBlur>;
/// Defocus with the K-level approximation (K = options().levels, default 8).
using FastDefocus = BasicDefocus<FastSpatialBlur>;

/// out = a ⊙ in, a = 1/Ri² per pixel. Self-adjoint.
class Attenuation {
public:
    static constexpr std::string_view name = "attenuation";
    static constexpr StageOrder order = StageOrder::attenuation;
    static constexpr bool linear = true;
    static constexpr bool observation_only = false;
    static constexpr bool training_only = false;

    Attenuation() = default;
    explicit Attenuation(Image a) { set(std::move(a)); }

    /// The factor map; throws std::invalid_argument when empty, std::domain_error unless every
    /// value is finite and > 0.
    void set(Image a) {
        if (a.empty()) throw std::invalid_argument("prodeb: Attenuation: the attenuation map is empty");
        check_finite(a, "Attenuation: attenuation map");
        bool ones = true;
        for (std::size_t i = 0; i < a.size(); ++i) {
            if (!(a[i] > 0.0f))
                throw std::domain_error("prodeb: Attenuation: attenuation map value " + std::to_string(a[i]) + " at " +
                                        detail::pixel_position(i, a.width()) + " must be > 0");
            ones = ones && a[i] == 1.0f;
        }
        a_ = std::move(a);
        identity_ = ones;
    }
    /// a = 1/Ri², Ri = λi·D/255 + α (attenuation_from_depth); the focus plays no part.
    void set_from_depth(const Image& depth, double /*focus_h*/, const SceneParams& p) { set(attenuation_from_depth(depth, p)); }
    void clear() {
        a_ = Image();
        identity_ = true;
    }
    /// The factor map (empty when none is set).
    const Image& map() const noexcept { return a_; }

    bool is_identity() const noexcept { return identity_; }
    std::optional<Extent> extent() const {
        if (a_.empty()) return std::nullopt;
        return a_.extent();
    }

    void apply(const Image& in, Image& out) const {
        if (a_.empty()) {
            detail::copy_image(in, out);
            return;
        }
        detail::require_extent(in, a_.extent(), "Attenuation input");
        detail::ensure_stage_extent(out, a_.extent());
        constexpr std::size_t L = simd::width<float>;
        const std::size_t n = in.size();
        const float* x = in.data();
        const float* a = a_.data();
        float* o = out.data();
        // Chunks of whole vectors, so each element is computed the same way whatever the split.
        const std::size_t chunks = (n + 4095) / 4096;
        parallel_for(chunks, [&](std::size_t b, std::size_t e) {
            const std::size_t lo = b * 4096, hi = std::min(n, e * 4096);
            std::size_t k = lo;
            for (; k + L <= hi; k += L) simd::store(o + k, simd::load(x + k) * simd::load(a + k));
            for (; k < hi; ++k) o[k] = x[k] * a[k];
        });
    }
    void adjoint(const Image& in, Image& out) const { apply(in, out); }
    Image apply(const Image& in) const { Image out; apply(in, out); return out; }

private:
    Image a_;
    bool identity_ = true;
};

/// out = in + σn·N(0,1) per pixel (add_gaussian_noise: counter-based, reproducible from the seed,
/// independent of the thread count). Results are not clipped.
class Noise {
public:
    static constexpr std::string_view name = "noise";
    static constexpr StageOrder order = StageOrder::noise;
    static constexpr bool linear = false;
    static constexpr bool observation_only = true;
    static constexpr bool training_only = false;

    Noise() = default;
    Noise(double sigma_n, std::uint64_t seed) { set(sigma_n, seed); }
    Noise(Image sigma_n_map, std::uint64_t seed) { set(std::move(sigma_n_map), seed); }

    /// Scalar σn (finite, ≥ 0; else std::invalid_argument).
    void set(double sigma_n, std::uint64_t seed) {
        if (!std::isfinite(sigma_n) || sigma_n < 0.0)
            throw std::invalid_argument("prodeb: Noise: noise sigma " + std::to_string(sigma_n) + " must be finite and >= 0");
        sigma_ = sigma_n;
        map_ = Image();
        seed_ = seed;
        identity_ = sigma_n == 0.0;
    }
    /// Per-pixel σn (finite, ≥ 0; else std::domain_error; empty: std::invalid_argument).
    void set(Image sigma_n_map, std::uint64_t seed) {
        if (sigma_n_map.empty()) throw std::invalid_argument("prodeb: Noise: the noise sigma map is empty");
        check_finite(sigma_n_map, "Noise: noise sigma map");
        bool zero = true;
        for (std::size_t i = 0; i < sigma_n_map.size(); ++i) {
            if (sigma_n_map[i] < 0.0f)
                throw std::domain_error("prodeb: Noise: noise sigma map value " + std::to_string(sigma_n_map[i]) + " at " +
                                        detail::pixel_position(i, sigma_n_map.width()) + " is negative");
            zero = zero && sigma_n_map[i] == 0.0f;
        }
        map_ = std::move(sigma_n_map);
        sigma_ = 0.0;
        seed_ = seed;
        identity_ = zero;
    }

    bool per_pixel() const noexcept { return !map_.empty(); }
    double sigma() const noexcept { return sigma_; }
    const Image& sigma_map() const noexcept { return map_; }
    std::uint64_t seed() const noexcept { return seed_; }

    bool is_identity() const noexcept { return identity_; }
    std::optional<Extent> extent() const {
        if (map_.empty()) return std::nullopt;
        return map_.extent();
    }

    void apply(const Image& in, Image& out) const {
        detail::copy_image(in, out);
        if (identity_) return;
        if (map_.empty()) add_gaussian_noise(out, sigma_, seed_);
        else add_gaussian_noise(out, map_, seed_);
    }
    Image apply(const Image& in) const { Image out; apply(in, out); return out; }

private:
    double sigma_ = 0.0;
    Image map_;
    std::uint64_t seed_ = 0;
    bool identity_ = true;
};

PRODEB_END_NAMESPACE
