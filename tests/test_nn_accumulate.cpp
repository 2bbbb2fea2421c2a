// SPDX-License-Identifier: MIT
// GradMode::accumulate: backward adding into a pre-filled input gradient equals the
// pre-filled values plus the overwrite result, for every leaf layer, on awkward channel
// counts and sizes; the halo of dx stays zero. And nn::activation_gradient against a
// scalar loop (out of place, in place, accumulating; widths around the SIMD width).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace test_nn_accumulate {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;

namespace {
using test_helpers::halo_is_zero;
using test_helpers::randomise;
/// Largest |got - (a + b)| / max(1, |a| + |b|) over the interior.
template <std::size_t C, class T>
double max_rel_sum_error(const Tensor<C, T>& got, const Tensor<C, T>& a, const Tensor<C, T>& b) {
    double m = 0;
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t y = 0; y < got.height(); ++y)
            for (std::size_t x = 0; x < got.width(); ++x) {
                const double e = double(a(c, y, x)) + double(b(c, y, x));
                const double d = std::abs(double(got(c, y, x)) - e) / std::max(1.0, std::abs(double(a(c, y, x))) + std::abs(double(b(c, y, x))));
                if (!(d <= m)) m = d;
            }
    return m;
}
template <class L>
bool is_prepared(const L& layer) {
    if constexpr (requires { layer.prepared(); }) return layer.prepared();
    else return true;
}
/// The accumulated parameter gradients. Visiting the parameters marks packed weights stale,
/// so a layer that was prepared is prepared again (the passes after this one then run on
/// the same path as before it).
template <class L>
std::vector<double> parameter_grads(L& layer) {
    const bool was_prepared = is_prepared(layer);
    std::vector<double> g;
    layer.for_each_parameter([&](ParameterRef<typename L::scalar> p) { g.insert(g.end(), p.grads.begin(), p.grads.end()); });
    if (was_prepared && !is_prepared(layer)) layer.prepare();
    return g;
}

/// Overwrite vs accumulate backward of `layer` at input extent e. `reduction` is the number
/// of products summed into one dx element (sets the float tolerance).
template <class L>
void check_accumulate(L& layer, Extent e, std::uint64_t seed, std::size_t reduction) {
    using T = typename L::scalar;
    constexpr std::size_t CI = L::in_channels, CO = L::out_channels;
    CAPTURE(CI);
    CAPTURE(CO);
    CAPTURE(e.h);
    CAPTURE(e.w);
    const Extent eo = L::out_extent(e);
    Context<T> ctx;
    Tensor<CI, T> x(e);
    randomise(x, seed);
    Tensor<CO, T> y(eo), dy(eo), scratch(eo);
    typename L::Cache cache{};
    layer.forward_train(x.cview(), y.view(), cache, ctx);
    randomise(dy, seed + 1);
    const double tol = 4e-7 * double(reduction) + 2e-6;
    const bool prepared = is_prepared(layer);

    // Overwrite into a zero dx and into a dx full of garbage: the same result.
    Tensor<CI, T> dx_zero(e), dx_over(e), prefill(e), dx_acc(e);
    randomise(dx_over, seed + 2, -5, 5);
    randomise(prefill, seed + 3, -3, 3);
    layer.zero_grad();
    copy<CO, T>(dy.cview(), scratch.view());
    layer.backward(x.cview(), y.cview(), scratch.view(), dx_zero.view(), cache, ctx, GradMode::overwrite);
    const auto g1 = parameter_grads(layer);
    copy<CO, T>(dy.cview(), scratch.view());
    layer.backward(x.cview(), y.cview(), scratch.view(), dx_over.view(), cache, ctx, GradMode::overwrite);
    CHECK(max_abs_diff(dx_zero.cview(), dx_over.cview()) == 0.0);
    CHECK(halo_is_zero(dx_over));

    // Accumulate into the pre-filled values.
    copy<CI, T>(prefill.cview(), dx_acc.view());
    copy<CO, T>(dy.cview(), scratch.view());
    layer.backward(x.cview(), y.cview(), scratch.view(), dx_acc.view(), cache, ctx, GradMode::accumulate);
    CHECK(max_rel_sum_error(dx_acc, prefill, dx_zero) <= tol);
    CHECK(halo_is_zero(dx_acc));

    // Parameter gradients always accumulate, whatever the mode: three backward passes.
    const auto g3 = parameter_grads(layer);
    REQUIRE(g1.size() == g3.size());
    double gerr = 0;
    for (std::size_t k = 0; k < g1.size(); ++k)
        gerr = std::max(gerr, std::abs(g3[k] - 3 * g1[k]) / std::max(1.0, 3 * std::abs(g1[k])));
    CHECK(gerr <= 1e-5);
    CHECK(is_prepared(layer) == prepared);  // every pass above ran on one weight path
}

