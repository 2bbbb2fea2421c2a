// SPDX-License-Identifier: MIT
// Static int8 calibration (nn/int8_calibration.hpp, model format version 3): what the recorder
// collects, the calibrated network against fp32 and the per-call path, the same bits on any thread
// count and after a round trip through a model file, and every way a calibration can be wrong —
// in a table and in a file.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/nn/init.hpp"
#include "tensor_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace test_int8_calibration {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;
using namespace prodeb::prodebnet;

namespace {
struct Scene {
    Image t, r;
};
Scene scene(std::size_t h, std::size_t w, double phase) {
    Scene s{Image(h, w), Image(h, w)};
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) {
            s.t(y, x) = 0.5f + 0.45f * float(std::sin(0.31 * double(x) + phase) * std::cos(0.17 * double(y)));
            s.r(y, x) = 0.75f * s.t(y, x) + 0.03f;
        }
    return s;
}
bool same_bits(const Image& a, const Image& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!(a[i] == b[i])) return false;
    return true;
}
double max_diff(const Image& a, const Image& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, double(std::abs(a[i] - b[i])));
    return d;
}
/// A C=8 network, he-initialised, with its calibration on three scenes.
struct Calibrated {
    ProDebNet<8> net;
    Int8CalibrationTable table;
    Calibrated() {
        he_initialise(net, 7);
        net.prepare();
        Int8Recorder recorder;
        Context<float> ctx;
        ctx.int8_recorder = &recorder;
        for (int k = 0; k < 3; ++k) {
            const Scene s = scene(40, 48, 0.7 * k);
            (void)compensate(net, s.t, s.r, ctx);
        }
        table = recorder.table(net);
        net.prepare();
    }
};
Calibrated& calibrated() {
    static Calibrated c;
    return c;
}
/// The byte offset of a model file's checksum (the test vector follows it).
std::size_t checksum_offset(const std::vector<unsigned char>& bytes) {
    return bytes.size() - (12 + 3 * test_vector_size * test_vector_size * 4) - 8;
}
void reseal(std::vector<unsigned char>& bytes) {
    const std::size_t at = checksum_offset(bytes);
    const std::uint64_t sum = fnv1a64(std::span<const unsigned char>(bytes.data(), at));
    std::memcpy(bytes.data() + at, &sum, 8);
}
std::size_t find(const std::vector<unsigned char>& bytes, const std::string& text) {
    const auto it = std::search(bytes.begin(), bytes.end(), text.begin(), text.end());
    REQUIRE(it != bytes.end());
    return static_cast<std::size_t>(it - bytes.begin());
}
}  // namespace

TEST_CASE("int8 calibration: the recorder measures every int8-capable layer's input channels, and only those") {
    const Calibrated& c = calibrated();
    CHECK(c.table.size() == 18);  // 12 + 12 layers less m1, s1 (too few inputs), the four up-convolutions; not the head (sigmoid)
    for (const char* absent : {"m1", "s1", "m7", "s7", "m10", "s10", "p_head"}) CHECK(c.table.count(absent) == 0);
    CHECK(c.table.at("m2").max.size() == 16);  // cat(m1, s1)
    CHECK(c.table.at("s2").max.size() == 8);
    bool ordered = true, some_positive = false;
    for (const auto& [name, cal] : c.table) {
        CHECK(cal.mean.size() == cal.max.size());
        for (std::size_t k = 0; k < cal.max.size(); ++k) {
            ordered = ordered && cal.mean[k] >= 0 && cal.mean[k] <= cal.max[k] && std::isfinite(cal.max[k]);
            some_positive = some_positive || cal.max[k] > 0;
        }
        CHECK(int8_calibration_problem(cal, cal.max.size()).empty());
    }
    CHECK(ordered);
    CHECK(some_positive);
}

