// SPDX-License-Identifier: MIT
// Layers as types: gradient checks, composition, shapes, memory, threads, extremes.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"
#include "tiny_unet.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <utility>

namespace test_nn_layers {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;
using test_nets::TinyUNet;

namespace {
using test_helpers::randomise;
template <class L>
void check_layer_gradients(L& layer, Extent e, std::uint64_t seed) {
    he_initialise(layer, seed);
    // Non-zero biases so that bias gradients and activations are exercised.
    layer.for_each_parameter([&](ParameterRef<double> p) {
        if (p.is_bias)
            for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.1 * double(i % 5) - 0.2;
    });
    Tensor<L::in_channels, double> x(e);
    randomise(x, seed + 1);
    auto r = check_gradients(layer, x);
    INFO("worst: " << r.worst);
    CHECK(r.inputs_checked > 0);
    if (parameter_count(layer) > 0) CHECK(r.parameters_checked > 0);  // a layer with parameters had them checked
    CHECK(r.max_input_error < 1e-3);
    CHECK(r.max_parameter_error < 1e-3);
}
}  // namespace

// The pooling's vector path (16 outputs per step where AVX-512 is compiled) against the plain loop:
// widths around the vector step, ties, signed zeros and NaN give the same bits (the first maximum
// in the order (0,0), (0,1), (1,0), (1,1) that the backward routes to).
TEST_CASE("MaxPool2's forward equals the plain first-maximum loop bit for bit") {
    for (const std::size_t w : {2, 30, 32, 34, 64, 66, 98}) {
        CAPTURE(w);
        const Extent e{6, w};
        Tensor<3> x(e);
        std::mt19937 g(static_cast<unsigned>(w));
        const float pool[] = {0.0f, -0.0f, 0.5f, 0.5f, 1.0f, -1.0f, std::nanf(""), 2.0f};
        for (std::size_t c = 0; c < 3; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) x(c, r, q) = pool[g() % 8];
        MaxPool2Of<3> p;
        Tensor<3> y(Extent{3, w / 2});
        Context<float> ctx;
        p.forward(x.cview(), y.view(), ctx);
        bool same = true;
        for (std::size_t c = 0; c < 3; ++c)
            for (std::size_t r = 0; r < 3; ++r)
                for (std::size_t q = 0; q < w / 2; ++q) {
                    float m = x(c, 2 * r, 2 * q);
                    for (const float v : {x(c, 2 * r, 2 * q + 1), x(c, 2 * r + 1, 2 * q), x(c, 2 * r + 1, 2 * q + 1)})
                        if (m < v) m = v;
                    const float got = y(c, r, q);
                    same = same && std::memcmp(&m, &got, sizeof m) == 0;
                }
        CHECK(same);
    }
}

TEST_CASE("every layer passes the finite-difference gradient check (double)") {
    SUBCASE("Conv3x3 identity / relu / sigmoid") {
        Conv3x3<3, 5, act::Identity, double> a;
        check_layer_gradients(a, {5, 7}, 1);
        Conv3x3<2, 17, act::ReLU, double> b;
        check_layer_gradients(b, {6, 4}, 2);
        Conv3x3<17, 1, act::Sigmoid, double> c;
        check_layer_gradients(c, {4, 9}, 3);
    }
    SUBCASE("UpConv2") {
        UpConv2<3, 4, act::Identity, double> a;
        check_layer_gradients(a, {3, 5}, 4);
        UpConv2<5, 2, act::ReLU, double> b;
        check_layer_gradients(b, {4, 4}, 5);
    }
    SUBCASE("MaxPool2, ReLU, Sigmoid, Identity") {
        MaxPool2Of<3, double> p;
        check_layer_gradients(p, {6, 8}, 6);
        ReLUOf<2, double> r;
        check_layer_gradients(r, {5, 5}, 7);
        SigmoidOf<2, double> s;
        check_layer_gradients(s, {5, 5}, 8);
        IdentityOf<2, double> i;
        check_layer_gradients(i, {3, 3}, 9);
    }
    SUBCASE("Concat and Sequential") {
        ConcatOf<Conv3x3<2, 3, act::ReLU, double>, IdentityOf<2, double>> c;
        check_layer_gradients(c, {5, 6}, 10);
        Sequential<Conv3x3<1, 3, act::ReLU, double>, MaxPool2, UpConv2<3, 2, act::Identity, double>, Sigmoid> s;
        check_layer_gradients(s, {6, 6}, 11);
    }
    SUBCASE("small U-Net with pooling, up-convolution, skip and concat") {
        TinyUNet<double> net;
        check_layer_gradients(net, {8, 12}, 12);
    }
}

TEST_CASE("composed shapes are known at compile time") {
    using Net = TinyUNet<float>;
    static_assert(Net::in_channels == 1 && Net::out_channels == 1);
    static_assert(Net::input_multiple == 4);
    static_assert(Net::out_extent(Extent{256, 256}) == Extent{256, 256});
    static_assert(Net::extent_after<3>(Extent{64, 48}) == Extent{64, 48});
    using Down = Sequential<Conv3x3<1, 8, act::ReLU>, MaxPool2, Conv3x3<8, 16, act::ReLU>, MaxPool2>;
    static_assert(Down::out_channels == 16 && Down::input_multiple == 4);
    static_assert(Down::out_extent(Extent{64, 48}) == Extent{16, 12});
    using Up = Sequential<UpConv2<4, 4>, MaxPool2, MaxPool2>;  // x2 then /4: needs multiples of 2
    static_assert(Up::input_multiple == 2);
    static_assert(Layer<Net> && Layer<Conv3x3<3, 4>> && Layer<MaxPool2Of<3>> && Layer<ConcatOf<IdentityOf<2>, IdentityOf<2>>>);
    CHECK(Net::out_extent({12, 20}) == Extent{12, 20});
}

TEST_CASE("training forward keeps exactly what backward needs") {
    // Conv(identity) -> ReLU -> Conv: the first conv's output is the ReLU's input, which the
    // ReLU does not need (it needs its output); the ReLU's output is the second conv's input.
    using Net = Sequential<Conv3x3<1, 2>, ReLU, Conv3x3<2, 1>>;
    static_assert(!Net::keeps_activation<0>);
    static_assert(Net::keeps_activation<1>);
    using Pool = Sequential<Conv3x3<1, 2, act::ReLU>, MaxPool2, Conv3x3<2, 1>>;
    static_assert(Pool::keeps_activation<0>);  // ReLU output and pool input
    static_assert(Pool::keeps_activation<1>);  // conv input
    Net net;
    Net::Cache c;
    Tensor<1> x(8, 8), y(8, 8);
    Context<float> ctx;
    net.forward_train(x.cview(), y.view(), c, ctx);
    CHECK(c.kept_elements() == 2 * 8 * 8);
}

TEST_CASE("forward_train and forward agree; inference is identical for 1 and N threads") {
    TinyUNet<float> net;
    he_initialise(net, 42);
    Tensor<1> x(36, 44);
    randomise(x, 3, 0, 1);
    Tensor<1> y1(36, 44), y2(36, 44), yt(36, 44);
    Context<float> ctx;
    const TinyUNet<float>& cnet = net;  // inference is const
    set_num_threads(1);
    cnet.forward(x.cview(), y1.view(), ctx);
    TinyUNet<float>::Cache c;
    net.forward_train(x.cview(), yt.view(), c, ctx);
    Tensor<1> dy(36, 44), dx1(36, 44), dx2(36, 44), dy_scratch(36, 44);
    randomise(dy, 4);
    net.zero_grad();
    copy<1, float>(dy.cview(), dy_scratch.view());  // backward may overwrite dy
    net.backward(x.cview(), yt.cview(), dy_scratch.view(), dx1.view(), c, ctx, GradMode::overwrite);
    std::vector<float> g1;
    net.for_each_parameter([&](ParameterRef<float> p) { g1.insert(g1.end(), p.grads.begin(), p.grads.end()); });
    set_num_threads(2);
    cnet.forward(x.cview(), y2.view(), ctx);
    net.zero_grad();
    copy<1, float>(dy.cview(), dy_scratch.view());
    net.backward(x.cview(), yt.cview(), dy_scratch.view(), dx2.view(), c, ctx, GradMode::overwrite);
    std::vector<float> g2;
    net.for_each_parameter([&](ParameterRef<float> p) { g2.insert(g2.end(), p.grads.begin(), p.grads.end()); });
    set_num_threads(0);
    CHECK(max_abs_diff(y1.cview(), y2.cview()) == 0.0);
    CHECK(max_abs_diff(y1.cview(), yt.cview()) == 0.0);
    CHECK(max_abs_diff(dx1.cview(), dx2.cview()) == 0.0);
    CHECK(g1 == g2);
}

TEST_CASE("float network agrees with the double network") {
    TinyUNet<float> nf;
    TinyUNet<double> nd;
    he_initialise(nf, 5);
    he_initialise(nd, 5);
    Tensor<1> xf(16, 20);
    Tensor<1, double> xd(16, 20);
    randomise(xf, 6, 0, 1);
    randomise(xd, 6, 0, 1);
    Tensor<1> yf(16, 20);
    Tensor<1, double> yd(16, 20);
    Context<float> cf;
    Context<double> cd;
    nf.forward(xf.cview(), yf.view(), cf);
    nd.forward(xd.cview(), yd.view(), cd);
    CHECK(max_abs_diff(yf.cview(), yd.cview()) < 1e-5);
}

TEST_CASE("run_padded accepts any size >= 4x4 by reflect padding") {
    TinyUNet<float> net;
    he_initialise(net, 8);
    Context<float> ctx;  // reused across sizes and calls
    for (Extent e : {Extent{4, 4}, Extent{5, 7}, Extent{13, 6}, Extent{4, 9}}) {
        Tensor<1> x(e);
        randomise(x, 9, 0, 1);
        auto y = run_padded(net, x.cview());
        CHECK(y.extent() == e);
        auto yc = run_padded(net, x.cview(), ctx);
        CHECK(max_abs_diff(y.cview(), yc.cview()) == 0.0);
        const Extent p{round_up_to(e.h, 4), round_up_to(e.w, 4)};
        Tensor<1> xp(p), yp(p);
        for (std::size_t r = 0; r < p.h; ++r)
            for (std::size_t q = 0; q < p.w; ++q)
                xp(0, r, q) = x(0, reflect_index(std::ptrdiff_t(r), e.h), reflect_index(std::ptrdiff_t(q), e.w));
        net.forward(xp.cview(), yp.view(), ctx);
        double err = 0;
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) err = std::max(err, double(std::abs(y(0, r, q) - yp(0, r, q))));
        CHECK(err == 0.0);
    }
    CHECK(reflect_index(-1, 5) == 1);
    CHECK(reflect_index(5, 5) == 3);
    CHECK(reflect_index(9, 5) == 1);
    CHECK(reflect_index(3, 1) == 0);
    Tensor<1> small(3, 8);
    CHECK_THROWS_AS(run_padded(net, small.cview()), std::invalid_argument);
    Tensor<1> odd(5, 7);
    Tensor<1> out(5, 7);
    CHECK_THROWS_WITH_AS(net.forward(odd.cview(), out.view(), ctx), doctest::Contains("multiples of"), std::invalid_argument);
}

