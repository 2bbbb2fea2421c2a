// SPDX-License-Identifier: MIT
// Winograd F(m×1, 3×3) and F(4×4, 3×3) convolution (kernels/conv3x3_winograd.hpp,
// conv3x3_winograd2d.hpp): the transforms' identity in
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

// The kernels under test: F(m×1, 3×3) for m = 2, 4, 6 and F(4×4, 3×3), each with its packing,
// plan and float error relative to Σ|w|·|x| (the size of the sum). The transforms grow the
// rounding error by roughly the size of their coefficients (measured worst cases over this
// suite: 3.6e-8, 1.4e-7 and 2.0e-7 of the sum's size for m = 2, 4, 6; 7.3e-7 for 4×4, whose
// transforms act in both directions).
template <int M>
struct Winograd1D {
    static constexpr double tolerance = M == 2 ? 2e-7 : M == 4 ? 5e-7 : 1e-6;
    static std::size_t packed_size(std::size_t o, std::size_t i, bool tf) { return kernels::packed_conv3x3_winograd_size<float, M>(o, i, tf); }
    static void pack(const float* w, std::size_t o, std::size_t i, bool tf, float* p) { kernels::pack_conv3x3_winograd<float, M>(w, o, i, tf, p); }
    template <class Act>
    static void run(kernels::Planes<const float> x, kernels::Planes<float> y, const float* packed, const float* bias, std::size_t threads,
                    bool accumulate) {
        const kernels::WinogradPlan<float, M> plan(x.extent, x.channels, threads);
        std::vector<float> scratch(plan.scratch_size());
        kernels::conv3x3_winograd_forward<float, M, Act>(x, y, packed, bias, plan, scratch.data(), accumulate);
    }
};
struct Winograd2D {
    static constexpr double tolerance = 1e-6;
    static std::size_t packed_size(std::size_t o, std::size_t i, bool tf) { return kernels::packed_conv3x3_winograd2d_size<float>(o, i, tf); }
    static void pack(const float* w, std::size_t o, std::size_t i, bool tf, float* p) { kernels::pack_conv3x3_winograd2d<float>(w, o, i, tf, p); }
    template <class Act>
    static void run(kernels::Planes<const float> x, kernels::Planes<float> y, const float* packed, const float* bias, std::size_t threads,
                    bool accumulate) {
        const kernels::Winograd2DPlan<float> plan(x.extent, x.channels, threads);
        std::vector<float> scratch(plan.scratch_size());
        kernels::conv3x3_winograd2d_forward<float, Act>(x, y, packed, bias, plan, scratch.data(), accumulate);
    }
};

/// Runs a Winograd kernel (and the reference in double) and checks output, halo and the
/// independence of the thread count; `accumulate` adds into a pre-filled output.
template <class K, std::size_t I, std::size_t O, class Act = act::Identity>
void check_winograd(Extent e, bool accumulate = false, bool transpose_flip = false) {
    CAPTURE(K::tolerance);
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

    std::vector<float> packed(K::packed_size(wo, wi, transpose_flip));
    K::pack(w.data(), wo, wi, transpose_flip, packed.data());
    const float* bias = accumulate || transpose_flip ? nullptr : b.data();

    Tensor<O> got[3];
    for (std::size_t threads = 1; threads <= 3; ++threads) {
        set_num_threads(threads);
        Tensor<O>& y = got[threads - 1];
        y.resize(e);
        copy<O, float>(y0.cview(), y.view());
        K::template run<Act>(kernels::Planes<const float>::of(x.cview()), kernels::Planes<float>::of(y.view()), packed.data(), bias, threads,
                             accumulate);
    }
    set_num_threads(0);
    CHECK(max_abs_diff(got[0].cview(), got[1].cview()) == 0.0);
    CHECK(max_abs_diff(got[0].cview(), got[2].cview()) == 0.0);
    CHECK(halo_is_zero(got[0]));

    double worst = 0;
    const double size = 9.0 * double(I) * 0.5 + 0.5;  // bound on Σ|w|·|x| + |b|
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) {
                const double expect = Act::apply_scalar(float(ref(o, r, q) + (accumulate ? double(y0(o, r, q)) : 0.0)));
                worst = std::max(worst, std::abs(double(got[0](o, r, q)) - expect));
            }
    CAPTURE(worst / size);
    CHECK(worst <= K::tolerance * size);
}