TEST_CASE("a calibrated model in int8: close to fp32, not the per-call path, the same bits on 1 and 2 threads and after a file round trip") {
    if (!kernels::int8_supported()) return;  // int8 itself is refused there (test_nn_int8.cpp)
    Calibrated& c = calibrated();
    const Model with = Model::from_network(c.net, c.table), without = Model::from_network(c.net);
    CHECK(with.int8_calibration().size() == 18);
    CHECK(without.int8_calibration().empty());
    const Scene s = scene(40, 48, 0.35);  // not one of the calibration scenes
    Model::Context ctx;
    const Image p32 = with.compensate(s.t, s.r, ctx, Precision::fp32);
    const Image ps = with.compensate(s.t, s.r, ctx, Precision::int8);
    const Image pd = without.compensate(s.t, s.r, ctx, Precision::int8);
    CHECK(ctx.int8_plan == nullptr);  // the model's plan does not stick to the context
    INFO("max |P_static - P_fp32| " << max_diff(ps, p32) << ", per call " << max_diff(pd, p32));
    CHECK(max_diff(ps, p32) < 0.05);
    CHECK(!same_bits(ps, pd));  // the plan is used
    CHECK(same_bits(p32, without.compensate(s.t, s.r, ctx, Precision::fp32)));
    const std::size_t threads = num_threads();
    set_num_threads(1);
    const Image ps1 = with.compensate(s.t, s.r, ctx, Precision::int8);
    set_num_threads(threads);
    CHECK(same_bits(ps, ps1));
    // Version 3 with the calibration, read back to the same table and the same P.
    const std::vector<unsigned char> bytes = model_bytes(c.net, c.table);
    CHECK(parse_model(bytes).version == 3);
    const Model loaded = Model::load(bytes);
    CHECK(loaded.int8_calibration().size() == c.table.size());
    bool equal = true;
    for (const auto& [name, cal] : c.table) equal = equal && loaded.int8_calibration().at(name).max == cal.max && loaded.int8_calibration().at(name).mean == cal.mean;
    CHECK(equal);
    CHECK(same_bits(ps, loaded.compensate(s.t, s.r, ctx, Precision::int8)));
    // Without a calibration the file loads to the per-call path.
    const Model plain = Model::load(model_bytes(c.net));
    CHECK(plain.int8_calibration().empty());
    CHECK(same_bits(pd, plain.compensate(s.t, s.r, ctx, Precision::int8)));
}

TEST_CASE("a calibrated layer whose input leaves the calibrated range measures its own scales for that call") {
    if (!kernels::int8_supported()) return;
    Sequential<Conv3x3<12, 7, act::ReLU>> net;  // a network: the plan finds layers by parameter name
    test_helpers::randomise(net.layer<0>().weights(), 31, 0.3);
    test_helpers::randomise(net.layer<0>().bias(), 32, 0.2);
    net.prepare();
    const Extent e{11, 23};
    Tensor<12> x(e);
    test_helpers::randomise(x, 33, 0.0, 1.0);
    Int8Recorder recorder;
    Tensor<7> y(e);
    {
        Context<float> ctx;
        ctx.int8_recorder = &recorder;
        net.forward(x.cview(), y.view(), ctx);
    }
    const Int8Plan plan(net, recorder.table(net));
    net.prepare();
    REQUIRE(plan.size() == 1);
    std::size_t fallbacks = 0;
    Context<float> calibrated_ctx, per_call_ctx;
    calibrated_ctx.precision = per_call_ctx.precision = Precision::int8;
    calibrated_ctx.int8_plan = &plan;
    calibrated_ctx.int8_saturation_fallbacks = &fallbacks;
    auto scaled = [&](float k) {
        Tensor<12> xs(e);
        for (std::size_t c = 0; c < 12; ++c)
            for (std::size_t r = 0; r < e.h; ++r)
                for (std::size_t q = 0; q < e.w; ++q) xs(c, r, q) = k * x(c, r, q);
        return xs;
    };
    auto run = [&](const Tensor<12>& in, Context<float>& ctx) {
        Tensor<7> out(e);
        net.forward(in.cview(), out.view(), ctx);
        return out;
    };
    // Inside the range (its top is 1.25 times this input's maximum, one pass): the plan's scales.
    for (float k : {1.0f, 1.2f}) {
        CAPTURE(k);
        const Tensor<12> xs = scaled(k);
        CHECK(max_abs_diff(run(xs, calibrated_ctx).cview(), run(xs, per_call_ctx).cview()) > 0.0);
        CHECK(fallbacks == 0);
    }
    // Beyond it: the per-call path's bits, and counted.
    const Tensor<12> beyond = scaled(1.5f);
    CHECK(max_abs_diff(run(beyond, calibrated_ctx).cview(), run(beyond, per_call_ctx).cview()) == 0.0);
    CHECK(fallbacks == 1);
    // A few values beyond (up to int8_clamp_tolerance of them) are clamped: the plan's scales still.
    Tensor<12> one = scaled(1.0f);
    one(5, 3, 17) = 3.0f;
    CHECK(max_abs_diff(run(one, calibrated_ctx).cview(), run(one, per_call_ctx).cview()) > 0.0);
    CHECK(fallbacks == 1);
    // +inf is no value to clamp: the layer runs in fp32 (as the per-call path does).
    one(5, 3, 17) = std::numeric_limits<float>::infinity();
    Context<float> fp32_ctx;
    const Tensor<7> a = run(one, calibrated_ctx), b = run(one, fp32_ctx);
    bool same = true;
    for (std::size_t c = 0; c < 7; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) same = same && (a(c, r, q) == b(c, r, q) || (std::isnan(a(c, r, q)) && std::isnan(b(c, r, q))));
    CHECK(same);
}

