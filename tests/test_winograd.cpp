// Winograd F(m×1, 3×3) convolution (kernels/conv3x3_winograd.hpp): the transforms' identity in
// double, and the kernel against a double-precision direct reference over awkward shapes
// (channel counts that are not multiples of the vector width or of the register block; sizes
// from 1×1 to 4096 wide, heights that are not multiples of m), with activations, accumulation,
// the adjoint packing, the halo invariant and thread-count independence.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"

#include <cmath>
#include <random>
#include <vector>

namespace test_winograd {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;
using test_helpers::halo_is_zero;
using test_helpers::randomise;

namespace {

template <int M>
double transform_identity_error() {
    constexpr auto& w = kernels::winograd_f3<M>;
    constexpr int n = M + 2;
    std::mt19937_64 g(M);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0;
    for (int trial = 0; trial < 20; ++trial) {
        double d[n], k[3], gk[n], bd[n];
        for (double& v : d) v = u(g);
        for (double& v : k) v = u(g);
        for (int j = 0; j < n; ++j) {
            gk[j] = bd[j] = 0;
            for (int r = 0; r < 3; ++r) gk[j] += w.G[j][r] * k[r];
            for (int l = 0; l < n; ++l) bd[j] += w.BT[j][l] * d[l];
        }
        for (int i = 0; i < M; ++i) {
            double y = 0, ref = 0;
            for (int j = 0; j < n; ++j) y += w.AT[i][j] * gk[j] * bd[j];
            for (int r = 0; r < 3; ++r) ref += k[r] * d[i + r];
            worst = std::max(worst, std::abs(y - ref));
        }
    }
    return worst;
}

// Float error of F(m×1, 3×3) relative to Σ|w|·|x| (the size of the sum): the transforms grow
// the rounding error by roughly the size of their coefficients (measured worst cases over
// this suite: 3.6e-8, 1.4e-7 and 2.0e-7 of the sum's size for m = 2, 4, 6).
template <int M>
constexpr double relative_tolerance() {
    return M == 2 ? 2e-7 : M == 4 ? 5e-7 : 1e-6;
}

/// Runs the Winograd kernel (and the reference in double) and checks output, halo and the
/// independence of the thread count; `accumulate` adds into a pre-filled output.
template <int M, std::size_t I, std::size_t O, class Act = act::Identity>
void check_winograd(Extent e, bool accumulate = false, bool transpose_flip = false) {
    CAPTURE(M);
    CAPTURE(I);
    CAPTURE(O);
    CAPTURE(e.h);
    CAPTURE(e.w);
    CAPTURE(accumulate);
    CAPTURE(transpose_flip);
    // With transpose_flip the weights are those of an O→I convolution, packed as its adjoint I→O.
    const std::size_t wo = transpose_flip ? I : O, wi = transpose_flip ? O : I;
    std::vector<float> w(wo * wi * 9), b(O);
    randomise(std::span<float>(w), 100 + I * 7 + O, 0.5);
    randomise(std::span<float>(b), 200 + O, 0.5);
    Tensor<I> x(e);
    randomise(x, 300 + e.w);
    Tensor<O> y0(e);
    if (accumulate) randomise(y0, 400);

    // The convolution that is packed, as plain OIHW weights for the reference.
    std::vector<double> wref(O * I * 9);
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t i = 0; i < I; ++i)
            for (std::size_t t = 0; t < 9; ++t)
                wref[(o * I + i) * 9 + t] = transpose_flip ? double(w[(i * wi + o) * 9 + (8 - t)]) : double(w[(o * I + i) * 9 + t]);
    Tensor<I, double> xd(e);
    Tensor<O, double> ref(e);
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) xd(c, r, q) = x(c, r, q);
    std::vector<double> bd(b.begin(), b.end());
    kernels::conv3x3_forward_reference<double, act::Identity>(kernels::Planes<const double>::of(xd.cview()),
                                                              kernels::Planes<double>::of(ref.view()), wref.data(),
                                                              accumulate || transpose_flip ? nullptr : bd.data());

