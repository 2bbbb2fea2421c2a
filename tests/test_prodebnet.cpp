// SPDX-License-Identifier: MIT
// ProDebNet: the network of docs/design.md §2 as a type, its loss through the forward model, model
// files, the PyTorch golden output and concurrent use of one model.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"
#include "prodeb/prodebnet/loss.hpp"
#include "prodeb/prodebnet/compensate.hpp"
#include "prodeb/prodebnet/model.hpp"
#include "prodeb/prodebnet/model_file.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace test_prodebnet {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {
/// docs/design.md §3's F in double, written directly from the definition (scatter form).
struct ExactForwardD {
    BasicImage<double> sigma, atten;
    void apply(const BasicImage<double>& p, BasicImage<double>& out) const {
        out = BasicImage<double>(p.extent());
        scatter(p, out, false);
        for (std::size_t i = 0; i < out.size(); ++i) out[i] *= atten[i];
    }
    void adjoint(const BasicImage<double>& u, BasicImage<double>& out) const {
        BasicImage<double> au(u.extent());
        for (std::size_t i = 0; i < u.size(); ++i) au[i] = u[i] * atten[i];
        out = BasicImage<double>(u.extent());
        scatter(au, out, true);
    }
    void scatter(const BasicImage<double>& in, BasicImage<double>& out, bool transpose) const {
        const long H = long(in.height()), W = long(in.width());
        for (long y = 0; y < H; ++y)
            for (long x = 0; x < W; ++x) {
                const double s = sigma(std::size_t(y), std::size_t(x));
                if (s == 0) {
                    out(std::size_t(y), std::size_t(x)) += in(std::size_t(y), std::size_t(x));
                    continue;
                }
                const long r = long(std::ceil(3 * s));
                double z = 0;
                for (long i = -r; i <= r; ++i)
                    for (long j = -r; j <= r; ++j)
                        if (y + i >= 0 && y + i < H && x + j >= 0 && x + j < W) z += std::exp(-(i * i + j * j) / (2 * s * s));
                for (long i = -r; i <= r; ++i)
                    for (long j = -r; j <= r; ++j)
                        if (y + i >= 0 && y + i < H && x + j >= 0 && x + j < W) {
                            const double w = std::exp(-(i * i + j * j) / (2 * s * s)) / z;
                            if (transpose) out(std::size_t(y), std::size_t(x)) += w * in(std::size_t(y + i), std::size_t(x + j));
                            else out(std::size_t(y + i), std::size_t(x + j)) += w * in(std::size_t(y), std::size_t(x));
                        }
            }
    }
};

template <class T>
BasicImage<T> image_from(const Tensor<1, T>& t) { return from_tensor(t.cview()); }

template <std::size_t C>
void runs_at_width() {
    ProDebNet<C> net;
    ProDebNetTraining<C> train;
    const std::size_t n = nn::parameter_count(net), nt = nn::parameter_count(train);
    CHECK(nt == n + C * 9 + 1);  // the training type adds only the T-hat head
    static_assert(width_of<ProDebNet<C>> == C && width_of<ProDebNetTraining<C>> == C);
    static_assert(ProDebNet<C>::in_channels == 2 && ProDebNet<C>::out_channels == 1 && ProDebNetTraining<C>::out_channels == 2);
    nn::he_initialise(net, 1);
    Tensor<2> x(16, 20);
    Tensor<1> p(16, 20);
    x.fill(0.5f);
    nn::Context<float> ctx;
    net.forward(x.cview(), p.view(), ctx);
    check_finite(p.cview(), "P");
    for (std::size_t y = 0; y < 16; ++y)
        for (std::size_t xx = 0; xx < 20; ++xx) CHECK((p(0, y, xx) > 0.0f && p(0, y, xx) < 1.0f));
}

