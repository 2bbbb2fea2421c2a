// SPDX-License-Identifier: MIT
// The int8 convolution (kernels/conv3x3_int8.hpp, nn/precision.hpp): quantisation and the VNNI
// kernel against scalar references bit for bit, the int8 layer against fp32 within the bound the
// quantisation guarantees, over awkward shapes (channels 1, 3, 5, 17, 33; output blocks 1, 5, 7,
// 13; sizes 1x1, 3x5, 17x33, 40x70), the extremes (zero, huge and negative inputs), and the shipped
// model in int8 against fp32 and on stiff inputs.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"
#include "tensor_test_helpers.hpp"

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace test_nn_int8 {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;
using test_helpers::halo_is_zero;
using test_helpers::randomise;

namespace {

// The int8 kernel's quantised input and output for a layer's weights, and the same through the
// scalar reference from the unpacked values; both must agree bit for bit.
template <std::size_t I, std::size_t O, class Act>
void check_kernel_against_reference(Extent e, std::uint64_t seed) {
    CAPTURE(I);
    CAPTURE(O);
    CAPTURE(e.h);
    CAPTURE(e.w);
    Tensor<I> x(e);
    randomise(x, seed, 0.0, 2.0);
    std::vector<float> w(O * I * 9), b(O);
    std::mt19937_64 g(seed + 1);
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (float& v : w) v = u(g);
    for (float& v : b) v = u(g);
    // Channel c's values in [0, 2·(c+1)/I): ranges that differ per channel.
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t y = 0; y < e.h; ++y)
            for (std::size_t xx = 0; xx < e.w; ++xx) x(c, y, xx) *= c == 1 ? 0.0f : float(c + 1) / float(I);  // channel 1 dead
    const auto in = kernels::Planes<const float>::of(x.cview());
    std::vector<kernels::ValueRange> ranges(I);
    std::vector<float> s_in(I);
    std::vector<std::uint8_t> qbuf(kernels::QuantisedPlanes::bytes(e, I), 0xAB);  // garbage: every byte must be written
    const auto qp = kernels::QuantisedPlanes::over(qbuf.data(), e, I);
    REQUIRE(kernels::measure_activations(in, ranges.data(), s_in.data()));
    std::vector<float> inv(I);
    for (std::size_t c = 0; c < I; ++c) inv[c] = kernels::inverse_scale(s_in[c]);
    REQUIRE(kernels::quantise(in, inv.data(), qp));
    bool ranges_match = true;
    for (std::size_t c = 0; c < I; ++c) {
        float lo = x(c, 0, 0), hi = lo;
        for (std::size_t y = 0; y < e.h; ++y)
            for (std::size_t xx = 0; xx < e.w; ++xx) lo = std::min(lo, x(c, y, xx)), hi = std::max(hi, x(c, y, xx));
        double sum = 0;
        for (std::size_t y = 0; y < e.h; ++y)
            for (std::size_t xx = 0; xx < e.w; ++xx) sum += x(c, y, xx);
        const double mean = sum / double(e.h * e.w);
        ranges_match = ranges_match && ranges[c].min == lo && ranges[c].max == hi && std::abs(ranges[c].mean - mean) <= 1e-6 * (1 + mean) &&
                       s_in[c] == kernels::activation_scale(hi);
    }
    CHECK(ranges_match);
    // Quantised values, and zeros everywhere else in each quad plane (halo, missing channels).
    std::vector<std::uint8_t> q(I * e.h * e.w);
    bool halo_zero = true, values_match = true;
    for (std::size_t j = 0; j < qp.quads; ++j)
        for (std::ptrdiff_t y = -1; y <= static_cast<std::ptrdiff_t>(e.h); ++y) {
            const std::uint8_t* row = qp.row(j, y) - kernels::QuantisedPlanes::pad * 4;
            for (std::size_t px = 0; px < qp.stride; ++px)
                for (std::size_t k = 0; k < 4; ++k) {
                    const std::size_t c = 4 * j + k;
                    const std::ptrdiff_t xx = static_cast<std::ptrdiff_t>(px) - static_cast<std::ptrdiff_t>(kernels::QuantisedPlanes::pad);
                    const bool inside = c < I && y >= 0 && y < static_cast<std::ptrdiff_t>(e.h) && xx >= 0 && xx < static_cast<std::ptrdiff_t>(e.w);
                    const std::uint8_t v = row[px * 4 + k];
                    if (!inside) {
                        halo_zero = halo_zero && v == 0;
                        continue;
                    }
                    const std::uint8_t expect = kernels::quantise_activation(x(c, std::size_t(y), std::size_t(xx)), kernels::inverse_scale(s_in[c]));
                    values_match = values_match && v == expect;
                    q[(c * e.h + std::size_t(y)) * e.w + std::size_t(xx)] = v;
                }
        }
    CHECK(halo_zero);
    CHECK(values_match);
    // Weights: scales, the packed words' bytes and the reference's s8 values.
    std::vector<float> ws(O);
    kernels::conv3x3_int8_weight_scales(w.data(), O, I, s_in.data(), ws.data());
    std::vector<std::int32_t> packed(kernels::packed_conv3x3_int8_size(O, I));
    kernels::pack_conv3x3_int8(w.data(), O, I, s_in.data(), ws.data(), packed.data());
    std::vector<std::int8_t> k(w.size());
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t i = 0; i < I; ++i)
            for (std::size_t t = 0; t < 9; ++t)
                k[(o * I + i) * 9 + t] =
                    kernels::quantise_weight(kernels::folded_weight(w[(o * I + i) * 9 + t], s_in[i]), kernels::inverse_scale(ws[o]));
    Tensor<O> y(e), yr(e);
    kernels::conv3x3_int8_forward<Act>(qp, kernels::Planes<float>::of(y.view()), packed.data(), ws.data(), b.data());
    kernels::conv3x3_int8_reference<Act>(q.data(), I, e, k.data(), O, ws.data(), b.data(), kernels::Planes<float>::of(yr.view()));
    CHECK(max_abs_diff(y.cview(), yr.cview()) == 0.0);
    CHECK(halo_is_zero(y));
    // Quantised band by band, fused with the convolution: the same bits for bands of every height
    // (band edges at every row offset, one band, many) and any thread count.
    bool banded_match = true, banded_halo = true;
    const std::size_t threads_before = num_threads();
    for (std::size_t threads : {1, 2, 3})
        for (std::size_t rows : {std::size_t(0), std::size_t(1), std::size_t(2), std::size_t(3), std::size_t(5), e.h}) {
            const kernels::Int8Bands bands = rows == 0 ? kernels::Int8Bands(e, I, threads) : kernels::Int8Bands(e, I, threads, rows);
            std::vector<std::uint8_t> scratch(bands.scratch_bytes(), 0xAB);
            Tensor<O> yb(e);
            set_num_threads(threads);
            REQUIRE(kernels::conv3x3_int8_forward_banded<Act>(in, inv.data(), kernels::Planes<float>::of(yb.view()), packed.data(), ws.data(),
                                                              b.data(), bands, scratch.data()));
            banded_match = banded_match && max_abs_diff(yb.cview(), y.cview()) == 0.0;
            banded_halo = banded_halo && halo_is_zero(yb);
        }
    set_num_threads(threads_before);
    CHECK(banded_match);
    CHECK(banded_halo);
}