    std::vector<float> packed(kernels::packed_conv3x3_winograd_size<float, M>(wo, wi, transpose_flip));
    kernels::pack_conv3x3_winograd<float, M>(w.data(), wo, wi, transpose_flip, packed.data());
    const float* bias = accumulate || transpose_flip ? nullptr : b.data();

    Tensor<O> got[2];
    for (std::size_t threads = 1; threads <= 2; ++threads) {
        set_num_threads(threads);
        const kernels::WinogradPlan<float, M> plan(e, I, threads);
        std::vector<float> scratch(plan.scratch_size());
        Tensor<O>& y = got[threads - 1];
        y.resize(e);
        copy<O, float>(y0.cview(), y.view());
        kernels::conv3x3_winograd_forward<float, M, Act>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(y.view()),
                                                         packed.data(), bias, plan, scratch.data(), accumulate);
    }
    set_num_threads(0);
    CHECK(max_abs_diff(got[0].cview(), got[1].cview()) == 0.0);
    CHECK(halo_is_zero(got[0]));

    double worst = 0;
    const double size = 9.0 * double(I) * 0.5 + 0.5;  // bound on Σ|w|·|x| + |b|
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) {
                const double expect = Act::apply_scalar(float(ref(o, r, q) + (accumulate ? double(y0(o, r, q)) : 0.0)));
                worst = std::max(worst, std::abs(double(got[0](o, r, q)) - expect));
            }
    CHECK(worst <= relative_tolerance<M>() * size);
}

template <int M>
void check_shapes() {
    for (Extent e : {Extent{1, 1}, Extent{4, 4}, Extent{5, 7}, Extent{13, 31}, Extent{64, 48}}) {
        check_winograd<M, 1, 1>(e);
        check_winograd<M, 3, 5, act::ReLU>(e);
        check_winograd<M, 17, 7>(e);
        check_winograd<M, 8, 13, act::Sigmoid>(e);
    }
    check_winograd<M, 64, 17, act::ReLU>(Extent{9, 40});
    check_winograd<M, 64, 7>(Extent{7, 1000});  // several column chunks, the last one partial
    check_winograd<M, 5, 3>(Extent{3, 4096});
    check_winograd<M, 3, 5>(Extent{4096, 2});
}

}  // namespace

TEST_CASE("Winograd F(m,3) transforms reproduce the 3-tap correlation (double precision)") {
    CHECK(transform_identity_error<2>() < 1e-13);
    CHECK(transform_identity_error<4>() < 1e-13);
    CHECK(transform_identity_error<6>() < 1e-12);
}