/// A training forward + the loss through F, as one function of the parameters.
struct EndToEnd {
    EndToEnd(ProDebNetTraining<8, double>& n, const ExactForwardD& f, const BasicImage<double>& t, const Tensor<2, double>& in, LossOptions o)
        : net(n), F(f), target(t), x(in), opt(o), y(in.extent()) {}
    ProDebNetTraining<8, double>& net;
    const ExactForwardD& F;
    const BasicImage<double>& target;
    const Tensor<2, double>& x;
    LossOptions opt;
    typename ProDebNetTraining<8, double>::Cache cache{};
    nn::Context<double> ctx;
    Tensor<2, double> y;
    LossValue<double> run() {
        net.forward_train(x.cview(), y.view(), cache, ctx);
        return loss_and_gradient(F, from_tensor(y.cview(), 0), from_tensor(y.cview(), 1), target, opt);
    }
};
}  // namespace

TEST_CASE("ProDebNet instantiates at widths 8, 16, 32, 64") {
    runs_at_width<8>();
    runs_at_width<16>();
    runs_at_width<32>();
    runs_at_width<64>();
    ProDebNet<8> net;
    Tensor<2> x(10, 12);
    Tensor<1> p(10, 12);
    nn::Context<float> ctx;
    CHECK_THROWS_WITH_AS(net.forward(x.cview(), p.view(), ctx), doctest::Contains("multiples of 4"), std::invalid_argument);
}

TEST_CASE("parameter names follow the type: m1..m12, s1..s12, p_head, t_head") {
    ProDebNetTraining<4> net;
    std::vector<std::string> names;
    net.for_each_parameter([&](nn::ParameterRef<float> p) { names.push_back(p.name); });
    REQUIRE(names.size() == 2 * 26);
    for (std::size_t k = 1; k <= 12; ++k) {
        CHECK(names[4 * (k - 1) + 0] == std::string("m") + std::to_string(k) + ".weight");  // not "m" + ...: GCC 12 -Wrestrict misfires
        CHECK(names[4 * (k - 1) + 2] == std::string("s") + std::to_string(k) + ".weight");
    }
    CHECK(names[48] == "p_head.weight");
    CHECK(names[50] == "t_head.weight");
}

TEST_CASE("ProDebNetTraining<8>: loss gradient matches finite differences end to end (double, through F)") {
    // The direct convolution throughout: the Winograd transforms do not keep exact zeros (a tap on
    // the zero padding still moves the rounding), so a gradient that is exactly 0 would read as
    // ~1e-10 numerically, above this check's 1e-7 floor. The Winograd path has its own checks
    // against the direct one (tests/test_winograd.cpp) and end to end (below).
    struct DirectConvolution {
        DirectConvolution() { nn::set_conv3x3_algorithm(nn::Conv3x3Algorithm::direct); }
        ~DirectConvolution() { nn::set_conv3x3_algorithm(nn::Conv3x3Algorithm::automatic); }
    } direct;
    const std::size_t n = 12;
    ProDebNetTraining<8, double> net;
    nn::he_initialise(net, 3);
    net.for_each_parameter([&](nn::ParameterRef<double> p) {
        if (p.is_bias)
            for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.05 * double(i % 3);
    });
    std::mt19937_64 g(5);
    std::uniform_real_distribution<double> u(0, 1);
    BasicImage<double> target(n, n);
    ExactForwardD F{BasicImage<double>(n, n), BasicImage<double>(n, n)};
    for (std::size_t i = 0; i < target.size(); ++i) {
        target[i] = u(g);
        F.sigma[i] = 1.5 * u(g);
        F.atten[i] = 0.75 + 0.25 * u(g);
    }
    BasicImage<double> observed;
    F.apply(target, observed);
    const Tensor<2, double> x = network_input(target, observed);

    for (auto la : {ReconstructionLoss::ssim, ReconstructionLoss::l1, ReconstructionLoss::l1_ssim}) {
        CAPTURE(to_string(la));
        LossOptions opt;
        opt.reconstruction = la;
        EndToEnd e(net, F, target, x, opt);
        auto lv = e.run();
        net.zero_grad();
        Tensor<2, double> dy(x.extent());
        for (std::size_t r = 0; r < n; ++r)
            for (std::size_t q = 0; q < n; ++q) {
                dy(0, r, q) = lv.d_p_hat(r, q);
                dy(1, r, q) = lv.d_t_hat(r, q);
            }
        net.backward(x.cview(), e.y.cview(), dy.view(), {}, e.cache, e.ctx, nn::GradMode::overwrite);
        double worst = 0;
        std::size_t checked = 0;
        std::mt19937_64 pick(11);
        net.for_each_parameter([&](nn::ParameterRef<double> p) {
            for (int k = 0; k < 2; ++k) {
                const std::size_t i = pick() % p.values.size();
                const double saved = p.values[i], h = 1e-6;
                p.values[i] = saved + h;
                const double lp = e.run().total;
                p.values[i] = saved - h;
                const double lm = e.run().total;
                p.values[i] = saved;
                const double num = (lp - lm) / (2 * h), ana = p.grads[i];
                const double err = std::abs(num - ana) / std::max(std::abs(num) + std::abs(ana), 1e-7);
                worst = std::max(worst, err);
                ++checked;
            }
        });
        INFO("worst relative error " << worst << " over " << checked << " parameters");
        CHECK(checked == 2 * 52);
        CHECK(worst < 1e-3);
    }
}

