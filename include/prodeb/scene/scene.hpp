// SPDX-License-Identifier: MIT
// prodeb — a scene as a type: the stages it lists, applied in order (docs/design.md §1, §3).
//
//     Scene<Defocus, Attenuation> s;                       // F p = a ⊙ (A p), as ForwardModel
//     s.set_from_depth(depth, h);                          // σ-map and a from D and h
//     Scene<Defocus, Subsurface, Attenuation, Noise> r;    // + scattering and camera noise
//     TrainingScene<Defocus, Attenuation, Misregistration, Noise> t;   // training only
//
// A stage that is not listed is not compiled in and costs nothing; a listed stage whose run-time
// parameters make it the identity (σ = 0 everywhere, a = 1, f = 0, no shift, σn = 0) is skipped.
// Stages are listed (a compile-time check) and applied in StageOrder: defocus, subsurface,
// attenuation, misregistration, noise — see stage_traits.hpp for why.
//
//   apply(x)          every stage: the camera's view R (noise included);
//   apply_linear(x)   the linear stages (everything but noise), adjoint(u) its exact adjoint;
//   apply_model(x)    F: the linear stages that model the surface, without the observation-only
//                     misregistration; adjoint_model(u) = Fᵀ. This is the F of the training loss and
//                     of compensation. Without Misregistration it equals apply_linear.
//
// Misregistration is training-only: listing it in a Scene is a compile error; a TrainingScene
// (used by the scene sampler) may. A defocus stage followed by an active attenuation stage runs as
// one fused pass (SpatialBlur::apply_and_scale), exactly as ForwardModel does.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/stage_traits.hpp"
#include "prodeb/scene/stages.hpp"

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

enum class SceneUse { deployment, training };

namespace detail {
template <class... S>
constexpr bool stages_in_order() {
    constexpr int order[] = {-1, static_cast<int>(S::order)...};
    for (std::size_t i = 1; i < sizeof(order) / sizeof(order[0]); ++i)
        if (order[i] <= order[i - 1]) return false;
    return true;
}
template <class T>
struct is_defocus_stage : std::false_type {};
template <class B>
struct is_defocus_stage<BasicDefocus<B>> : std::true_type {};

enum class ScenePart { all, linear, model };
template <class S, ScenePart P>
inline constexpr bool stage_in_part = P == ScenePart::all || (S::linear && (P == ScenePart::linear || !S::observation_only));
}  // namespace detail

template <SceneUse Use, class... Stages>
class BasicScene {
    static_assert((SceneStage<Stages> && ...), "prodeb: every Scene stage must satisfy SceneStage (see prodeb/scene/stage_traits.hpp)");
    static_assert(detail::stages_in_order<Stages...>(),
                  "prodeb: a Scene lists its stages in the order Defocus, Subsurface, Attenuation, Misregistration, Noise, each at most once");
    static_assert(Use == SceneUse::training || !(Stages::training_only || ...),
                  "prodeb: Misregistration is a training-only stage: list it in a TrainingScene<...>, not a Scene<...>");

    using Part = detail::ScenePart;

public:
    static constexpr SceneUse use = Use;
    static constexpr std::size_t stage_count = sizeof...(Stages);
    template <class S>
    static constexpr bool has = (std::is_same_v<S, Stages> || ...);

    BasicScene() = default;
    explicit BasicScene(Stages... stages) : stages_(std::move(stages)...) {}

    template <class S>
    S& stage() {
        static_assert(has<S>, "prodeb: this Scene does not list that stage");
        return std::get<S>(stages_);
    }
    template <class S>
    const S& stage() const {
        static_assert(has<S>, "prodeb: this Scene does not list that stage");
        return std::get<S>(stages_);
    }

    /// Sets every stage whose parameters come from the depth map: Defocus (σ from D and h) and
    /// Attenuation (a from D). D and h in [0, 255]; see maps.hpp for the checks.
    void set_from_depth(const Image& depth, double focus_h, const SceneParams& p = {}) {
        std::apply(
            [&](auto&... s) {
                ([&](auto& st) {
                    if constexpr (requires { st.set_from_depth(depth, focus_h, p); }) st.set_from_depth(depth, focus_h, p);
                }(s),
                 ...);
            },
            stages_);
    }

    /// Names of the stages that run (those whose parameters are not the identity), in order.
    std::vector<std::string_view> active_stages() const {
        std::vector<std::string_view> names;
        std::apply([&](const auto&... s) { ((s.is_identity() ? void() : names.push_back(s.name)), ...); }, stages_);
        return names;
    }
    /// True when every stage is the identity (apply copies its input).
    bool is_identity() const {
        return std::apply([](const auto&... s) { return (s.is_identity() && ...); }, stages_);
    }

