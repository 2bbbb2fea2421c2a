// SPDX-License-Identifier: MIT
// prodeb — what a scene stage is (docs/design.md §3 "each an optional stage").
//
// A stage is a type with run-time parameters that transforms an image in place or out of place:
//
//     static constexpr std::string_view name;       // for messages and active_stages()
//     static constexpr StageOrder order;            // its place in a scene (below)
//     static constexpr bool linear;                 // has an exact adjoint(in, out)
//     static constexpr bool observation_only;       // perturbs what the camera records, not F
//     static constexpr bool training_only;          // only a TrainingScene may list it
//     bool is_identity() const;                     // parameters make it the identity: skipped
//     std::optional<Extent> extent() const;         // the size it is set up for (nullopt: any)
//     void apply(const Image& in, Image& out) const;        // out may be in itself
//     void adjoint(const Image& in, Image& out) const;      // linear stages only
//
// A scene checks its input once (finite, and the size of every stage that has an extent), so the
// cheap stages (attenuation, shift, noise) do not check it again; the blurs do.
//
// Scenes list their stages in StageOrder, the order light meets them: the projector's defocus,
// scattering under the surface, the inverse-square attenuation (docs/design.md §3 F = a ⊙ (A p), the
// uniform scattering kernel joining the blur), then what happens between surface and sensor:
// projector–camera misregistration and sensor noise.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <concepts>
#include <cstring>
#include <optional>
#include <string_view>

PRODEB_BEGIN_NAMESPACE

enum class StageOrder : int { defocus = 0, subsurface = 1, attenuation = 2, misregistration = 3, noise = 4 };

template <class S>
concept SceneStage = requires(const S& s, const Image& in, Image& out) {
    { S::name } -> std::convertible_to<std::string_view>;
    { S::order } -> std::convertible_to<StageOrder>;
    { S::linear } -> std::convertible_to<bool>;
    { S::observation_only } -> std::convertible_to<bool>;
    { S::training_only } -> std::convertible_to<bool>;
    { s.is_identity() } -> std::same_as<bool>;
    { s.extent() } -> std::same_as<std::optional<Extent>>;
    s.apply(in, out);
} && (!S::linear || requires(const S& s, const Image& in, Image& out) { s.adjoint(in, out); });

namespace detail {
/// Makes out an image of extent e (keeps its buffer when it has that size already).
inline void ensure_stage_extent(Image& out, Extent e) {
    if (out.height() != e.h || out.width() != e.w) out.resize(e.h, e.w);
}
/// out = in, reusing out's buffer when it has the size already (no allocation, no page faults).
inline void copy_image(const Image& in, Image& out) {
    if (&out == &in) return;
    ensure_stage_extent(out, in.extent());
    std::memcpy(out.data(), in.data(), in.size() * sizeof(float));
}
/// `in`, or when out is in itself a copy of it in a per-thread buffer kept between calls (one
/// per Tag, the calling stage type), so an out-of-place stage can run in place without
/// allocating a fresh image each time (fresh pages cost more than a copy).
template <class Tag>
const Image& unaliased_input(const Image& in, const Image& out) {
    if (&in != &out) return in;
    thread_local Image copy;
    copy_image(in, copy);
    return copy;
}
}  // namespace detail

PRODEB_END_NAMESPACE
