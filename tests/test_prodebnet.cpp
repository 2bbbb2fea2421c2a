// ProDebNet: the network of DESIGN §2 as a type, and its loss through the forward model.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/prodebnet/loss.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <cmath>
#include <random>

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {
/// DESIGN §3's F in double, written directly from the definition (scatter form).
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
    std::size_t n = 0;
    net.for_each_parameter([&](nn::ParameterRef<float> p) { n += p.values.size(); });
    ProDebNetTraining<C> train;
    std::size_t nt = 0;
    train.for_each_parameter([&](nn::ParameterRef<float> p) { nt += p.values.size(); });
    CHECK(nt == n + C * 9 + 1);  // the training type adds only the T-hat head
    nn::he_initialise(net, 1);
    Tensor<1> t(16, 20), r(16, 20), p(16, 20);
    t.fill(0.5f);
    r.fill(0.3f);
    net.forward(t.cview(), r.cview(), p.view());
    check_finite(p.cview(), "P");
    for (std::size_t y = 0; y < 16; ++y)
        for (std::size_t x = 0; x < 20; ++x) CHECK((p(0, y, x) > 0.0f && p(0, y, x) < 1.0f));
}
}  // namespace

TEST_CASE("ProDebNet instantiates at widths 8, 16, 32, 64") {
    runs_at_width<8>();
    runs_at_width<16>();
    runs_at_width<32>();
    runs_at_width<64>();
    ProDebNet<8> net;
    Tensor<1> t(10, 12), r(10, 12), p(10, 12);
    CHECK_THROWS_WITH_AS(net.forward(t.cview(), r.cview(), p.view()), doctest::Contains("multiples of 4"), std::invalid_argument);
}

TEST_CASE("ProDebNet loss gradient matches finite differences end to end (double, through F)") {
    const std::size_t n = 12;
    ProDebNetTraining<2, double> net;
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
    Tensor<1, double> tt = to_tensor(target), rt = to_tensor(observed), ph(n, n), th(n, n);

    for (auto la : {ReconstructionLoss::ssim, ReconstructionLoss::l1, ReconstructionLoss::l1_ssim}) {
        CAPTURE(to_string(la));
        LossOptions opt;
        opt.reconstruction = la;
        auto loss_at = [&] {
            net.forward(tt.cview(), rt.cview(), ph.view(), th.view());
            return loss_and_gradient(F, image_from(ph), image_from(th), target, opt);
        };
        auto lv = loss_at();
        net.zero_grad();
        Tensor<1, double> dp = to_tensor(lv.d_p_hat), dt = to_tensor(lv.d_t_hat);
        net.backward(ph.cview(), dp.cview(), th.cview(), dt.cview());
        double worst = 0;
        std::size_t checked = 0;
        std::mt19937_64 pick(11);
        net.for_each_parameter([&](nn::ParameterRef<double> p) {
            for (int k = 0; k < 2; ++k) {
                const std::size_t i = pick() % p.values.size();
                const double saved = p.values[i], h = 1e-6;
                p.values[i] = saved + h;
                const double lp = loss_at().total;
                p.values[i] = saved - h;
                const double lm = loss_at().total;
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

#include "prodeb/prodebnet/compensate.hpp"
#include "prodeb/prodebnet/model_file.hpp"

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
    // Compensation with the loaded model equals the original network's.
    Image t(13, 9), r(13, 9);
    for (std::size_t i = 0; i < t.size(); ++i) { t[i] = float(i % 7) / 7.0f; r[i] = 0.7f * t[i]; }
    const Image p1 = compensate(train, t, r), p2 = compensate(net, t, r);
    CHECK(p1.extent() == t.extent());
    for (std::size_t i = 0; i < p1.size(); ++i) CHECK(p1[i] == p2[i]);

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
    }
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