TEST_CASE("the network is a Layer: check_gradients runs on ProDebNetTraining (inputs and parameters)") {
    ProDebNetTraining<2, double> net;
    nn::he_initialise(net, 7);
    // Non-zero biases keep ReLUs off their kink where an input region is dead (finite
    // differences would see half a slope there).
    net.for_each_parameter([](nn::ParameterRef<double> p) {
        if (p.is_bias)
            for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.05 + 0.02 * double(i % 3);
    });
    Tensor<2, double> x(8, 12);
    std::mt19937_64 g(9);
    std::uniform_real_distribution<double> u(0, 1);
    for (std::size_t c = 0; c < 2; ++c)
        for (std::size_t r = 0; r < 8; ++r)
            for (std::size_t q = 0; q < 12; ++q) x(c, r, q) = u(g);
    const auto res = nn::check_gradients(net, x);
    INFO(res.worst);
    CHECK(res.inputs_checked > 0);
    CHECK(res.parameters_checked > 0);
    CHECK(res.max_error() < 1e-3);
}

namespace {
/// The closed-form weights of scripts/make_prodebnet_golden.py (rounded to float32 in both
/// precisions, as the script does).
template <class Net>
void golden_weights(Net& net) {
    using V = typename Net::scalar;
    net.for_each_parameter([&](nn::ParameterRef<V> p) {
        std::size_t seed = 0;
        for (std::size_t j = 0; j < p.name.size(); ++j) seed += (j + 1) * static_cast<unsigned char>(p.name[j]);
        for (std::size_t i = 0; i < p.values.size(); ++i) {
            const double v = p.is_bias ? 0.1 * std::sin(1.37 * double(i) + 0.017 * double(seed))
                                       : 2.0 / std::sqrt(double(p.fan_in)) * std::sin(0.7071 * double(i) + 0.013 * double(seed));
            p.values[i] = static_cast<V>(static_cast<float>(v));
        }
    });
    net.prepare();
}
std::vector<std::vector<double>> read_golden(const std::string& path) {
    std::ifstream f(path);
    REQUIRE(f.good());
    std::string line;
    std::vector<std::vector<double>> out;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream is(line);
        std::vector<double> v;
        for (double x; is >> x;) v.push_back(x);
        out.push_back(v);
    }
    return out;
}
/// The golden input: a wave as T and an attenuated, shifted copy as R (float32 values).
template <class V>
Tensor<2, V> golden_input() {
    Tensor<2, V> x(32, 32);
    for (std::size_t r = 0; r < 32; ++r)
        for (std::size_t q = 0; q < 32; ++q) {
            const double t = 0.5 + 0.4 * std::sin(0.31 * double(q) + 0.17 * double(r));
            x(1, r, q) = static_cast<V>(static_cast<float>(t));
            x(0, r, q) = static_cast<V>(static_cast<float>(0.75 * t + 0.1 * std::cos(0.23 * double(q) - 0.41 * double(r))));
        }
    return x;
}
/// Largest |y - golden| of channel c.
template <class V>
double golden_error(const Tensor<2, V>& y, const std::vector<double>& golden, std::size_t c) {
    double e = 0;
    for (std::size_t r = 0; r < 32; ++r)
        for (std::size_t q = 0; q < 32; ++q) e = std::max(e, std::abs(double(y(c, r, q)) - golden[r * 32 + q]));
    return e;
}
}  // namespace