TEST_CASE("a calibrated model in int8 on stiff inputs: inputs beyond the calibrated range measure their own scales, P close to fp32 in [0, 1]") {
    if (!kernels::int8_supported()) return;
    Calibrated& c = calibrated();
    const Model with = Model::from_network(c.net, c.table);
    Model::Context ctx;
    auto check = [&](const Image& t, const Image& r, const char* what) {
        CAPTURE(what);
        const Image p = with.compensate(t, r, ctx, Precision::int8);
        bool inside = true;
        for (std::size_t i = 0; i < p.size(); ++i) inside = inside && p[i] >= 0.0f && p[i] <= 1.0f;
        CHECK(inside);
        CHECK(max_diff(p, with.compensate(t, r, ctx, Precision::fp32)) <= 0.1);
    };
    check(Image(32, 32, 0.0f), Image(32, 32, 0.0f), "black");
    check(Image(32, 32, 1.0f), Image(32, 32, 1.0f), "white");
    check(Image(24, 20, 1.0f), Image(24, 20, 40.0f), "an observation far above any calibration scene's");
    check(Image(4, 4, 0.5f), Image(4, 4, 0.4f), "4x4");
    const Scene big = scene(33, 17, 1.0);
    check(big.t, big.r, "33x17");
}

TEST_CASE("an int8 calibration that does not fit the network is refused, naming the layer") {
    Calibrated& c = calibrated();
    ProDebNet<8>& net = c.net;
    auto refused = [&](Int8CalibrationTable t, const char* text) {
        CAPTURE(text);
        CHECK_THROWS_WITH_AS(model_bytes(net, t), doctest::Contains(text), std::invalid_argument);
        CHECK_THROWS_WITH_AS(Int8Plan(net, t), doctest::Contains(text), std::invalid_argument);
    };
    Int8CalibrationTable t = c.table;
    t.at("m2").max[3] = std::numeric_limits<float>::quiet_NaN();
    refused(t, "int8 calibration of 'm2' channel 3 has an invalid maximum");
    t = c.table;
    t.at("s4").max[0] = -1.0f;
    refused(t, "'s4' channel 0 has an invalid maximum");
    t = c.table;
    t.at("m5").mean[2] = t.at("m5").max[2] * 2 + 1;
    refused(t, "'m5' channel 2 has a mean");
    t = c.table;
    t.at("m3").mean.pop_back();
    refused(t, "'m3' has 16 maxima and 15 means for 16 input channels");
    t = c.table;
    t["m7"] = t.at("m5");
    refused(t, "int8 calibration for 'm7', which is not a 3×3 convolution of the network");
    t = c.table;
    t["m99"] = t.at("m5");
    refused(t, "for 'm99', which is not");
}

TEST_CASE("a model file's int8 calibration is checked on load: partners, values and the format version") {
    Calibrated& c = calibrated();
    ProDebNet<8>& net = c.net;
    const std::vector<unsigned char> good = model_bytes(net, c.table);
    REQUIRE(Model::load(good).int8_calibration().size() == 18);
    {  // a maximum without its mean (the mean's name changed)
        std::vector<unsigned char> b = good;
        b[find(b, "m2.int8_input_mean") + 14] = 'x';
        reseal(b);
        CHECK_THROWS_WITH_AS(Model::load(b, "f.pdnm"), doctest::Contains("f.pdnm: tensor 'm2.int8_input_max' has no 'm2.int8_input_mean' beside it"),
                             std::runtime_error);
    }
    {  // a negative maximum
        std::vector<unsigned char> b = good;
        const std::size_t at = find(b, "s2.int8_input_max") + std::strlen("s2.int8_input_max") + 4 + 16 + 8;  // rank, shape, count
        const float bad = -2.0f;
        std::memcpy(b.data() + at, &bad, 4);
        reseal(b);
        CHECK_THROWS_WITH_AS(Model::load(b, "f.pdnm"), doctest::Contains("f.pdnm: int8 calibration of 's2' channel 0 has an invalid maximum"),
                             std::runtime_error);
    }
    {  // version 2 carries no calibration: its tensors are unknown there
        std::vector<unsigned char> b = good;
        const std::uint32_t v2 = 2;
        std::memcpy(b.data() + 8, &v2, 4);
        reseal(b);
        CHECK_THROWS_WITH_AS(Model::load(b, "f.pdnm"), doctest::Contains("is not a parameter of ProDebNet"), std::runtime_error);
    }
}

}  // namespace test_int8_calibration
