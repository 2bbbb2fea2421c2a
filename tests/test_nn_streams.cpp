// SPDX-License-Identifier: MIT
// Two-stream networks (nn::TwoStream, Inject, Skip, Pool, Heads): gradient checks, the
// copy fallback of a non-adjacent Inject, inference == training forward, parameter names,
// and a Context that stops growing after the first call.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <algorithm>
#include <array>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace test_nn_streams {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;

namespace {
using test_helpers::randomise;

template <std::size_t I, std::size_t O>
using relu3 = Typed<Conv3x3, I, O, act::ReLU>;
template <std::size_t I, std::size_t O>
using relu_up = Typed<UpConv2, I, O, act::ReLU>;
template <std::size_t I>
using sig3 = Typed<Conv3x3, I, 1, act::Sigmoid>;

/// A small two-stream U-Net: [x (1) | side (2)] -> [P (1) | T (1)].
///   m1|s1: 4|3;  skip level: keep m2|s2 = 4|3, pool, m3|s3 = 5|2 at H/2, m4|s4 = 4|3 up to H
///   -> [m4 m2 | s4 s2] = 8|6;  heads P = sig(conv(14)), T = sig(conv(6)).
template <class T>
using SmallStreams = TwoStream<1, 2, T,                             //
    Inject<relu3<3, 4>, relu3<2, 3>>,                               // m1 | s1
    Skip<Inject<relu3<7, 4>, relu3<3, 3>>,                          // m2 | s2 (kept)
         Pool,                                                      //
         Inject<relu3<7, 5>, relu3<3, 2>>,                          // m3 | s3   H/2
         Inject<relu_up<7, 4>, relu_up<2, 3>>>,                     // m4 | s4   H
    Heads<sig3<14>, sig3<6>>>;                                      // P | T

/// Two levels deep, a deployment head only (the sub stream ends): [x | side] -> P.
template <class T>
using DeepStreams = TwoStream<1, 1, T,                              //
    Inject<relu3<2, 3>, relu3<1, 2>>,                               // m1 | s1 = 3|2
    Skip<Inject<relu3<5, 3>, relu3<2, 2>>,                          // m2 | s2 = 3|2 (kept)
         Pool,                                                      //
         Skip<Inject<relu3<5, 4>, relu3<2, 3>>,                     // m3 | s3 = 4|3 (kept)  H/2
              Pool,                                                 //
              Inject<relu3<7, 4>, relu3<3, 2>>,                     // m4 | s4 = 4|2         H/4
              Inject<relu_up<6, 2>, relu_up<2, 2>>>,                // m5 | s5 = 2|2 -> [m5 m3 | s5 s3] = 6|5
         Inject<relu_up<11, 2>, relu_up<5, 1>>>,                    // m6 | s6 = 2|1 -> [m6 m2 | s6 s2] = 5|3
    Heads<sig3<8>>>;                                                // P

/// A Skip whose body starts with an Inject: the body reads a = Keep(x) from the back slices
/// of the Skip's output on each stream, which are not adjacent ([B.m a.m | B.s a.s]), so that
/// Inject joins its input into a copy (and, in backward, its input gradient into a temporary).
template <class T>
using InjectFirstBody = TwoStream<1, 1, T,                          //
    Inject<relu3<2, 3>, relu3<1, 2>>,                               // m1 | s1 = 3|2
    Skip<Inject<relu3<5, 3>, relu3<2, 2>>,                          // m2 | s2 = 3|2 (kept)
         Inject<relu3<5, 2>, Typed<Conv3x3, 2, 3, act::Identity>>,  // m3 | s3 = 2|3 from the non-adjacent a
         Pool,                                                      //
         Inject<relu_up<5, 2>, relu_up<3, 2>>>,                     // m4 | s4 = 2|2 -> [m4 m2 | s4 s2] = 5|4
    Heads<sig3<9>, sig3<4>>>;

static_assert(Layer<SmallStreams<float>> && Layer<DeepStreams<double>> && Layer<InjectFirstBody<float>>);
static_assert(SmallStreams<float>::in_channels == 3 && SmallStreams<float>::out_channels == 2);
static_assert(DeepStreams<float>::out_channels == 1 && DeepStreams<float>::input_multiple == 4);
static_assert(InjectFirstBody<float>::input_multiple == 2);
static_assert(SmallStreams<float>::body_type::injections == 4);

template <class Net>
void check_net_gradients(Extent e, std::uint64_t seed) {
    Net net;
    he_initialise(net, seed);
    // Non-zero biases so that bias gradients and activations are exercised.
    net.for_each_parameter([&](ParameterRef<double> p) {
        if (p.is_bias)
            for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.1 * double(i % 5) - 0.15;
    });
    net.prepare();
    Tensor<Net::in_channels, double> x(e);
    randomise(x, seed + 1, 0, 1);
    const auto r = check_gradients(net, x);
    INFO("worst: " << r.worst << " input error " << r.max_input_error << " parameter error " << r.max_parameter_error);
    CHECK(r.inputs_checked > 0);
    CHECK(r.parameters_checked > 0);
    CHECK(r.max_error() < 1e-3);
}

template <class Net>
std::vector<std::string> parameter_names(Net& net) {
    std::vector<std::string> n;
    net.for_each_parameter([&](ParameterRef<typename Net::scalar> p) { n.push_back(p.name); });
    return n;
}
std::vector<std::string> expected_names(std::size_t injections, bool p_head, bool t_head) {
    std::vector<std::string> n;
    for (std::size_t k = 1; k <= injections; ++k)
        for (const char* s : {"m", "s"})
            for (const char* what : {".weight", ".bias"}) n.push_back(s + std::to_string(k) + what);
    if (p_head) n.insert(n.end(), {"p_head.weight", "p_head.bias"});
    if (t_head) n.insert(n.end(), {"t_head.weight", "t_head.bias"});
    return n;
}

/// Inference (const, with a Context) against the training forward, bit for bit.
template <class Net>
void check_inference_equals_training(Extent e, std::uint64_t seed) {
    using T = typename Net::scalar;
    Net net;
    he_initialise(net, seed);
    Tensor<Net::in_channels, T> x(e);
    randomise(x, seed + 1, 0, 1);
    Tensor<Net::out_channels, T> yi(Net::out_extent(e)), yt(Net::out_extent(e));
    Context<T> ctx;
    const Net& cnet = net;
    cnet.forward(x.cview(), yi.view(), ctx);
    typename Net::Cache cache{};
    net.forward_train(x.cview(), yt.view(), cache, ctx);
    CHECK(max_abs_diff(yi.cview(), yt.cview()) == 0.0);
    // The same with stale (per-call packed) weights.
    net.for_each_parameter([](ParameterRef<T>) {});
    Tensor<Net::out_channels, T> ys(Net::out_extent(e));
    cnet.forward(x.cview(), ys.view(), ctx);
    CHECK(max_abs_diff(yi.cview(), ys.cview()) == 0.0);
}

/// Two inference calls with one Context: identical output, and the pool does not grow.
template <class Net>
void check_context_reuse(Extent e, std::uint64_t seed) {
    using T = typename Net::scalar;
    Net net;
    he_initialise(net, seed);
    Tensor<Net::in_channels, T> x(e);
    randomise(x, seed + 1, 0, 1);
    Tensor<Net::out_channels, T> y1(Net::out_extent(e)), y2(Net::out_extent(e));
    Context<T> ctx;
    CHECK(ctx.held_elements() == 0);
    std::as_const(net).forward(x.cview(), y1.view(), ctx);
    const std::size_t held = ctx.held_elements();
    CHECK(held > 0);
    std::as_const(net).forward(x.cview(), y2.view(), ctx);
    CHECK(max_abs_diff(y1.cview(), y2.cview()) == 0.0);
    CHECK(ctx.held_elements() == held);
    // A training pass (forward_train + backward) twice: the pool stops growing too.
    typename Net::Cache cache{};
    Tensor<Net::out_channels, T> dy(Net::out_extent(e));
    Tensor<Net::in_channels, T> dx(e);
    auto train = [&] {
        net.forward_train(x.cview(), y2.view(), cache, ctx);
        dy.fill(T(0.25));
        net.backward(x.cview(), y2.cview(), dy.view(), dx.view(), cache, ctx, GradMode::overwrite);
    };
    train();
    const std::size_t held_train = ctx.held_elements();
    train();
    CHECK(ctx.held_elements() == held_train);
}

/// backward(accumulate) into pre-filled dx == pre-filled + backward(overwrite), for a
/// whole two-stream network.
template <class Net>
void check_network_accumulate(Extent e, std::uint64_t seed) {
    using T = typename Net::scalar;
    constexpr std::size_t CI = Net::in_channels, CO = Net::out_channels;
    Net net;
    he_initialise(net, seed);
    Tensor<CI, T> x(e), dx(e), pre(e), acc(e);
    randomise(x, seed + 1, 0, 1);
    randomise(pre, seed + 2);
    Tensor<CO, T> y(Net::out_extent(e)), dy(Net::out_extent(e)), scratch(Net::out_extent(e));
    randomise(dy, seed + 3);
    Context<T> ctx;
    typename Net::Cache cache{};
    net.forward_train(x.cview(), y.view(), cache, ctx);
    copy<CO, T>(dy.cview(), scratch.view());
    net.backward(x.cview(), y.cview(), scratch.view(), dx.view(), cache, ctx, GradMode::overwrite);
    copy<CI, T>(pre.cview(), acc.view());
    copy<CO, T>(dy.cview(), scratch.view());
    net.backward(x.cview(), y.cview(), scratch.view(), acc.view(), cache, ctx, GradMode::accumulate);
    double err = 0;
    for (std::size_t c = 0; c < CI; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q)
                err = std::max(err, std::abs(double(acc(c, r, q)) - (double(pre(c, r, q)) + double(dx(c, r, q)))));
    CHECK(err <= 1e-5);
}
}  // namespace