// The golden output is PyTorch's in float64: the double-precision network must agree to
// rounding (the topology, every slice and concatenation order), the float32 one within the
// float32 error of its kernels (Winograd included; about 8e-5 measured at this size).
TEST_CASE("the topology matches the PyTorch definition (golden P-hat and T-hat at C=8, 32x32)") {
    const auto golden = read_golden(std::string(PRODEB_TEST_DATA_DIR) + "/prodebnet_golden_c8.txt");
    REQUIRE(golden.size() == 2);
    REQUIRE(golden[0].size() == 32 * 32);
    REQUIRE(golden[1].size() == 32 * 32);
    double mean = 0, var = 0;
    for (double v : golden[0]) mean += v / 1024.0;
    for (double v : golden[0]) var += (v - mean) * (v - mean) / 1024.0;
    CHECK(std::sqrt(var) > 0.01);  // the golden output is not saturated: a wrong slice would show

    ProDebNetTraining<8, double> exact;
    golden_weights(exact);
    const Tensor<2, double> xd = golden_input<double>();
    Tensor<2, double> yd(32, 32);
    nn::Context<double> ctxd;
    exact.forward(xd.cview(), yd.view(), ctxd);
    INFO("double: max |P - golden| " << golden_error(yd, golden[0], 0) << ", max |T-hat - golden| " << golden_error(yd, golden[1], 1));
    CHECK(golden_error(yd, golden[0], 0) < 1e-10);
    CHECK(golden_error(yd, golden[1], 1) < 1e-10);

    ProDebNetTraining<8> net;
    golden_weights(net);
    const Tensor<2> x = golden_input<float>();
    Tensor<2> y(32, 32);
    nn::Context<float> ctx;
    net.forward(x.cview(), y.view(), ctx);
    INFO("float: max |P - golden| " << golden_error(y, golden[0], 0) << ", max |T-hat - golden| " << golden_error(y, golden[1], 1));
    CHECK(golden_error(y, golden[0], 0) < 1e-4);
    CHECK(golden_error(y, golden[1], 1) < 1e-4);
    // The deployment network computes the same P-hat.
    ProDebNet<8> deploy;
    copy_parameters_by_name(deploy, net);
    Tensor<1> p(32, 32);
    deploy.forward(x.cview(), p.view(), ctx);
    CHECK(max_abs_diff(p.cview(), y.cview().channels_view<0, 1>()) == 0.0);
}