// The bound of the quantisation: with q = x/s[c] + e_q and k = w·s[c]/s_w + e_k (|e_q|, |e_k| ≤ ½),
// s_w·q·k = w·x + x·e_k·s_w/s[c] + e_q·w·s[c] + e_q·e_k·s_w, so |y_int8 − y_fp32| ≤
// Σ_taps |x|·s_w/(2·s[c]) + |w|·s[c]/2 + s_w/4 per output (the activation is 1-Lipschitz), plus
// the float rounding of the sums (2e-6 relative to Σ|w·x|, 1e-5 absolute), plus what the bias
// correction moves: at most Σ_c mean(x[c])·9·s_w/(2·s[c]).
template <std::size_t I, std::size_t O>
void check_layer_bound(Extent e, std::uint64_t seed) {
    CAPTURE(I);
    CAPTURE(O);
    CAPTURE(e.h);
    CAPTURE(e.w);
    Conv3x3<I, O, act::ReLU> conv;
    randomise(conv.weights(), seed, 0.3);
    randomise(conv.bias(), seed + 1, 0.3);
    conv.prepare();
    Tensor<I> x(e);
    randomise(x, seed + 2, 0.0, 1.5);
    for (std::size_t c = 0; c < I; ++c)  // ranges that differ per channel
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) x(c, r, q) *= float(1 + c % 5) / 5.0f;
    // A dead channel (all zero, as ReLU leaves some): its scale is 0 and must not spoil the others.
    for (std::size_t r = 0; r < e.h; ++r)
        for (std::size_t q = 0; q < e.w; ++q) x(I / 2, r, q) = 0.0f;
    Tensor<O> y32(e), y8(e), y8_stale(e);
    Context<float> ctx32, ctx8;
    ctx8.precision = Precision::int8;
    conv.forward(x.cview(), y32.view(), ctx32);
    conv.forward(x.cview(), y8.view(), ctx8);
    CHECK(halo_is_zero(y8));
    const auto w = std::as_const(conv).weights();
    std::vector<float> s_in(I);
    for (std::size_t c = 0; c < I; ++c) {
        float m = 0;
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) m = std::max(m, x(c, r, q));
        s_in[c] = kernels::activation_scale(m);
    }
    std::vector<float> ws(O);
    kernels::conv3x3_int8_weight_scales(w.data(), O, I, s_in.data(), ws.data());
    std::vector<double> mean(I, 0.0);
    for (std::size_t c = 0; c < I; ++c) {
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) mean[c] += x(c, r, q);
        mean[c] /= double(e.h * e.w);
    }
    double worst = 0;  // the largest error as a fraction of its bound
    for (std::size_t o = 0; o < O; ++o)
        for (std::ptrdiff_t r = 0; r < static_cast<std::ptrdiff_t>(e.h); ++r)
            for (std::ptrdiff_t q = 0; q < static_cast<std::ptrdiff_t>(e.w); ++q) {
                double bound = 1e-5, magnitude = 0;
                for (std::size_t i = 0; i < I; ++i)
                    if (s_in[i] > 0) bound += mean[i] * 9 * double(ws[o]) / (2 * double(s_in[i]));
                for (std::size_t i = 0; i < I; ++i)
                    for (std::ptrdiff_t ky = 0; ky < 3; ++ky)
                        for (std::ptrdiff_t kx = 0; kx < 3; ++kx) {
                            const std::ptrdiff_t yy = r + ky - 1, xx = q + kx - 1;
                            if (yy < 0 || xx < 0 || yy >= static_cast<std::ptrdiff_t>(e.h) || xx >= static_cast<std::ptrdiff_t>(e.w)) continue;
                            const double wv = std::abs(double(w[((o * I + i) * 3 + std::size_t(ky)) * 3 + std::size_t(kx)]));
                            const double xv = x(i, std::size_t(yy), std::size_t(xx));
                            if (s_in[i] > 0) bound += xv * ws[o] / (2 * s_in[i]) + wv * s_in[i] / 2 + double(ws[o]) / 4;
                            magnitude += wv * xv;
                        }
                bound += 2e-6 * magnitude;
                const double err = std::abs(double(y8(o, std::size_t(r), std::size_t(q))) - double(y32(o, std::size_t(r), std::size_t(q))));
                worst = std::max(worst, err / bound);
            }
    CHECK(worst <= 1.0);
    CHECK(max_abs_diff(y8.cview(), y32.cview()) > 0.0);  // it did run in int8
    // And the scales are chosen well, whatever the bound: within 2 % of the output's range.
    double range = 0;
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) range = std::max(range, double(std::abs(y32(o, r, q))));
    CHECK(max_abs_diff(y8.cview(), y32.cview()) <= 0.02 * range);
    // Stale weights (packed per call) give the prepared pack's bits; so does another thread count.
    conv.weights()[0] = conv.weights()[0];  // marks the packs stale
    REQUIRE(!conv.prepared());
    conv.forward(x.cview(), y8_stale.view(), ctx8);
    CHECK(max_abs_diff(y8.cview(), y8_stale.cview()) == 0.0);
    const std::size_t threads = num_threads();
    set_num_threads(1);
    Tensor<O> y8_one(e);
    conv.forward(x.cview(), y8_one.view(), ctx8);
    set_num_threads(threads);
    CHECK(max_abs_diff(y8.cview(), y8_one.cview()) == 0.0);
}

}  // namespace