TEST_CASE("two-stream networks pass the finite-difference gradient check (double)") {
    SUBCASE("one skip level, both heads") { check_net_gradients<SmallStreams<double>>({8, 12}, 1); }
    SUBCASE("two nested skip levels, P head only") { check_net_gradients<DeepStreams<double>>({8, 8}, 2); }
    SUBCASE("a skip whose body starts with an Inject (copy fallback)") { check_net_gradients<InjectFirstBody<double>>({6, 10}, 3); }
    SUBCASE("ProDebNetTraining topology at width 2") { check_net_gradients<prodebnet::ProDebNetTraining<2, double>>({8, 8}, 4); }
}

TEST_CASE("a non-adjacent Inject input takes the copy fallback; adjacent ones do not") {
    using Net = InjectFirstBody<float>;
    Net net;
    he_initialise(net, 5);
    const Extent e{6, 10};
    Tensor<2> x(e);
    randomise(x, 6, 0, 1);
    Tensor<2> y(e);
    Context<float> ctx;
    Net::Cache cache{};
    net.forward_train(x.cview(), y.view(), cache, ctx);
    const auto& skip = std::get<1>(cache.children);
    // Keep (m2 | s2) reads the chain's joined map; the body's first Inject (m3 | s3) reads a.
    CHECK(skip.keep.joined.extent() == Extent{});
    CHECK(std::get<0>(skip.body.children).joined.extent() == e);
    CHECK(std::get<0>(cache.children).joined.extent() == Extent{});
    // The fallback gives what an explicit concatenation gives: compare with inference.
    Tensor<2> yi(e);
    std::as_const(net).forward(x.cview(), yi.view(), ctx);
    CHECK(max_abs_diff(y.cview(), yi.cview()) == 0.0);
}

