// SPDX-License-Identifier: MIT
// prodeb — two parallel feature streams [main | sub] and the contract of layers that act on
// both (the building blocks of dual-generator networks such as ProDebNet).
//
// A Streams<M, S, T> is a pair of views of one extent: `main` (M channels) and `sub`
// (S channels). The two need not be adjacent in memory: a skip level writes its kept maps
// into the back slices of its output on each stream. Where a layer reads cat(main, sub) as
// one input (feature injection), the producer placed them adjacently and `joined()` returns
// the single view without a copy.
//
// A stream layer follows the layer contract of layer.hpp with Streams in place of views:
//
//   in_main, in_sub, out_main, out_sub, input_multiple, out_extent(e),
//   backward_needs_input, backward_needs_output, Cache, scalar,
//   forward(x, y, ctx[, input]) const   `input`, when given, is the Lease holding x's memory:
//                                  the layer may give it back as soon as x is dead,
//   forward_train(x, y, cache, ctx),
//   backward(x, y, dy, dx, cache, ctx, mode), zero_grad(), prepare(),
//   for_each_parameter(f, first)   parameters named after the injection they belong to:
//                                  the k-th Inject of a network (k = first + 1, ...) names its
//                                  layers "m<k>" and "s<k>"; `injections` says how many
//                                  Injects a stream layer contains, so a chain derives the
//                                  numbering of its children.
//
// Stream layers are written unbound (Inject<LM, LS>, Pool, Skip<Keep, Body>) and become
// concrete when a chain feeds them (M, S) channels of T after First injections of the network:
// `L::template bind<M, S, T, First>` (First, the numbering's start at compile time, lets a
// channel mismatch name the layer, e.g. m5).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/tensor.hpp"

#include <optional>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <std::size_t M, std::size_t S, class T>
struct Streams {
    TensorView<M, T> main;
    TensorView<S, T> sub;

    Streams() = default;
    Streams(TensorView<M, T> m, TensorView<S, T> s) : main(m), sub(s) {}
    /// A read-only pair from a mutable one.
    template <class U>
        requires(std::is_const_v<T> && std::is_same_v<U, std::remove_const_t<T>>)
    Streams(const Streams<M, S, U>& o) : main(o.main), sub(o.sub) {}
    /// Splits one view of M + S channels into its first M and last S channels.
    static Streams split(const TensorView<M + S, T>& v) {
        if (v.empty()) return {};
        return {v.template channels_view<0, M>(), v.template channels_view<M, S>()};
    }

    Extent extent() const { return main.extent(); }
    bool empty() const { return main.empty(); }
    /// cat(main, sub) as one view when sub's planes directly follow main's.
    std::optional<TensorView<M + S, T>> joined() const {
        if (empty()) return std::nullopt;
        return concat_views<M, S, T>(main, sub);
    }
    /// Main channels [B, B+N) and sub channels [BS, BS+NS).
    template <std::size_t B, std::size_t N, std::size_t BS, std::size_t NS>
    Streams<N, NS, T> slices() const {
        if (empty()) return {};
        return {main.template channels_view<B, N>(), sub.template channels_view<BS, NS>()};
    }
};

template <std::size_t M, std::size_t S, class T>
using ConstStreams = Streams<M, S, const T>;

template <class L>
concept StreamLayer = requires {
    typename L::scalar;
    typename L::Cache;
    { L::in_main } -> std::convertible_to<std::size_t>;
    { L::in_sub } -> std::convertible_to<std::size_t>;
    { L::out_main } -> std::convertible_to<std::size_t>;
    { L::out_sub } -> std::convertible_to<std::size_t>;
    { L::injections } -> std::convertible_to<std::size_t>;
    { L::backward_needs_input } -> std::convertible_to<bool>;
    { L::backward_needs_output } -> std::convertible_to<bool>;
    { L::input_multiple } -> std::convertible_to<std::size_t>;
    { L::out_extent(Extent{}) } -> std::same_as<Extent>;
} && requires(L& l, const L& cl, typename L::Cache& cache, Context<typename L::scalar>& ctx,
              ConstStreams<L::in_main, L::in_sub, typename L::scalar> x, Streams<L::out_main, L::out_sub, typename L::scalar> y,
              ConstStreams<L::out_main, L::out_sub, typename L::scalar> cy, Streams<L::in_main, L::in_sub, typename L::scalar> dx,
              ParameterFn<typename L::scalar> f) {
    cl.forward(x, y, ctx);
    l.forward_train(x, y, cache, ctx);
    l.backward(x, cy, y, dx, cache, ctx, GradMode::overwrite);
    l.for_each_parameter(f, std::size_t{0});
    l.zero_grad();
    l.prepare();
};

/// The concrete stream layer that L becomes when fed (M, S) channels of T after First injections.
template <class L, std::size_t M, std::size_t S, class T, std::size_t First>
using bind_streams_t = typename L::template bind<M, S, T, First>;

/// Prefixes parameter names: visits `layer`'s parameters as "<prefix>.<name>".
template <class T, class Child, class F>
void visit_named(Child& layer, const std::string& prefix, F& f) {
    layer.for_each_parameter([&](ParameterRef<T> p) {
        p.name = prefix + "." + p.name;
        f(p);
    });
}

}  // namespace nn
PRODEB_END_NAMESPACE