TEST_CASE("precision names and requests") {
    CHECK(parse_precision("fp32") == PrecisionRequest::fp32);
    CHECK(parse_precision("int8") == PrecisionRequest::int8);
    CHECK(parse_precision("auto") == PrecisionRequest::automatic);
    CHECK_THROWS_WITH_AS(parse_precision("bf17"), "unknown precision 'bf17' (expected fp32, int8 or auto)", std::invalid_argument);
    CHECK(resolve(PrecisionRequest::fp32) == Precision::fp32);
    if (kernels::int8_supported()) {
        CHECK(resolve(PrecisionRequest::int8) == Precision::int8);
        CHECK(resolve(PrecisionRequest::automatic) == Precision::int8);
    } else {
        CHECK_THROWS_AS(resolve(PrecisionRequest::int8), std::runtime_error);
        CHECK(resolve(PrecisionRequest::automatic) == Precision::fp32);
    }
}

TEST_CASE("int8 conv3x3: quantisation and the VNNI kernel equal the scalar reference bit for bit") {
    if (!kernels::int8_supported()) {
        // Without the instructions the kernels refuse to run (the layer never calls them: below).
        Tensor<4> x(Extent{4, 4});
        kernels::ValueRange r[4];
        float scales[4];
        std::vector<std::uint8_t> q(kernels::QuantisedPlanes::bytes(x.extent(), 4));
        CHECK_THROWS_AS(kernels::measure_activations(kernels::Planes<const float>::of(x.cview()), r, scales), std::logic_error);
        CHECK_THROWS_AS(kernels::quantise(kernels::Planes<const float>::of(x.cview()), scales, kernels::QuantisedPlanes::over(q.data(), x.extent(), 4)),
                        std::logic_error);
        return;
    }
    check_kernel_against_reference<1, 1, act::Identity>({1, 1}, 1);
    check_kernel_against_reference<3, 5, act::ReLU>({3, 5}, 2);
    check_kernel_against_reference<4, 6, act::ReLU>({16, 16}, 3);
    check_kernel_against_reference<5, 7, act::Identity>({17, 33}, 4);
    check_kernel_against_reference<17, 13, act::ReLU>({40, 70}, 5);
    check_kernel_against_reference<33, 12, act::ReLU>({9, 65}, 6);
}