TEST_CASE("extreme values: zeros, denormals, huge magnitudes, NaN/Inf") {
    Conv3x3<3, 4, act::Identity> conv;
    he_initialise(conv, 1);
    for (std::size_t i = 0; i < 4; ++i) conv.bias()[i] = 0.25f * float(i);
    Context<float> ctx;
    auto run_ref = [&](const Tensor<3>& x) {
        Tensor<4> yr(x.extent());
        kernels::conv3x3_forward_reference<float>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(yr.view()),
                                                  conv.weights().data(), conv.bias().data());
        return yr;
    };
    SUBCASE("zeros give the bias") {
        Tensor<3> x(5, 7);
        Tensor<4> y(5, 7);
        conv.forward(x.cview(), y.view(), ctx);
        for (std::size_t c = 0; c < 4; ++c) CHECK(y(c, 2, 3) == 0.25f * float(c));
    }
    SUBCASE("denormal inputs stay finite and match the reference") {
        Tensor<3> x(8, 8);
        randomise(x, 2, 1e-40, 2e-40);
        Tensor<4> y(8, 8);
        conv.forward(x.cview(), y.view(), ctx);
        CHECK(max_abs_diff(y.cview(), run_ref(x).cview()) < 1e-6);
        check_finite(y.cview(), "output");
    }
    SUBCASE("large magnitudes stay finite; sigmoid saturates without NaN") {
        Tensor<3> x(8, 8);
        randomise(x, 3, -1e30, 1e30);
        Tensor<4> y(8, 8);
        conv.forward(x.cview(), y.view(), ctx);
        check_finite(y.cview(), "output");
        auto yr = run_ref(x);
        CHECK(max_abs_diff(y.cview(), yr.cview()) <= 1e-5 * 1e31);
        SigmoidOf<4> s;
        Tensor<4> z(8, 8);
        s.forward(y.cview(), z.view(), ctx);
        check_finite(z.cview(), "sigmoid output");
        for (std::size_t c = 0; c < 4; ++c) CHECK((z(c, 3, 3) == 0.0f || z(c, 3, 3) == 1.0f || y(c, 3, 3) == 0.0f));
    }
    SUBCASE("NaN and Inf in the input are reported") {
        TinyUNet<float> net;
        Tensor<1> x(8, 8);
        x(0, 3, 5) = std::numeric_limits<float>::quiet_NaN();
        CHECK_THROWS_WITH_AS(run_padded(net, x.cview()), "prodeb: network input contains NaN at channel 0, row 3, column 5",
                             std::domain_error);
        x(0, 3, 5) = -std::numeric_limits<float>::infinity();
        CHECK_THROWS_WITH_AS(run_padded(net, x.cview()), doctest::Contains("infinite"), std::domain_error);
    }
}