TEST_CASE("model files round-trip and report every kind of damage") {
    ProDebNetTraining<8> train;
    nn::he_initialise(train, 21);
    const auto bytes = model_bytes(train);
    CHECK(model_width(bytes) == 8);
    ProDebNet<8> net;
    load_model(net, bytes);
    std::vector<float> a, b;
    train.for_each_parameter([&](nn::ParameterRef<float> p) { if (p.name.rfind("t_head", 0) != 0) a.insert(a.end(), p.values.begin(), p.values.end()); });
    net.for_each_parameter([&](nn::ParameterRef<float> p) { b.insert(b.end(), p.values.begin(), p.values.end()); });
    CHECK(a == b);
    net.prepare();
    // Compensation with the loaded model equals the original network's.
    Image t(13, 9), r(13, 9);
    for (std::size_t i = 0; i < t.size(); ++i) { t[i] = float(i % 7) / 7.0f; r[i] = 0.7f * t[i]; }
    const Image p1 = compensate(train, t, r), p2 = compensate(net, t, r), p3 = Model::load(bytes).compensate(t, r);
    CHECK(p1.extent() == t.extent());
    for (std::size_t i = 0; i < p1.size(); ++i) CHECK((p1[i] == p2[i] && p1[i] == p3[i]));

    SUBCASE("truncation") {
        for (std::size_t cut : {std::size_t(0), std::size_t(5), std::size_t(20), bytes.size() / 2, bytes.size() - 1}) {
            std::vector<unsigned char> t2(bytes.begin(), bytes.begin() + std::ptrdiff_t(cut));
            CHECK_THROWS_AS(load_model(net, t2), std::runtime_error);
        }
    }
    SUBCASE("a flipped byte anywhere is caught") {
        std::mt19937 g(1);
        for (int k = 0; k < 60; ++k) {
            auto c = bytes;
            const std::size_t pos = k < 30 ? std::size_t(k) : g() % c.size();
            c[pos] ^= 0x10;
            CHECK_THROWS_AS(load_model(net, c), std::runtime_error);
        }
        auto c = bytes;
        c[bytes.size() / 2] ^= 1;
        CHECK_THROWS_WITH_AS(load_model(net, c), doctest::Contains("checksum"), std::runtime_error);
        auto d = bytes;
        d[d.size() - 10] ^= 0x40;  // inside the expected output of the test vector
        CHECK_THROWS_WITH_AS(load_model(net, d), doctest::Contains("test vector"), std::runtime_error);
    }
    SUBCASE("wrong width, version, magic") {
        ProDebNet<16> wide;
        CHECK_THROWS_WITH_AS(load_model(wide, bytes), doctest::Contains("has width 8, expected 16"), std::runtime_error);
        auto v = bytes;
        v[8] = 9;
        CHECK_THROWS_WITH_AS(load_model(net, v), doctest::Contains("unsupported format version 9"), std::runtime_error);
        auto m = bytes;
        m[0] = 'X';
        CHECK_THROWS_WITH_AS(load_model(net, m), doctest::Contains("bad magic"), std::runtime_error);
        CHECK_THROWS_WITH_AS(Model::load(m), doctest::Contains("bad magic"), std::runtime_error);
    }
}