template <std::size_t I, std::size_t O, class Act>
void check_conv(Extent e, std::uint64_t seed) {
    Conv3x3<I, O, Act> conv;
    randomise(conv.weights(), seed, 0.5);
    randomise(conv.bias(), seed + 7, 0.5);
    {
        INFO("stale weights (packed per call)");
        REQUIRE(!conv.prepared());
        check_accumulate(conv, e, seed + 11, 9 * O);
    }
    {
        INFO("prepared weights");
        conv.prepare();
        REQUIRE(conv.prepared());
        check_accumulate(conv, e, seed + 13, 9 * O);
    }
}

template <std::size_t I, std::size_t O, class Act>
void check_upconv(Extent e, std::uint64_t seed) {
    UpConv2<I, O, Act> up;
    randomise(up.weights(), seed, 0.5);
    randomise(up.bias(), seed + 7, 0.5);
    check_accumulate(up, e, seed + 11, 4 * O);
}

/// activation_gradient<Act> against dz = dy * act'(y) written as a scalar loop.
template <class Act, class T, std::size_t C>
void check_activation_gradient(Extent e, std::uint64_t seed) {
    CAPTURE(Act::name);
    CAPTURE(e.h);
    CAPTURE(e.w);
    Tensor<C, T> pre(e), y(e), dy(e), ref(e), prefill(e);
    randomise(pre, seed, -3, 3);
    randomise(dy, seed + 1);
    randomise(prefill, seed + 2, -2, 2);
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) {
                T v = Act::apply_scalar(pre(c, r, q));
                if (std::is_same_v<Act, act::ReLU> && (r + q) % 7 == 0) v = T(0);  // exact zeros: act'(0) = 0
                y(c, r, q) = v;
                ref(c, r, q) = dy(c, r, q) * Act::derivative_from_output(v);
            }
    const double tol = std::is_same_v<T, float> ? 1e-6 : 1e-14;
    auto expect_near = [&](const Tensor<C, T>& got, const Tensor<C, T>& want) {
        CHECK(max_abs_diff(got.cview(), want.cview()) <= tol);
        CHECK(halo_is_zero(got));
    };
    // The y an activation gradient gets: Identity never reads it (an empty view is fine).
    const ConstView<C, T> yv = Act::needs_output ? y.cview() : ConstView<C, T>{};

    {
        INFO("out of place, overwriting garbage");
        Tensor<C, T> dz(e);
        randomise(dz, seed + 3, -9, 9);
        activation_gradient<Act, C, T>(yv, dy.cview(), dz.view());
        expect_near(dz, ref);
    }
    {
        INFO("in place (dz == dy)");
        Tensor<C, T> dz(e);
        copy<C, T>(dy.cview(), dz.view());
        activation_gradient<Act, C, T>(yv, dz.cview(), dz.view());
        expect_near(dz, ref);
    }
    {
        INFO("accumulating into pre-filled values");
        Tensor<C, T> dz(e), want(e);
        copy<C, T>(prefill.cview(), dz.view());
        activation_gradient<Act, C, T>(yv, dy.cview(), dz.view(), true);
        for (std::size_t c = 0; c < C; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) want(c, r, q) = prefill(c, r, q) + ref(c, r, q);
        expect_near(dz, want);
    }
    {
        INFO("in place and accumulating: dz = dy + dy * act'(y)");
        Tensor<C, T> dz(e), want(e);
        copy<C, T>(dy.cview(), dz.view());
        activation_gradient<Act, C, T>(yv, dz.cview(), dz.view(), true);
        for (std::size_t c = 0; c < C; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) want(c, r, q) = dy(c, r, q) + ref(c, r, q);
        expect_near(dz, want);
    }
}

