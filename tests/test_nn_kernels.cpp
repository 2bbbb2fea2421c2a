// SPDX-License-Identifier: MIT
// Optimised NN kernels against plain reference code over awkward shapes
// (channels 1, 3, 17, 64; sizes 4x4, 5x7, 64x48, 256x256).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"

#include <random>
#include <utility>

namespace test_nn_kernels {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;

namespace {
using test_helpers::halo_is_zero;
using test_helpers::randomise;
// Relative tolerance for float sums of n products of O(1) terms.
double tol(std::size_t n) { return 2e-6 * static_cast<double>(n) + 1e-6; }

template <std::size_t I, std::size_t O, class Act>
void check_conv(Extent e) {
    CAPTURE(I);
    CAPTURE(O);
    CAPTURE(e.h);
    CAPTURE(e.w);
    Conv3x3<I, O, Act> conv;
    randomise(conv.weights(), 11 + I * 100 + O, 0.5);
    randomise(conv.bias(), 12, 0.5);
    Tensor<I> x(e);
    randomise(x, 13);
    Tensor<O> y(e), yr(e), yp(e);
    Context<float> ctx;
    REQUIRE(!conv.prepared());  // randomise(weights()) marked the packs stale: packs per call
    conv.forward(x.cview(), y.view(), ctx);
    kernels::conv3x3_forward_reference<float, Act>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(yr.view()),
                                                   conv.weights().data(), conv.bias().data());
    CHECK(max_abs_diff(y.cview(), yr.cview()) <= tol(9 * I));
    CHECK(halo_is_zero(y));
    // Prepared (packed once) and stale (packed per call) weights give the same output.
    conv.prepare();
    REQUIRE(conv.prepared());
    conv.forward(x.cview(), yp.view(), ctx);
    CHECK(max_abs_diff(y.cview(), yp.cview()) == 0.0);

    // Backward: weight/bias gradient and input gradient against references.
    Tensor<O> dy(e);
    randomise(dy, 14);
    NoCache c;
    conv.zero_grad();
    Tensor<I> dx(e);
    Tensor<O> dy_scratch(e);  // backward may overwrite dy: hand it a copy
    copy<O, float>(dy.cview(), dy_scratch.view());
    conv.backward(x.cview(), y.cview(), dy_scratch.view(), dx.view(), c, ctx, GradMode::overwrite);
    // Reference dz = dy * act'(y)
    Tensor<O> dz(e);
    for (std::size_t ch = 0; ch < O; ++ch)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) dz(ch, r, q) = dy(ch, r, q) * Act::derivative_from_output(y(ch, r, q));
    std::vector<float> gw(O * I * 9), gb(O);
    kernels::conv3x3_weight_grad_reference<float>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<const float>::of(dz.cview()),
                                                  gw.data(), gb.data());
    double werr = 0, berr = 0;
    for (std::size_t k = 0; k < gw.size(); ++k) werr = std::max(werr, double(std::abs(gw[k] - conv.weight_grad()[k])));
    for (std::size_t k = 0; k < gb.size(); ++k) berr = std::max(berr, double(std::abs(gb[k] - conv.bias_grad()[k])));
    CHECK(werr <= tol(e.h * e.w));
    CHECK(berr <= tol(e.h * e.w));
    // Reference dx: the adjoint convolution computed directly.
    Tensor<I> dxr(e);
    const auto W = std::as_const(conv).weights();
    for (std::size_t i = 0; i < I; ++i)
        for (std::ptrdiff_t r = 0; r < static_cast<std::ptrdiff_t>(e.h); ++r)
            for (std::ptrdiff_t q = 0; q < static_cast<std::ptrdiff_t>(e.w); ++q) {
                double s = 0;
                for (std::size_t o = 0; o < O; ++o)
                    for (std::ptrdiff_t ky = 0; ky < 3; ++ky)
                        for (std::ptrdiff_t kx = 0; kx < 3; ++kx) {
                            const std::ptrdiff_t yy = r - ky + 1, xx = q - kx + 1;  // outputs this input fed
                            if (yy < 0 || xx < 0 || yy >= static_cast<std::ptrdiff_t>(e.h) || xx >= static_cast<std::ptrdiff_t>(e.w)) continue;
                            s += double(W[((o * I + i) * 3 + std::size_t(ky)) * 3 + std::size_t(kx)]) * dz(o, std::size_t(yy), std::size_t(xx));
                        }
                dxr(i, std::size_t(r), std::size_t(q)) = static_cast<float>(s);
            }
    CHECK(max_abs_diff(dx.cview(), dxr.cview()) <= tol(9 * O));
    CHECK(halo_is_zero(dx));
}