TEST_CASE("a 4096x4096 forward has no index overflow") {
    Sequential<Conv3x3<1, 8, act::ReLU>, Conv3x3<8, 1>> net;
    he_initialise(net, 3);
    const std::size_t n = 4096;
    Tensor<1> x(n, n);
    for (std::size_t r = 0; r < n; ++r)
        for (std::size_t q = 0; q < n; ++q) x(0, r, q) = float((r * 7 + q * 13) % 101) / 101.0f;
    Tensor<1> y(n, n);
    Context<float> ctx;
    std::as_const(net).forward(x.cview(), y.view(), ctx);
    // Recompute a few outputs (corners and far-end pixels) from the definition, in double.
    const auto& c1 = std::as_const(net).layer<0>();
    const auto& c2 = std::as_const(net).layer<1>();
    auto xin = [&](std::ptrdiff_t r, std::ptrdiff_t q) -> double {
        if (r < 0 || q < 0 || r >= std::ptrdiff_t(n) || q >= std::ptrdiff_t(n)) return 0;
        return x(0, std::size_t(r), std::size_t(q));
    };
    auto hidden = [&](std::size_t c, std::ptrdiff_t r, std::ptrdiff_t q) -> double {
        if (r < 0 || q < 0 || r >= std::ptrdiff_t(n) || q >= std::ptrdiff_t(n)) return 0;
        double s = c1.bias()[c];
        for (int ky = 0; ky < 3; ++ky)
            for (int kx = 0; kx < 3; ++kx) s += c1.weights()[c * 9 + std::size_t(ky * 3 + kx)] * xin(r + ky - 1, q + kx - 1);
        return s > 0 ? s : 0;
    };
    for (auto [r, q] : {std::pair<std::ptrdiff_t, std::ptrdiff_t>{0, 0}, {4095, 4095}, {4095, 0}, {2048, 4093}, {4094, 17}}) {
        double s = c2.bias()[0];
        for (std::size_t c = 0; c < 8; ++c)
            for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx) s += c2.weights()[c * 9 + std::size_t(ky * 3 + kx)] * hidden(c, r + ky - 1, q + kx - 1);
        CHECK(std::abs(y(0, std::size_t(r), std::size_t(q)) - s) < 1e-4);
    }
}