TEST_CASE("model limits: a file claiming 2^40 parameters is refused naming the limit, before its data is read") {
    ProDebNetTraining<8> train;
    nn::he_initialise(train, 21);
    const auto bytes = model_bytes(train);
    // The first tensor record's shape and count (after magic, version, name, width, count, and
    // the record's name and rank), patched to claim 2^20 x 2^20 x 1 x 1 = 2^40 values.
    auto claim = bytes;
    std::size_t pos = 8 + 4;
    auto u32_at = [&](std::size_t at) { std::uint32_t v; std::memcpy(&v, claim.data() + at, 4); return v; };
    pos += 4 + u32_at(pos) + 4 + 4;
    pos += 4 + u32_at(pos) + 4;
    const std::uint32_t shape[4] = {1u << 20, 1u << 20, 1, 1};
    const std::uint64_t count = std::uint64_t(1) << 40;
    std::memcpy(claim.data() + pos, shape, 16);
    std::memcpy(claim.data() + pos + 16, &count, 8);
    CHECK_THROWS_WITH_AS(Model::load(claim, "claim.pdnm"),
                         doctest::Contains("claims 1099511627776 parameters, more than the limit of 67108864 parameters in all (max_parameters"),
                         std::runtime_error);
    ModelLimits raised;
    raised.max_parameters = std::uint64_t(1) << 41;
    CHECK_THROWS_WITH_AS(Model::load(claim, "claim.pdnm", raised), doctest::Contains("truncated"), std::runtime_error);
    // A shape whose product overflows 64 bits is refused by the limit too, not wrapped around.
    const std::uint32_t overflow[4] = {0xffffffffu, 0xffffffffu, 0xffffffffu, 1};
    std::memcpy(claim.data() + pos, overflow, 16);
    CHECK_THROWS_WITH_AS(Model::load(claim, "claim.pdnm", raised), doctest::Contains("more than the limit"), std::runtime_error);
    // The limit counts every tensor: the real model exceeds a limit just below its size.
    std::uint64_t total = 0;
    train.for_each_parameter([&](nn::ParameterRef<float> p) { if (p.name.rfind("t_head", 0) != 0) total += p.values.size(); });
    ModelLimits tight;
    tight.max_parameters = total - 1;
    CHECK_THROWS_WITH_AS(Model::load(bytes, "m", tight), doctest::Contains(("more than the limit of " + std::to_string(total - 1)).c_str()), std::runtime_error);
    tight.max_parameters = total;
    CHECK(Model::load(bytes, "m", tight).width() == 8);
    CHECK_THROWS_AS(Model::load(bytes, "m", ModelLimits{0}), std::invalid_argument);
    // Files: one larger than a model within the limit can be is refused before it is read.
    const std::string path = "test_prodebnet_limit.pdnm";
    tight.max_parameters = 1000;
    {
        std::ofstream big(path, std::ios::binary);
        big << std::string(static_cast<std::size_t>(max_model_file_bytes(tight)) + 1, 'x');
    }
    CHECK_THROWS_WITH_AS(read_model_file(path, tight), doctest::Contains("more than a model within the parameter limit (max_parameters)"),
                         std::runtime_error);
    save_model(train, path);
    CHECK(read_model_file(path, tight) == bytes);  // within the byte bound; parse_model then applies the count
    std::remove(path.c_str());
}

TEST_CASE("the shipped model is of a current format and passes its test vector") {
    const std::string path = std::string(PRODEB_SOURCE_DIR) + "/models/prodebnet_default.pdnm";
    const auto bytes = read_model_file(path);
    // Version 2, or 3 with an int8 calibration (the shipped model has none: its int8 scales are measured per call).
    CHECK(parse_model(bytes, path).version >= 2);
    const Model model = Model::load(bytes, path);  // throws on a test-vector mismatch
    CHECK(model.width() == 16);
}

TEST_CASE("a format-version-1 model (C = 16, trained on Gaussian blur only) still loads and passes its test vector; re-saved as version 2 it gives the same P") {
    const std::string path = std::string(PRODEB_TEST_DATA_DIR) + "/prodebnet_c16_format_v1.pdnm";
    const auto bytes = read_model_file(path);
    const ModelFileContents contents = parse_model(bytes, path);
    CHECK(contents.version == 1);
    const Model model = Model::load(bytes, path);  // throws on a test-vector mismatch
    CHECK(model.width() == 16);
    ProDebNet<16> net;
    load_model(net, bytes, path);
    const auto v2 = model_bytes(net);
    CHECK(parse_model(v2).version == model_version);
    const Model again = Model::load(v2);
    Image t(37, 41), r(37, 41);
    for (std::size_t i = 0; i < t.size(); ++i) {
        t[i] = 0.5f + 0.4f * float(std::sin(0.1 * double(i)));
        r[i] = 0.7f * t[i];
    }
    const Image a = model.compensate(t, r), b = again.compensate(t, r);
    for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i] == b[i]);
}