template <std::size_t I, std::size_t O>
void check_upconv(Extent e) {
    CAPTURE(I);
    CAPTURE(O);
    CAPTURE(e.h);
    CAPTURE(e.w);
    UpConv2<I, O, act::ReLU> up;
    randomise(up.weights(), 21 + I, 0.5);
    randomise(up.bias(), 22, 0.5);
    Tensor<I> x(e);
    randomise(x, 23);
    const Extent eo{2 * e.h, 2 * e.w};
    Tensor<O> y(eo), yr(eo);
    Context<float> ctx;
    up.forward(x.cview(), y.view(), ctx);
    kernels::upconv2_forward_reference<float, act::ReLU>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(yr.view()),
                                                         up.weights().data(), up.bias().data());
    CHECK(max_abs_diff(y.cview(), yr.cview()) <= tol(I));
    CHECK(halo_is_zero(y));
    Tensor<O> dy(eo);
    randomise(dy, 24);
    Tensor<I> dx(e);
    NoCache c;
    up.zero_grad();
    Tensor<O> dy_scratch(eo);  // backward may overwrite dy: hand it a copy
    copy<O, float>(dy.cview(), dy_scratch.view());
    up.backward(x.cview(), y.cview(), dy_scratch.view(), dx.view(), c, ctx, GradMode::overwrite);
    const auto W = up.weights();
    // Reference gradients, written from the definition.
    std::vector<double> gw(I * O * 4, 0.0), gb(O, 0.0);
    Tensor<I, double> dxr(e);
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t r = 0; r < eo.h; ++r)
            for (std::size_t q = 0; q < eo.w; ++q) {
                const double g = y(o, r, q) > 0 ? dy(o, r, q) : 0.0;
                gb[o] += g;
                for (std::size_t i = 0; i < I; ++i) {
                    const std::size_t k = ((i * O + o) * 2 + r % 2) * 2 + q % 2;
                    gw[k] += g * x(i, r / 2, q / 2);
                    dxr(i, r / 2, q / 2) += g * W[k];
                }
            }
    double werr = 0, berr = 0;
    for (std::size_t k = 0; k < gw.size(); ++k) werr = std::max(werr, std::abs(gw[k] - up.weight_grad()[k]));
    for (std::size_t k = 0; k < gb.size(); ++k) berr = std::max(berr, std::abs(gb[k] - up.bias_grad()[k]));
    CHECK(werr <= tol(4 * e.h * e.w));
    CHECK(berr <= tol(4 * e.h * e.w));
    CHECK(max_abs_diff(dx.cview(), dxr.cview()) <= tol(4 * O));
    CHECK(halo_is_zero(dx));
}
}  // namespace

TEST_CASE("conv3x3 kernel matches the reference on awkward shapes") {
    for (Extent e : {Extent{4, 4}, Extent{5, 7}, Extent{64, 48}}) {
        check_conv<1, 3, act::ReLU>(e);
        check_conv<3, 17, act::Identity>(e);
        check_conv<17, 1, act::Sigmoid>(e);
        check_conv<17, 64, act::ReLU>(e);
        check_conv<64, 17, act::ReLU>(e);
        check_conv<64, 64, act::Identity>(e);
    }
    check_conv<3, 17, act::ReLU>({256, 256});
    check_conv<17, 3, act::Sigmoid>({256, 256});
    check_conv<1, 64, act::ReLU>({256, 256});
    check_conv<64, 1, act::Identity>({256, 256});
}

TEST_CASE("simd::store_interleaved writes a0 b0 a1 b1 ... (float and double, every instruction set)") {
    auto check = []<class T>(T) {
        constexpr std::size_t W = simd::width<T>;
        alignas(64) T a[W], b[W], out[2 * W + 1];
        for (std::size_t i = 0; i < W; ++i) {
            a[i] = T(i) + T(0.5);
            b[i] = -T(i) - T(100);
        }
        out[2 * W] = T(7);  // one past the end: must stay untouched
        simd::store_interleaved(out, simd::load(a), simd::load(b));
        for (std::size_t i = 0; i < W; ++i) {
            CHECK(out[2 * i] == a[i]);
            CHECK(out[2 * i + 1] == b[i]);
        }
        CHECK(out[2 * W] == T(7));
    };
    check(0.0f);
    check(0.0);
}

TEST_CASE("upconv2 kernel matches the reference on awkward shapes") {
    for (Extent e : {Extent{4, 4}, Extent{5, 7}, Extent{64, 48}}) {
        check_upconv<1, 3>(e);
        check_upconv<17, 3>(e);
        check_upconv<64, 17>(e);
        check_upconv<3, 64>(e);
    }
    check_upconv<3, 17>({256, 256});
}

TEST_CASE("maxpool2 and activations match plain loops") {
    for (Extent e : {Extent{4, 4}, Extent{6, 8}, Extent{64, 48}, Extent{256, 256}}) {
        Tensor<17> x(e);
        randomise(x, 31);
        MaxPool2Of<17> pool;
        Tensor<17> y(e.h / 2, e.w / 2);
        Context<float> ctx;
        pool.forward(x.cview(), y.view(), ctx);
        bool ok = true;
        for (std::size_t c = 0; c < 17; ++c)
            for (std::size_t r = 0; r < e.h / 2; ++r)
                for (std::size_t q = 0; q < e.w / 2; ++q) {
                    const float m = std::max(std::max(x(c, 2 * r, 2 * q), x(c, 2 * r, 2 * q + 1)), std::max(x(c, 2 * r + 1, 2 * q), x(c, 2 * r + 1, 2 * q + 1)));
                    ok = ok && y(c, r, q) == m;
                }
        CHECK(ok);
        CHECK(halo_is_zero(y));
        SigmoidOf<17> sig;
        Tensor<17> s(e);
        sig.forward(x.cview(), s.view(), ctx);
        double err = 0;
        for (std::size_t c = 0; c < 17; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) err = std::max(err, std::abs(double(s(c, r, q)) - 1.0 / (1.0 + std::exp(-double(x(c, r, q))))));
        CHECK(err < 1e-6);
    }
    MaxPool2Of<3> pool;
    Tensor<3> odd(5, 7), out(2, 3);
    Context<float> ctx;
    CHECK_THROWS_AS(pool.forward(odd.cview(), out.view(), ctx), std::invalid_argument);
}
}  // namespace test_nn_kernels