TEST_CASE("parameters serialise and load back; mismatches are named") {
    TinyUNet<float> a, b;
    he_initialise(a, 1);
    std::stringstream ss;
    save_parameters(a, ss);
    load_parameters(b, ss);
    std::vector<float> pa, pb;
    a.for_each_parameter([&](ParameterRef<float> p) { pa.insert(pa.end(), p.values.begin(), p.values.end()); });
    b.for_each_parameter([&](ParameterRef<float> p) { pb.insert(pb.end(), p.values.begin(), p.values.end()); });
    CHECK(pa == pb);
    CHECK(parameter_count(a) == pa.size());
    std::string bytes = ss.str();
    std::stringstream truncated(bytes.substr(0, bytes.size() / 2));
    CHECK_THROWS_WITH_AS(load_parameters(b, truncated), doctest::Contains("truncated"), std::runtime_error);
    Sequential<Conv3x3<1, 5, act::ReLU>, Conv3x3<5, 1>> other;
    std::stringstream again(bytes);
    CHECK_THROWS_WITH_AS(load_parameters(other, again), doctest::Contains("expected"), std::runtime_error);
}

TEST_CASE("He initialisation is reproducible and has the right spread") {
    Conv3x3<64, 64> a, b;
    he_initialise(a, 9);
    he_initialise(b, 9);
    CHECK(std::equal(a.weights().begin(), a.weights().end(), b.weights().begin()));
    double s2 = 0;
    for (float w : a.weights()) s2 += double(w) * w;
    const double var = s2 / double(a.weights().size());
    CHECK(var == doctest::Approx(2.0 / (64 * 9)).epsilon(0.05));
}
}  // namespace test_nn_layers
