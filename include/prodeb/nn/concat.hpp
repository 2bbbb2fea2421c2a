// SPDX-License-Identifier: MIT
// prodeb — Concat<A, B>: runs two branches on the same input and concatenates their outputs
// along channels, A first (docs/design.md §2's cat(a, b)).
//
// No copy: each branch writes straight into its channel range of the output, and in backward
// the second branch adds its input gradient into the first's (GradMode::accumulate), so
// there is no temporary either. The U-Net skip connection cat(up(...), skip) is
// Concat<Sequential<MaxPool2, ..., UpConv2<...>>, Identity>.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/tensor.hpp"

#include <numeric>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <class A, class B>
class ConcatOf {
    static_assert(A::in_channels == B::in_channels, "prodeb: Concat branches must take the same input channel count");
    static_assert(std::is_same_v<typename A::scalar, typename B::scalar>, "prodeb: Concat branches must use one scalar type");

public:
    using scalar = typename A::scalar;
    using T = scalar;
    static constexpr std::size_t in_channels = A::in_channels;
    static constexpr std::size_t out_channels = A::out_channels + B::out_channels;
    static constexpr bool backward_needs_input = A::backward_needs_input || B::backward_needs_input;
    static constexpr bool backward_needs_output = A::backward_needs_output || B::backward_needs_output;
    static constexpr std::size_t input_multiple = std::lcm(A::input_multiple, B::input_multiple);
    static constexpr Extent out_extent(Extent e) {
        const Extent a = A::out_extent(e), b = B::out_extent(e);
        if (!(a == b)) throw std::invalid_argument("prodeb: Concat branches produce different sizes");
        return a;
    }
    struct Cache {
        typename A::Cache a;
        typename B::Cache b;
    };
    static constexpr std::size_t CA = A::out_channels, CB = B::out_channels;

    A& first() { return a_; }
    B& second() { return b_; }

    void forward(ConstView<in_channels, T> x, TensorView<out_channels, T> y, Context<T>& ctx) const {
        require_extent(y, out_extent(x.extent()), "Concat output");
        a_.forward(x, y.template channels_view<0, CA>(), ctx);
        b_.forward(x, y.template channels_view<CA, CB>(), ctx);
    }
    void forward_train(ConstView<in_channels, T> x, TensorView<out_channels, T> y, Cache& c, Context<T>& ctx) {
        require_extent(y, out_extent(x.extent()), "Concat output");
        a_.forward_train(x, y.template channels_view<0, CA>(), c.a, ctx);
        b_.forward_train(x, y.template channels_view<CA, CB>(), c.b, ctx);
    }
    void backward(ConstView<in_channels, T> x, ConstView<out_channels, T> y, TensorView<out_channels, T> dy,
                  TensorView<in_channels, T> dx, Cache& c, Context<T>& ctx, GradMode mode) {
        ConstView<CA, T> ya;
        ConstView<CB, T> yb;
        if (!y.empty()) {
            ya = y.template channels_view<0, CA>();
            yb = y.template channels_view<CA, CB>();
        }
        a_.backward(x, ya, dy.template channels_view<0, CA>(), dx, c.a, ctx, mode);
        b_.backward(x, yb, dy.template channels_view<CA, CB>(), dx, c.b, ctx, GradMode::accumulate);
    }
    template <class F>
    void for_each_parameter(F&& f) {
        a_.for_each_parameter([&](ParameterRef<T> p) { p.name = "a." + p.name; f(p); });
        b_.for_each_parameter([&](ParameterRef<T> p) { p.name = "b." + p.name; f(p); });
    }
    void zero_grad() {
        a_.zero_grad();
        b_.zero_grad();
    }
    void prepare() {
        a_.prepare();
        b_.prepare();
    }

private:
    A a_;
    B b_;
};

/// Channel-generic Concat for composition; A and B may themselves be channel-generic.
template <class A, class B>
struct Concat {
    template <std::size_t C, class T>
    using bind = ConcatOf<bind_layer_t<A, C, T, names::concat_a>, bind_layer_t<B, C, T, names::concat_b>>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
