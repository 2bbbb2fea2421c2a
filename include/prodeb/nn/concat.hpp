// prodeb — Concat<A, B>: runs two branches on the same input and concatenates their outputs
// along channels, A first (DESIGN §2's cat(a, b)).
//
// No copy: each branch writes straight into its channel range of the output. The U-Net skip
// connection cat(up(...), skip) is Concat<Sequential<MaxPool2, ..., UpConv2<...>>, Identity>.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/nn/workspace.hpp"
#include "prodeb/tensor.hpp"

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
    static constexpr std::size_t input_multiple = lcm_size(A::input_multiple, B::input_multiple);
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

    void forward(ConstView<in_channels, T> x, TensorView<out_channels, T> y) const {
        require_extent(y, out_extent(x.extent()), "Concat output");
        a_.forward(x, y.template channels_view<0, CA>());
        b_.forward(x, y.template channels_view<CA, CB>());
    }
    void forward_train(ConstView<in_channels, T> x, TensorView<out_channels, T> y, Cache& c) {
        require_extent(y, out_extent(x.extent()), "Concat output");
        a_.forward_train(x, y.template channels_view<0, CA>(), c.a);
        b_.forward_train(x, y.template channels_view<CA, CB>(), c.b);
    }
    void backward(ConstView<in_channels, T> x, ConstView<out_channels, T> y, ConstView<out_channels, T> dy,
                  TensorView<in_channels, T> dx, Cache& c) {
        ConstView<CA, T> ya;
        ConstView<CB, T> yb;
        if (!y.empty()) {
            ya = y.template channels_view<0, CA>();
            yb = y.template channels_view<CA, CB>();
        }
        a_.backward(x, ya, dy.template channels_view<0, CA>(), dx, c.a);
        if (dx.empty()) {
            b_.backward(x, yb, dy.template channels_view<CA, CB>(), dx, c.b);
        } else {
            auto tmp = ws_.template view<in_channels>(x.extent());
            b_.backward(x, yb, dy.template channels_view<CA, CB>(), tmp, c.b);
            add_to<in_channels, T>(tmp, dx);
        }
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

private:
    A a_;
    B b_;
    Workspace<T> ws_;
};

/// Channel-generic Concat for composition; A and B may themselves be channel-generic.
template <class A, class B>
struct Concat {
    template <std::size_t C, class T>
    using bind = ConcatOf<bind_layer_t<A, C, T>, bind_layer_t<B, C, T>>;
};

}  // namespace nn
PRODEB_END_NAMESPACE