TEST_CASE("int8 Conv3x3 layer: within the quantisation bound of fp32, same bits stale or prepared and on any thread count") {
    if (!kernels::int8_supported()) {
        // An int8 context runs fp32 bit for bit on a CPU without the instructions.
        Conv3x3<8, 8, act::ReLU> conv;
        randomise(conv.weights(), 3, 0.3);
        Tensor<8> x(Extent{9, 11});
        randomise(x, 4, 0.0, 1.0);
        Tensor<8> y32(x.extent()), y8(x.extent());
        Context<float> c32, c8;
        c8.precision = Precision::int8;
        conv.forward(x.cview(), y32.view(), c32);
        conv.forward(x.cview(), y8.view(), c8);
        CHECK(max_abs_diff(y8.cview(), y32.cview()) == 0.0);
        return;
    }
    check_layer_bound<4, 6>({5, 7}, 10);
    check_layer_bound<8, 8>({17, 33}, 20);
    check_layer_bound<17, 13>({31, 18}, 30);
    check_layer_bound<32, 16>({24, 48}, 40);
}

TEST_CASE("int8 bias correction: a constant input gives fp32's output away from the border") {
    // A constant channel quantises exactly (q = 255), so the only error left is the weights' rounding,
    // whose mean the correction removes: exact up to float rounding where all 9 taps are inside.
    if (!kernels::int8_supported()) return;  // the layer runs fp32: covered by the test above
    Conv3x3<12, 7, act::Identity> conv;
    randomise(conv.weights(), 21, 0.4);
    randomise(conv.bias(), 22, 0.2);
    conv.prepare();
    const Extent e{9, 37};
    Tensor<12> x(e);
    for (std::size_t c = 0; c < 12; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) x(c, r, q) = 0.1f + 0.07f * float(c);
    Tensor<7> y32(e), y8(e);
    Context<float> c32, c8;
    c8.precision = Precision::int8;
    conv.forward(x.cview(), y32.view(), c32);
    conv.forward(x.cview(), y8.view(), c8);
    double interior = 0, border = 0;
    for (std::size_t o = 0; o < 7; ++o)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) {
                const double d = std::abs(double(y8(o, r, q)) - double(y32(o, r, q)));
                const bool inside = r > 0 && q > 0 && r + 1 < e.h && q + 1 < e.w;
                double& worst = inside ? interior : border;
                worst = std::max(worst, d);
            }
    CHECK(interior <= 2e-6);
    CHECK(border > interior);  // the border has fewer taps: the correction is for the interior
}