    /// out = R: every stage in order (noise included). out may be x itself.
    void apply(const Image& x, Image& out) const { forward<Part::all>(x, out, "Scene::apply"); }
    /// out = the linear stages in order (all but noise). out may be x itself.
    void apply_linear(const Image& x, Image& out) const { forward<Part::linear>(x, out, "Scene::apply_linear"); }
    /// out = the exact adjoint of apply_linear. out may be u itself.
    void adjoint(const Image& u, Image& out) const { backward<Part::linear>(u, out, "Scene::adjoint"); }
    /// out = F x: apply_linear without the observation-only stages (misregistration).
    void apply_model(const Image& x, Image& out) const { forward<Part::model>(x, out, "Scene::apply_model"); }
    /// out = Fᵀ u, the exact adjoint of apply_model.
    void adjoint_model(const Image& u, Image& out) const { backward<Part::model>(u, out, "Scene::adjoint_model"); }

    Image apply(const Image& x) const { Image out; apply(x, out); return out; }
    Image apply_linear(const Image& x) const { Image out; apply_linear(x, out); return out; }
    Image adjoint(const Image& u) const { Image out; adjoint(u, out); return out; }
    Image apply_model(const Image& x) const { Image out; apply_model(x, out); return out; }
    Image adjoint_model(const Image& u) const { Image out; adjoint_model(u, out); return out; }

private:
    template <std::size_t I>
    using nth = std::tuple_element_t<I, std::tuple<Stages...>>;

    // Every configured stage must have the input's size; the input must be finite.
    void check_input(const Image& x, const char* what) const {
        if (x.empty()) throw std::invalid_argument(std::string("prodeb: ") + what + ": the input image is empty");
        std::apply(
            [&](const auto&... s) {
                ([&](const auto& st) {
                    const std::optional<Extent> e = st.extent();
                    if (e && *e != x.extent())
                        throw std::invalid_argument(std::string("prodeb: ") + what + ": the input is " + to_string(x.extent()) + " but the " +
                                                    std::string(st.name) + " stage is set up for " + to_string(*e));
                }(s),
                 ...);
            },
            stages_);
        check_finite(x, std::string(what) + " input");
    }

    template <Part P>
    void forward(const Image& x, Image& out, const char* what) const {
        check_input(x, what);
        const Image* src = &x;
        bool fused = false;
        [&]<std::size_t... I>(std::index_sequence<I...>) { (forward_step<P, I>(src, out, fused), ...); }(std::index_sequence_for<Stages...>{});
        if (src == &x) detail::copy_image(x, out);  // nothing ran
    }

    template <Part P, std::size_t I>
    void forward_step(const Image*& src, Image& out, bool& fused) const {
        using S = nth<I>;
        if constexpr (detail::stage_in_part<S, P>) {
            if (fused) {  // already applied together with the stage before
                fused = false;
                return;
            }
            const S& s = std::get<I>(stages_);
            if (s.is_identity()) return;
            if constexpr (I + 1 < stage_count) {
                if constexpr (detail::is_defocus_stage<S>::value && std::is_same_v<nth<I + 1>, Attenuation> && detail::stage_in_part<Attenuation, P>) {
                    const Attenuation& a = std::get<I + 1>(stages_);
                    if (!a.is_identity()) {
                        s.apply_scaled(*src, a.map(), out);
                        src = &out;
                        fused = true;
                        return;
                    }
                }
            }
            s.apply(*src, out);
            src = &out;
        }
    }

    template <Part P>
    void backward(const Image& u, Image& out, const char* what) const {
        check_input(u, what);
        const Image* src = &u;
        bool fused = false;
        [&]<std::size_t... I>(std::index_sequence<I...>) {
            (backward_step<P, stage_count - 1 - I>(src, out, fused), ...);
        }(std::index_sequence_for<Stages...>{});
        if (src == &u) detail::copy_image(u, out);
    }

    template <Part P, std::size_t I>
    void backward_step(const Image*& src, Image& out, bool& fused) const {
        using S = nth<I>;
        if constexpr (detail::stage_in_part<S, P>) {
            static_assert(S::linear);
            if (fused) {
                fused = false;
                return;
            }
            const S& s = std::get<I>(stages_);
            if (s.is_identity()) return;
            if constexpr (I > 0) {
                if constexpr (std::is_same_v<S, Attenuation> && detail::is_defocus_stage<nth<I - 1>>::value) {
                    const auto& d = std::get<I - 1>(stages_);
                    if (!d.is_identity()) {
                        d.scaled_adjoint(*src, s.map(), out);
                        src = &out;
                        fused = true;
                        return;
                    }
                }
            }
            s.adjoint(*src, out);
            src = &out;
        }
    }

    std::tuple<Stages...> stages_;
};

/// A scene for deployment, evaluation and the CLI (no training-only stages).
template <class... Stages>
using Scene = BasicScene<SceneUse::deployment, Stages...>;
/// A scene that may list training-only stages (Misregistration): what the scene sampler draws.
template <class... Stages>
using TrainingScene = BasicScene<SceneUse::training, Stages...>;

PRODEB_END_NAMESPACE
