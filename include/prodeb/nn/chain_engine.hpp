// SPDX-License-Identifier: MIT
// prodeb — the recursion that every chain of layers shares (Sequential, the two-stream Chain).
//
// Forward: layer I runs on the map layer I−1 wrote, which is borrowed from the Context and given
// back once layer I is done (at most two maps of the chain alive at once), or, in a training
// forward, kept in the Cache when layer I needs its output or layer I+1 its input for backward.
// Backward follows from the type: layer N−1, …, 0, each given what it declared it needs, the
// gradient between layers borrowed from the Context for as long as it is alive.
//
// A Policy says what passes between the layers of its chain:
//   map_channels<L> / in_map_channels<L>   the channels of the map after / before layer L;
//   out<L>(view) / in<L>(view)             what layer L writes / takes as that map (the view itself,
//                                          or its split into two streams), for T or const T;
//   forward(l, x, y, ctx, lease)           runs l.forward (a stream chain hands the lease of x on,
//                                          so that a skip can give it back early).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/tensor.hpp"

#include <cstddef>
#include <tuple>
#include <utility>

PRODEB_BEGIN_NAMESPACE
namespace nn::detail {

template <class Policy, class Layers, class T>
struct ChainEngine {
    static constexpr std::size_t N = std::tuple_size_v<Layers>;
    template <std::size_t I>
    using L = std::tuple_element_t<I, Layers>;
    using Lease = typename Context<T>::Lease;
    /// Channels of the map after layer I, and what layer I writes there / reads from it.
    template <std::size_t I>
    static constexpr std::size_t C = Policy::template map_channels<L<I>>;
    template <std::size_t I>
    using Out = decltype(Policy::template out<L<I>>(TensorView<C<I>, T>{}));
    template <std::size_t I>
    using ConstOut = decltype(Policy::template out<L<I>>(TensorView<C<I>, const T>{}));
    template <std::size_t I>
    using ConstIn = decltype(Policy::template in<L<I>>(TensorView<Policy::template in_map_channels<L<I>>, const T>{}));
    template <std::size_t I>
    using InGrad = decltype(Policy::template in<L<I>>(TensorView<Policy::template in_map_channels<L<I>>, T>{}));

    /// Whether the training forward keeps the output of layer I (I < N-1).
    template <std::size_t I>
    static constexpr bool keeps_activation = L<I>::backward_needs_output || L<I + 1>::backward_needs_input;
    /// Extent of the output of layer I-1 (I = 0: the input).
    template <std::size_t I>
    static constexpr Extent extent_after(Extent e) {
        if constexpr (I == 0) return e;
        else return L<I - 1>::out_extent(extent_after<I - 1>(e));
    }

    template <class Seq>
    struct storage;
    template <std::size_t... I>
    struct storage<std::index_sequence<I...>> {
        using acts = std::tuple<Tensor<C<I>, T>...>;
        using children = std::tuple<typename L<I>::Cache...>;
        using maps = std::tuple<typename Context<T>::template Map<C<I>>...>;
    };
    /// The maps a training forward may keep (after layers 0 … N−2), the same as Context maps, and
    /// the layers' caches.
    using Acts = typename storage<std::make_index_sequence<N - 1>>::acts;
    using Maps = typename storage<std::make_index_sequence<N - 1>>::maps;
    using Children = typename storage<std::make_index_sequence<N>>::children;
    template <std::size_t I>
    static ConstOut<I> const_out(const TensorView<C<I>, T>& v) {
        return Policy::template out<L<I>>(TensorView<C<I>, const T>(v));
    }

    /// Runs layer I on x (whose memory `held` owns) and the layers after it.
    template <std::size_t I, class In, class Y>
    static void forward_from(const Layers& layers, In x, Lease held, Y y, Context<T>& ctx) {
        if constexpr (I == N - 1) {
            Policy::forward(std::get<I>(layers), x, y, ctx, std::move(held));
        } else {
            auto out = ctx.template map<C<I>>(L<I>::out_extent(x.extent()));
            Policy::forward(std::get<I>(layers), x, Policy::template out<L<I>>(out.view), ctx, std::move(held));
            held.reset();
            forward_from<I + 1>(layers, const_out<I>(out.view), std::move(out.lease), y, ctx);
        }
    }
    template <std::size_t I, class In, class Y, class Cache>
    static void train_from(Layers& layers, In x, Lease held, Y y, Cache& c, Context<T>& ctx) {
        if constexpr (I == N - 1) {
            std::get<I>(layers).forward_train(x, y, std::get<I>(c.children), ctx);
        } else {
            const Extent e = L<I>::out_extent(x.extent());
            typename Context<T>::template Map<C<I>> out;
            if constexpr (keeps_activation<I>) {
                auto& t = std::get<I>(c.acts);
                if (!(t.extent() == e)) t.resize(e);
                out.view = t.view();
            } else {
                out = ctx.template map<C<I>>(e);
            }
            std::get<I>(layers).forward_train(x, Policy::template out<L<I>>(out.view), std::get<I>(c.children), ctx);
            held.reset();
            train_from<I + 1>(layers, const_out<I>(out.view), std::move(out.lease), y, c, ctx);
        }
    }
    /// Input of layer I as the training forward kept it (empty if it did not).
    template <std::size_t I, class Cache>
    static ConstIn<I> kept_input(ConstIn<0> x, Cache& c) {
        if constexpr (I == 0) return x;
        else if constexpr (keeps_activation<I - 1>) return const_out<I - 1>(std::get<I - 1>(c.acts).view());
        else return {};
    }
    /// Backward of layer I given dy (whose memory `held` owns), then of the layers before it.
    template <std::size_t I, class Cache>
    static void backward_from(Layers& layers, ConstIn<0> x, ConstOut<N - 1> y, Out<I> dy, Lease held, InGrad<0> dx, Cache& c,
                              Context<T>& ctx, GradMode mode) {
        ConstOut<I> yI;
        if constexpr (I == N - 1) yI = y;
        else if constexpr (keeps_activation<I>) yI = const_out<I>(std::get<I>(c.acts).view());
        const auto xI = kept_input<I>(x, c);
        if constexpr (I == 0) {
            std::get<0>(layers).backward(xI, yI, dy, dx, std::get<0>(c.children), ctx, mode);
        } else {
            auto g = ctx.template map<Policy::template in_map_channels<L<I>>>(extent_after<I>(x.extent()));
            const auto gs = Policy::template in<L<I>>(g.view);
            std::get<I>(layers).backward(xI, yI, dy, gs, std::get<I>(c.children), ctx, GradMode::overwrite);
            held.reset();
            backward_from<I - 1>(layers, x, y, gs, std::move(g.lease), dx, c, ctx, mode);
        }
    }
};

}  // namespace nn::detail
PRODEB_END_NAMESPACE