TEST_CASE("int8 Conv3x3 layer at the extremes: zero, huge, negative and non-finite inputs") {
    Conv3x3<8, 5, act::ReLU> conv;
    randomise(conv.weights(), 5, 0.3);
    randomise(conv.bias(), 6, 0.3);
    conv.prepare();
    Context<float> c32, c8;
    c8.precision = Precision::int8;
    const Extent e{6, 19};
    Tensor<8> x(e);
    Tensor<5> y32(e), y8(e);
    SUBCASE("all zero: exactly act(bias)") {
        conv.forward(x.cview(), y8.view(), c8);
        conv.forward(x.cview(), y32.view(), c32);
        CHECK(max_abs_diff(y8.cview(), y32.cview()) == 0.0);
    }
    SUBCASE("huge values stay finite and within the bound's relative size") {
        randomise(x, 7, 0.0, 1e30);
        conv.forward(x.cview(), y8.view(), c8);
        conv.forward(x.cview(), y32.view(), c32);
        double m = 0;
        for (std::size_t c = 0; c < 5; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) {
                    REQUIRE(std::isfinite(y8(c, r, q)));
                    m = std::max(m, double(std::abs(y32(c, r, q))));
                }
        CHECK(max_abs_diff(y8.cview(), y32.cview()) <= 0.05 * m);
    }
    SUBCASE("a negative value: the layer runs in fp32, bit for bit") {
        randomise(x, 8, 0.0, 1.0);
        x(3, 2, 7) = -0.25f;
        conv.forward(x.cview(), y8.view(), c8);
        conv.forward(x.cview(), y32.view(), c32);
        CHECK(max_abs_diff(y8.cview(), y32.cview()) == 0.0);
    }
    SUBCASE("a NaN: the layer runs in fp32 (the NaN propagates as in fp32)") {
        randomise(x, 9, 0.0, 1.0);
        x(0, 0, 0) = std::nanf("");
        conv.forward(x.cview(), y8.view(), c8);
        conv.forward(x.cview(), y32.view(), c32);
        bool same = true;
        for (std::size_t c = 0; c < 5; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) {
                    const float a = y8(c, r, q), b = y32(c, r, q);
                    same = same && ((std::isnan(a) && std::isnan(b)) || a == b);
                }
        CHECK(same);
    }
}

TEST_CASE("int8 training passes stay fp32") {
    Conv3x3<8, 8, act::ReLU> conv;
    randomise(conv.weights(), 11, 0.3);
    Tensor<8> x(Extent{7, 9});
    randomise(x, 12, 0.0, 1.0);
    Tensor<8> y32(x.extent()), yt(x.extent());
    Context<float> c32, c8;
    c8.precision = Precision::int8;
    conv.forward(x.cview(), y32.view(), c32);
    NoCache cache;
    conv.forward_train(x.cview(), yt.view(), cache, c8);
    CHECK(max_abs_diff(yt.cview(), y32.cview()) == 0.0);
}

namespace {
const prodebnet::Model& shipped_model() {
    static const prodebnet::Model m = [] {
        const std::string path = std::string(PRODEB_SOURCE_DIR) + "/models/prodebnet_default.pdnm";
        return prodebnet::Model::load(prodebnet::read_model_file(path), path);
    }();
    return m;
}
bool finite_in_unit_range(const Image& p) {
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!(p[i] >= 0.0f && p[i] <= 1.0f)) return false;
    return true;
}
}  // namespace