TEST_CASE("the shipped model with Winograd convolutions: P-hat and the scene's SSIM/PSNR as with the direct kernel") {
    const std::string path = std::string(PRODEB_SOURCE_DIR) + "/models/prodebnet_default.pdnm";
    const Model model = Model::load(read_model_file(path), path);
    // A tilted-plane scene: blur from 0 to 3 px across the image, attenuation 1/1.15² .. 1.
    const test_helpers::TiltedPlaneScene scene = test_helpers::tilted_plane_scene();
    const Image &t = scene.target, &observed = scene.observed, &ts = scene.scaled_target;
    const ForwardModel& f = scene.forward;
    auto run = [&](nn::Conv3x3Algorithm a) {
        nn::set_conv3x3_algorithm(a);
        return model.compensate(t, observed);
    };
    const Image pd = run(nn::Conv3x3Algorithm::direct), pw = run(nn::Conv3x3Algorithm::automatic);
    nn::set_conv3x3_algorithm(nn::Conv3x3Algorithm::automatic);
    double dp = 0;
    for (std::size_t i = 0; i < pd.size(); ++i) dp = std::max(dp, double(std::abs(pd[i] - pw[i])));
    const double ssim_d = ssim(f.apply(pd), ts), ssim_w = ssim(f.apply(pw), ts);
    const double psnr_d = psnr(f.apply(pd), ts), psnr_w = psnr(f.apply(pw), ts);
    INFO("max |dP| " << dp << ", SSIM " << ssim_d << " vs " << ssim_w << ", PSNR " << psnr_d << " vs " << psnr_w);
    CHECK(dp > 0.0);  // the paths really differ (by rounding) ...
    CHECK(dp < 1e-4);  // ... and only by rounding
    CHECK(std::abs(ssim_d - ssim_w) < 1e-5);
    CHECK(std::abs(psnr_d - psnr_w) < 1e-3);
}

namespace {
/// A compensate call and its sequential result (refused: the call threw std::invalid_argument).
struct CompensateJob {
    Image t, r, expected;
    bool refused = false;
};

/// n calls with targets of random sizes (heights and widths uniform in the given ranges), random
/// T and R = a·T + 0.1·noise, each run once on `model` with one context, in order.
std::vector<CompensateJob> sequential_jobs(const Model& model, std::size_t n, std::uint32_t seed, std::pair<int, int> heights,
                                           std::pair<int, int> widths, float a) {
    std::vector<CompensateJob> jobs(n);
    std::mt19937 g(seed);
    std::uniform_int_distribution<int> height(heights.first, heights.second), width(widths.first, widths.second);
    std::uniform_real_distribution<float> u(0, 1);
    Model::Context seq;
    for (auto& j : jobs) {
        const auto h = std::size_t(height(g)), w = std::size_t(width(g));
        j.t = Image(h, w);
        j.r = Image(h, w);
        for (std::size_t i = 0; i < j.t.size(); ++i) {
            j.t[i] = u(g);
            j.r[i] = a * j.t[i] + 0.1f * u(g);
        }
        try {
            j.expected = model.compensate(j.t, j.r, seq);
        } catch (const std::invalid_argument&) {
            j.refused = true;
        }
    }
    return jobs;
}
}  // namespace

TEST_CASE("one model serves 4 threads x 25 calls on different inputs and sizes, bit-identical to sequential calls") {
    ProDebNet<8> fresh;
    nn::he_initialise(fresh, 17);
    const Model model = Model::from_network(fresh);
    const std::vector<CompensateJob> jobs = sequential_jobs(model, 100, 3, {4, 44}, {4, 44}, 0.8f);
    std::vector<std::vector<Image>> got(4);
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < 4; ++k)
        threads.emplace_back([&, k] {
            Model::Context ctx;  // one per thread, reused across its calls
            for (std::size_t c = 0; c < 25; ++c) got[k].push_back(model.compensate(jobs[k * 25 + c].t, jobs[k * 25 + c].r, ctx));
        });
    for (auto& t : threads) t.join();
    std::size_t identical = 0;
    for (std::size_t k = 0; k < 4; ++k)
        for (std::size_t c = 0; c < 25; ++c) {
            const Image& e = jobs[k * 25 + c].expected;
            const Image& a = got[k][c];
            bool same = a.extent() == e.extent();
            for (std::size_t i = 0; same && i < e.size(); ++i) same = a[i] == e[i];
            identical += same ? 1 : 0;
        }
    CHECK(identical == 100);
}