TEST_CASE("Winograd F(2x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<2>(); }
TEST_CASE("Winograd F(4x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<4>(); }
TEST_CASE("Winograd F(6x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<6>(); }

TEST_CASE("Winograd convolution: accumulation and the adjoint packing (input gradient)") {
    for (Extent e : {Extent{5, 7}, Extent{13, 31}}) {
        check_winograd<4, 17, 7>(e, true);
        check_winograd<4, 17, 7>(e, false, true);
        check_winograd<6, 3, 20>(e, true, true);
        check_winograd<2, 9, 4>(e, true, true);
    }
}

TEST_CASE("Winograd convolution refuses a plan made for another shape") {
    const Extent e{8, 8};
    Tensor<3> x(e), y(e);
    std::vector<float> packed(kernels::packed_conv3x3_winograd_size<float, 4>(3, 3, false));
    const kernels::WinogradPlan<float, 4> wrong(Extent{16, 8}, 3, 1);
    std::vector<float> scratch(wrong.scratch_size());
    auto run = [&] {
        kernels::conv3x3_winograd_forward<float, 4>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(y.view()),
                                                    packed.data(), nullptr, wrong, scratch.data());
    };
    CHECK_THROWS_WITH_AS(run(), doctest::Contains("plan was made for another shape"), std::invalid_argument);
    using Plan4 = kernels::WinogradPlan<float, 4>;
    CHECK_THROWS_WITH_AS(Plan4(Extent{0, 8}, 3, 1), doctest::Contains("empty input"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(Plan4(Extent{8, 8}, 0, 1), doctest::Contains("empty input"), std::invalid_argument);
}

TEST_CASE("Conv3x3 layer: the Winograd and direct algorithms agree (forward, input and weight gradients), whichever is set") {
    // 17 -> 9 channels: the rule picks Winograd for the forward (17 -> 9), direct for the adjoint
    // (9 -> 17); forcing one algorithm covers both paths in both directions.
    REQUIRE(conv3x3_rule(17, 9) == Conv3x3Algorithm::winograd);
    REQUIRE(conv3x3_rule(9, 17) == Conv3x3Algorithm::direct);
    REQUIRE(conv3x3_rule(2, 16) == Conv3x3Algorithm::direct);
    REQUIRE(conv3x3_rule(16, 1) == Conv3x3Algorithm::direct);
    // Identity activation: dx then depends on dy only, not on y's rounding (a ReLU mask could
    // differ between the algorithms).
    const Extent e{11, 37};
    Conv3x3<17, 9> conv;
    randomise(conv.weights(), 5, 0.3);
    randomise(conv.bias(), 6, 0.3);
    Tensor<17> x(e);
    randomise(x, 7);
    Tensor<9> dy(e);
    randomise(dy, 8);
    Context<float> ctx;
    struct Result {
        Tensor<9> y;
        Tensor<17> dx;
        std::vector<float> gw;
    };
    // prepare_first: pack for `a`; otherwise keep the packs as they are (made for another algorithm).
    auto run = [&](Conv3x3Algorithm a, bool prepare_first) {
        set_conv3x3_algorithm(a);
        if (prepare_first) conv.prepare();
        Result r{Tensor<9>(e), Tensor<17>(e), {}};
        conv.forward(x.cview(), r.y.view(), ctx);
        Tensor<9> dys(e);
        copy<9, float>(dy.cview(), dys.view());
        conv.zero_grad();
        NoCache c;
        conv.backward(x.cview(), r.y.cview(), dys.view(), r.dx.view(), c, ctx, GradMode::overwrite);
        r.gw.assign(conv.weight_grad().begin(), conv.weight_grad().end());
        CHECK(halo_is_zero(r.y));
        CHECK(halo_is_zero(r.dx));
        return r;
    };
    const Result direct = run(Conv3x3Algorithm::direct, true);
    const Result wino = run(Conv3x3Algorithm::winograd, true);
    const Result automatic = run(Conv3x3Algorithm::automatic, true);
    // Prepared (both packs fresh) for the rule's algorithm, then run with another one: the forward
    // packs per call and the backward remakes the adjoint pack; the same results as direct.
    REQUIRE(conv.prepared());
    const Result switched = run(Conv3x3Algorithm::direct, false);
    // And stale packs (weights touched) with the rule: packs per call, the same as prepared.
    conv.mark_stale();
    const Result stale = run(Conv3x3Algorithm::automatic, false);
    set_conv3x3_algorithm(Conv3x3Algorithm::automatic);
    const double size_y = 9.0 * 17 * 0.3 + 0.3, size_dx = 9.0 * 9 * 0.3;
    CHECK(max_abs_diff(direct.y.cview(), wino.y.cview()) <= 5e-7 * size_y);
    CHECK(max_abs_diff(direct.dx.cview(), wino.dx.cview()) <= 5e-7 * size_dx);
    CHECK(max_abs_diff(wino.y.cview(), automatic.y.cview()) == 0.0);
    CHECK(max_abs_diff(direct.dx.cview(), automatic.dx.cview()) == 0.0);  // the adjoint 9 -> 17 is direct under the rule
    CHECK(max_abs_diff(direct.y.cview(), switched.y.cview()) == 0.0);
    CHECK(max_abs_diff(direct.dx.cview(), switched.dx.cview()) == 0.0);
    CHECK(max_abs_diff(automatic.y.cview(), stale.y.cview()) == 0.0);
    CHECK(max_abs_diff(automatic.dx.cview(), stale.dx.cview()) == 0.0);
    // The weight gradient does not depend on the algorithm at all (the activation is the identity).
    CHECK(direct.gw == wino.gw);
    CHECK(direct.gw == automatic.gw);
}

}  // namespace test_winograd