std::vector<std::size_t> awkward_widths() {
    constexpr std::size_t W = simd::width<float>;
    std::vector<std::size_t> w{1, 3, W + 1, 2 * W + 3, 37};
    if (W > 1) w.push_back(W - 1);
    w.push_back(W);  // a whole multiple as well
    return w;
}
}  // namespace

TEST_CASE("Conv3x3 backward: accumulate == pre-filled + overwrite; halo stays zero") {
    check_conv<3, 5, act::Identity>({7, 19}, 100);
    check_conv<3, 5, act::ReLU>({7, 19}, 110);
    check_conv<3, 5, act::Sigmoid>({7, 19}, 120);
    check_conv<17, 2, act::Identity>({5, 7}, 130);
    check_conv<17, 2, act::ReLU>({7, 19}, 140);
    check_conv<17, 2, act::Sigmoid>({9, 33}, 150);
    check_conv<2, 17, act::ReLU>({7, 19}, 160);
    check_conv<1, 1, act::Sigmoid>({1, 1}, 170);
    check_conv<1, 1, act::Identity>({3, 17}, 175);
    check_conv<8, 33, act::ReLU>({4, 16}, 180);
}

TEST_CASE("UpConv2 backward: accumulate == pre-filled + overwrite; halo stays zero") {
    check_upconv<3, 5, act::Identity>({7, 19}, 200);
    check_upconv<3, 5, act::ReLU>({7, 19}, 210);
    check_upconv<17, 2, act::ReLU>({5, 9}, 220);
    check_upconv<2, 17, act::Sigmoid>({3, 17}, 230);
    check_upconv<1, 1, act::ReLU>({1, 1}, 240);
}

TEST_CASE("MaxPool2 and activation layers: accumulate == pre-filled + overwrite") {
    MaxPool2Of<3> p3;
    check_accumulate(p3, {8, 18}, 300, 1);
    MaxPool2Of<17> p17;
    check_accumulate(p17, {14, 38}, 310, 1);
    MaxPool2Of<1> p1;
    check_accumulate(p1, {2, 2}, 320, 1);
    ReLUOf<3> r;
    check_accumulate(r, {7, 19}, 330, 1);
    SigmoidOf<5> s;
    check_accumulate(s, {7, 19}, 340, 1);
    IdentityOf<2> i;
    check_accumulate(i, {5, 35}, 350, 1);
    ReLUOf<17> r17;
    check_accumulate(r17, {3, 17}, 360, 1);
}

TEST_CASE("composites pass the mode through: Sequential and Concat") {
    ConcatOf<Conv3x3<3, 4, act::ReLU>, IdentityOf<3>> cat;
    he_initialise(cat, 1);
    check_accumulate(cat, {7, 19}, 400, 9 * 4);
    Sequential<Conv3x3<2, 5, act::ReLU>, MaxPool2, UpConv2<5, 3, act::Sigmoid>> seq;
    he_initialise(seq, 2);
    check_accumulate(seq, {6, 18}, 410, 9 * 5 * 4);
}

TEST_CASE("activation_gradient matches a scalar loop (in place, accumulate, odd widths)") {
    for (std::size_t w : awkward_widths()) {
        check_activation_gradient<act::Identity, float, 3>({3, w}, 500 + w);
        check_activation_gradient<act::ReLU, float, 3>({3, w}, 600 + w);
        check_activation_gradient<act::Sigmoid, float, 3>({3, w}, 700 + w);
        check_activation_gradient<act::ReLU, double, 2>({2, w}, 800 + w);
        check_activation_gradient<act::Sigmoid, double, 2>({2, w}, 900 + w);
    }
    // Many rows (threaded over (channel, row)), one awkward width.
    check_activation_gradient<act::Sigmoid, float, 5>({67, 2 * simd::width<float> + 5}, 1000);
    check_activation_gradient<act::ReLU, float, 5>({67, 2 * simd::width<float> + 5}, 1001);
}
}  // namespace test_nn_accumulate