TEST_CASE("stress: 8 threads share the loaded shipped model, 96 calls of random sizes from 1x1 to 61x47, each as a sequential call") {
    // Under ThreadSanitizer and ASan as well (unit_concurrency): every result is compared, bit for
    // bit, with the same call made sequentially; sizes below 4x4 must fail the same way on
    // every thread. Threads alternate between one reused context and a fresh one per call, and
    // the library's own pool (2 threads) runs inside each call.
    const std::string path = std::string(PRODEB_SOURCE_DIR) + "/models/prodebnet_default.pdnm";
    const Model model = Model::load_file(path);
    constexpr std::size_t threads = 8, calls_per_thread = 12;
    const std::size_t previous_threads = num_threads();
    set_num_threads(2);
    const std::vector<CompensateJob> jobs = sequential_jobs(model, threads * calls_per_thread, 12, {1, 61}, {1, 47}, 0.75f);
    std::size_t refused = 0;
    for (const CompensateJob& j : jobs) refused += j.refused ? 1 : 0;
    std::vector<std::size_t> identical(threads, 0);
    std::vector<std::thread> pool;
    for (std::size_t k = 0; k < threads; ++k)
        pool.emplace_back([&, k] {
            Model::Context reused;
            for (std::size_t c = 0; c < calls_per_thread; ++c) {
                const CompensateJob& j = jobs[k * calls_per_thread + c];
                Model::Context fresh;
                Model::Context& ctx = (k + c) % 2 == 0 ? reused : fresh;
                try {
                    const Image p = model.compensate(j.t, j.r, ctx);
                    bool same = !j.refused && p.extent() == j.expected.extent();
                    for (std::size_t i = 0; same && i < p.size(); ++i) same = p[i] == j.expected[i];
                    identical[k] += same ? 1 : 0;
                } catch (const std::invalid_argument&) {
                    identical[k] += j.refused ? 1 : 0;
                }
            }
        });
    for (auto& t : pool) t.join();
    set_num_threads(previous_threads);
    std::size_t all = 0;
    for (std::size_t n : identical) all += n;
    INFO(refused << " of " << jobs.size() << " calls below 4x4 (refused)");
    CHECK(refused > 0);
    CHECK(refused < jobs.size() / 4);
    CHECK(all == jobs.size());
}

TEST_CASE("a reused context allocates nothing after the first call at a size") {
    ProDebNet<8> net;
    nn::he_initialise(net, 2);
    Image t(64, 48, 0.5f), r(64, 48, 0.4f);
    nn::Context<float> ctx;
    (void)compensate(net, t, r, ctx);
    const std::size_t held = ctx.held_elements();
    const std::size_t before = memory::current_bytes();
    (void)compensate(net, t, r, ctx);
    CHECK(ctx.held_elements() == held);
    CHECK(memory::current_bytes() == before);
}

TEST_CASE("compensate validates its inputs") {
    ProDebNet<8> net;
    Image t(8, 8), r(8, 9), small(3, 8);
    CHECK_THROWS_AS(compensate(net, t, r), std::invalid_argument);
    CHECK_THROWS_AS(compensate(net, small, small), std::invalid_argument);
    Image bad(8, 8);
    bad(2, 2) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(compensate(net, bad, t), std::domain_error);
}
}  // namespace test_prodebnet