TEST_CASE("two-stream inference equals the training forward bit for bit (float)") {
    check_inference_equals_training<SmallStreams<float>>({8, 12}, 7);
    check_inference_equals_training<DeepStreams<float>>({12, 20}, 8);
    check_inference_equals_training<InjectFirstBody<float>>({6, 10}, 9);
    check_inference_equals_training<prodebnet::ProDebNet<8>>({16, 24}, 10);
    check_inference_equals_training<prodebnet::ProDebNetTraining<8>>({16, 24}, 11);
}

TEST_CASE("two-stream backward accumulates into the input gradient") {
    check_network_accumulate<SmallStreams<float>>({8, 12}, 12);
    check_network_accumulate<InjectFirstBody<float>>({6, 10}, 13);
}

TEST_CASE("parameter names follow the injections: m<k>, s<k>, p_head, t_head") {
    SmallStreams<float> small;
    CHECK(parameter_names(small) == expected_names(4, true, true));
    DeepStreams<float> deep;
    CHECK(parameter_names(deep) == expected_names(6, true, false));
    InjectFirstBody<float> first;
    CHECK(parameter_names(first) == expected_names(4, true, true));
    prodebnet::ProDebNetTraining<8> train;
    CHECK(parameter_names(train) == expected_names(12, true, true));
    prodebnet::ProDebNet<8> deploy;
    CHECK(parameter_names(deploy) == expected_names(12, true, false));
    // Shapes come from the injected channel counts: m1 sees [R | T], s1 sees T.
    std::vector<std::array<std::size_t, 4>> shapes;
    deploy.for_each_parameter([&](ParameterRef<float> p) { shapes.push_back({p.shape[0], p.shape[1], p.shape[2], p.shape[3]}); });
    CHECK(shapes.front() == std::array<std::size_t, 4>{8, 2, 3, 3});        // m1.weight
    CHECK(shapes[2] == std::array<std::size_t, 4>{8, 1, 3, 3});             // s1.weight
    CHECK(shapes[shapes.size() - 2] == std::array<std::size_t, 4>{1, 16, 3, 3});  // p_head.weight
}

TEST_CASE("one Context reused: identical results, no growth after the first call") {
    check_context_reuse<SmallStreams<float>>({8, 12}, 14);
    check_context_reuse<DeepStreams<float>>({12, 20}, 15);
    check_context_reuse<InjectFirstBody<float>>({6, 10}, 16);
    check_context_reuse<prodebnet::ProDebNet<8>>({64, 64}, 17);
    check_context_reuse<prodebnet::ProDebNetTraining<8>>({64, 64}, 18);
    check_context_reuse<prodebnet::ProDebNet<8>>({256, 256}, 19);
    check_context_reuse<prodebnet::ProDebNet<8>>({32, 32}, 20);
    check_context_reuse<prodebnet::ProDebNetTraining<8>>({16, 16}, 21);
}
}  // namespace test_nn_streams