TEST_CASE("the shipped model in int8: the scene's PSNR no more than 0.2 dB below fp32, SSIM within 0.002, the same bits on 1 and 2 threads") {
    const prodebnet::Model& model = shipped_model();
    // A tilted-plane scene: blur from 0 to 3 px across the image, attenuation 1/1.15² .. 1.
    const test_helpers::TiltedPlaneScene scene = test_helpers::tilted_plane_scene();
    const Image &t = scene.target, &observed = scene.observed, &ts = scene.scaled_target;
    const ForwardModel& f = scene.forward;
    const Precision p8 = resolve(PrecisionRequest::automatic);
    prodebnet::Model::Context ctx;
    const Image p32 = model.compensate(t, observed, ctx, Precision::fp32);
    const Image p8a = model.compensate(t, observed, ctx, p8);
    CHECK(ctx.precision == Precision::fp32);  // the call's precision does not stick to the context
    const std::size_t threads = num_threads();
    set_num_threads(1);
    const Image p8b = model.compensate(t, observed, ctx, p8);
    set_num_threads(threads);
    bool same = true;
    for (std::size_t i = 0; i < p8a.size(); ++i) same = same && p8a[i] == p8b[i];
    CHECK(same);
    const double psnr32 = psnr(f.apply(p32), ts), psnr8 = psnr(f.apply(p8a), ts);
    const double ssim32 = ssim(f.apply(p32), ts), ssim8 = ssim(f.apply(p8a), ts);
    INFO(std::string(to_string(p8)) << ": PSNR " << psnr8 << " against " << psnr32 << ", SSIM " << ssim8 << " against " << ssim32);
    // No worse than fp32 by more than 0.2 dB (calibrated, this scene scores 0.22 dB above it: the
    // quantisation's rounding happens to help), and the same SSIM to 0.002 either way.
    CHECK(psnr8 >= psnr32 - 0.2);
    CHECK(psnr8 <= psnr32 + 0.5);
    CHECK(std::abs(ssim8 - ssim32) <= 0.002);
    CHECK(finite_in_unit_range(p8a));
}

TEST_CASE("the shipped model in int8 on stiff inputs: black, white, saturated, maximal blur, 4x4 and odd sizes give P finite in [0, 1]") {
    const prodebnet::Model& model = shipped_model();
    const Precision p8 = resolve(PrecisionRequest::automatic);
    prodebnet::Model::Context ctx;
    auto check = [&](const Image& t, const Image& r, const char* what) {
        CAPTURE(what);
        const Image p = model.compensate(t, r, ctx, p8);
        CHECK(finite_in_unit_range(p));
        const Image p32 = model.compensate(t, r, ctx, Precision::fp32);
        double d = 0;
        for (std::size_t i = 0; i < p.size(); ++i) d = std::max(d, double(std::abs(p[i] - p32[i])));
        CHECK(d <= 0.1);  // the same picture, to a tenth of the range at the worst pixel
    };
    check(Image(64, 64, 0.0f), Image(64, 64, 0.0f), "black");
    check(Image(64, 64, 1.0f), Image(64, 64, 0.756f), "white");
    check(Image(48, 40, 1.0f), Image(48, 40, 3.0f), "saturated observation");
    check(Image(4, 4, 0.5f), Image(4, 4, 0.4f), "4x4");
    Image t(33, 17), r(33, 17);
    for (std::size_t i = 0; i < t.size(); ++i) {
        t[i] = float(i % 7) / 6.0f;
        r[i] = 0.6f * t[i] + 0.05f;
    }
    check(t, r, "33x17 odd");
    // Maximal blur: the observation is the target's mean everywhere (nothing of its detail left).
    Image tb(40, 56), rb(40, 56);
    double mean = 0;
    for (std::size_t i = 0; i < tb.size(); ++i) mean += tb[i] = float((i * 37) % 101) / 100.0f;
    mean /= double(tb.size());
    for (std::size_t i = 0; i < rb.size(); ++i) rb[i] = float(0.8 * mean);
    check(tb, rb, "maximal blur");
}

}  // namespace test_nn_int8