template <class K>
void check_shapes() {
    for (Extent e : {Extent{1, 1}, Extent{4, 4}, Extent{5, 7}, Extent{13, 31}, Extent{64, 48}}) {
        check_winograd<K, 1, 1>(e);
        check_winograd<K, 3, 5, act::ReLU>(e);
        check_winograd<K, 17, 7>(e);
        check_winograd<K, 8, 13, act::Sigmoid>(e);
    }
    check_winograd<K, 64, 17, act::ReLU>(Extent{9, 40});
    check_winograd<K, 64, 7>(Extent{7, 1000});  // several column chunks, the last one partial
    check_winograd<K, 5, 3>(Extent{3, 4096});
    check_winograd<K, 3, 5>(Extent{4096, 2});
}

}  // namespace

TEST_CASE("Winograd F(m,3) transforms reproduce the 3-tap correlation (double precision)") {
    CHECK(transform_identity_error<2>() < 1e-13);
    CHECK(transform_identity_error<4>() < 1e-13);
    CHECK(transform_identity_error<6>() < 1e-12);
}

TEST_CASE("Winograd F(2x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<Winograd1D<2>>(); }
TEST_CASE("Winograd F(4x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<Winograd1D<4>>(); }
TEST_CASE("Winograd F(6x1,3x3) convolution matches the direct reference over awkward shapes") { check_shapes<Winograd1D<6>>(); }
TEST_CASE("Winograd F(4x4,3x3) convolution matches the direct reference over awkward shapes") {
    check_shapes<Winograd2D>();
    // Widths around the group (4 vectors of tiles) and the readable row end: every edge case of
    // the zero-padded copy; heights that leave 1-3 rows of the last tile row.
    for (std::size_t w : {63, 64, 65, 66, 67, 68, 127, 128, 129, 190, 191, 192, 193, 250, 256})
        check_winograd<Winograd2D, 6, 7, act::ReLU>(Extent{w % 7 + 5, w});
    // Many groups per task, tasks that end mid-row, 128 input channels (one or two groups a task).
    check_winograd<Winograd2D, 16, 16>(Extent{37, 300});
    check_winograd<Winograd2D, 128, 9, act::ReLU>(Extent{17, 70});
}

TEST_CASE("Winograd convolution: accumulation and the adjoint packing (input gradient)") {
    for (Extent e : {Extent{5, 7}, Extent{13, 31}}) {
        check_winograd<Winograd1D<4>, 17, 7>(e, true);
        check_winograd<Winograd1D<4>, 17, 7>(e, false, true);
        check_winograd<Winograd1D<6>, 3, 20>(e, true, true);
        check_winograd<Winograd1D<2>, 9, 4>(e, true, true);
        check_winograd<Winograd2D, 17, 7>(e, true);
        check_winograd<Winograd2D, 17, 7>(e, false, true);
        check_winograd<Winograd2D, 3, 20>(e, true, true);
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
    // 16 → 16 and wider: F(4×4) where its gathers are permutes, else F(4×1).
    REQUIRE(conv3x3_rule(16, 16) == (simd::fast_interleave4<float> ? Conv3x3Algorithm::winograd_2d : Conv3x3Algorithm::winograd));
    REQUIRE(conv3x3_rule(128, 64) == conv3x3_rule(16, 16));
    REQUIRE(conv3x3_rule<double>(16, 16) == Conv3x3Algorithm::winograd);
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
    const Result wino2d = run(Conv3x3Algorithm::winograd_2d, true);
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
    CHECK(max_abs_diff(direct.y.cview(), wino2d.y.cview()) <= 1e-6 * size_y);
    CHECK(max_abs_diff(direct.dx.cview(), wino2d.dx.cview()) <= 1e-6 * size_dx);
    CHECK(max_abs_diff(wino.y.cview(), automatic.y.cview()) == 0.0);
    CHECK(max_abs_diff(direct.dx.cview(), automatic.dx.cview()) == 0.0);  // the adjoint 9 -> 17 is direct under the rule
    CHECK(max_abs_diff(direct.y.cview(), switched.y.cview()) == 0.0);
    CHECK(max_abs_diff(direct.dx.cview(), switched.dx.cview()) == 0.0);
    CHECK(max_abs_diff(automatic.y.cview(), stale.y.cview()) == 0.0);
    CHECK(max_abs_diff(automatic.dx.cview(), stale.dx.cview()) == 0.0);
    // The weight gradient does not depend on the algorithm at all (the activation is the identity).
    CHECK(direct.gw == wino.gw);
    CHECK(direct.gw == automatic.gw);
    CHECK(direct.gw == wino2d.gw);
}

}  // namespace test_winograd
