// SPDX-License-Identifier: MIT
// ProDebNet training: reproducibility, resume, extreme batches.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/prodebnet/trainer.hpp"
#include "image_test_helpers.hpp"

#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace test_trainer {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {
/// Synthetic scenes: a smooth pattern per index, constant-ish blur, attenuation < 1.
struct ToySource {
    std::size_t n = 16;
    enum Kind { pattern, black, white, max_blur } kind = pattern;
    TrainingSample sample(std::uint64_t index) const {
        TrainingSample s{Image(n, n), Image(), Image(n, n), Image(n, n), {}};
        for (std::size_t y = 0; y < n; ++y)
            for (std::size_t x = 0; x < n; ++x) {
                const double v = 0.5 + 0.4 * std::sin(0.9 * double(x) + 0.37 * double(index)) * std::cos(0.6 * double(y) - 0.2 * double(index));
                s.target(y, x) = kind == black ? 0.0f : kind == white ? 1.0f : static_cast<float>(v);
                s.sigma(y, x) = kind == max_blur ? 20.0f : static_cast<float>(0.5 + 1.5 * double((x + index) % 5) / 4.0);
                s.atten(y, x) = 0.8f;
            }
        s.observed = ForwardModel(s.sigma, s.atten).apply(s.target);
        return s;
    }
};
std::vector<float> weights(Trainer<4>& t) {
    std::vector<float> w;
    t.network().for_each_parameter([&](nn::ParameterRef<float> p) { w.insert(w.end(), p.values.begin(), p.values.end()); });
    return w;
}
TrainOptions small_options() {
    TrainOptions o;
    o.batch = 2;
    o.seed = 5;
    o.adam.clip_grad_norm = 1.0;
    o.adam.schedule = nn::cosine_schedule(10, 2);
    return o;
}
}  // namespace

TEST_CASE("training is reproducible and resumes bit-identically (1 thread)") {
    set_num_threads(1);
    ToySource src;
    Trainer<4> a(small_options()), b(small_options());
    double first = 0, last = 0;
    for (int s = 0; s < 6; ++s) {
        const auto r = a.train_step(src);
        CHECK(std::isfinite(r.loss));
        if (s == 0) first = r.loss;
        last = r.loss;
    }
    for (int s = 0; s < 6; ++s) b.train_step(src);
    CHECK(weights(a) == weights(b));
    CHECK(a.step() == 6);
    // Interrupted after 3 steps, resumed from a checkpoint in memory.
    Trainer<4> c(small_options());
    for (int s = 0; s < 3; ++s) c.train_step(src);
    const auto ck = c.checkpoint_bytes();
    Trainer<4> d(small_options());
    d.load_checkpoint(ck, "memory");
    CHECK(d.step() == 3);
    for (int s = 0; s < 3; ++s) d.train_step(src);
    CHECK(weights(d) == weights(a));
    // Corrupt checkpoints are rejected.
    auto bad = ck;
    bad[bad.size() / 2] ^= 4;
    Trainer<4> e(small_options());
    CHECK_THROWS_WITH_AS(e.load_checkpoint(bad, "x"), doctest::Contains("checksum"), std::runtime_error);
    std::vector<unsigned char> cut(ck.begin(), ck.begin() + 100);
    CHECK_THROWS_AS(e.load_checkpoint(cut, "x"), std::runtime_error);
    set_num_threads(0);
    MESSAGE("loss " << first << " -> " << last);
}

TEST_CASE("training is bit-identical for any thread count (samples run on lanes, gradients summed in sample order)") {
    ToySource src;
    auto o = small_options();
    o.batch = 5;  // not a multiple of 2 or 3: lanes get unequal shares
    auto run = [&](std::size_t threads, int steps) {
        set_num_threads(threads);
        Trainer<4> t(o);
        std::vector<double> losses;
        for (int s = 0; s < steps; ++s) losses.push_back(t.train_step(src).loss);
        return std::pair{weights(t), losses};
    };
    const auto one = run(1, 3);
    for (std::size_t threads : {2u, 3u, 8u}) {
        CAPTURE(threads);
        const auto many = run(threads, 3);
        CHECK(many.first == one.first);
        CHECK(many.second == one.second);
    }
    // A run checkpointed on 2 threads and resumed on 3 ends where the one-thread run does.
    set_num_threads(2);
    Trainer<4> a(o);
    a.train_step(src);
    const auto ck = a.checkpoint_bytes();
    set_num_threads(3);
    Trainer<4> b(o);
    b.load_checkpoint(ck, "memory");
    b.train_step(src);
    b.train_step(src);
    CHECK(weights(b) == one.first);
    // Called from inside a pool task, the step's lanes all run on the calling thread (the
    // pool's fallback for nested and concurrent calls): same weights, no hang.
    set_num_threads(2);
    Trainer<4> c(o);
    parallel_for(2, [&](std::size_t begin, std::size_t) {
        if (begin == 0)
            for (int s = 0; s < 3; ++s) c.train_step(src);
    });
    CHECK(weights(c) == one.first);
    set_num_threads(0);
}

TEST_CASE("GAN training (thread in the name: also under TSan): bit-identical on any thread count, resumable, D learns") {
    ToySource src;
    auto o = small_options();
    o.batch = 5;
    o.gan_weight = 0.05;
    auto d_weights = [](Trainer<4>& t) {
        std::vector<float> w;
        t.discriminator().for_each_parameter([&](nn::ParameterRef<float> p) { w.insert(w.end(), p.values.begin(), p.values.end()); });
        return w;
    };
    auto run = [&](std::size_t threads, int steps) {
        set_num_threads(threads);
        Trainer<4> t(o);
        std::vector<double> losses, adv;
        for (int s = 0; s < steps; ++s) {
            const StepResult r = t.train_step(src);
            losses.push_back(r.loss);
            adv.push_back(r.discriminator);
            CHECK(r.adversarial > 0.0);
            CHECK(std::isfinite(r.discriminator));
        }
        return std::tuple{weights(t), d_weights(t), losses, adv};
    };
    const auto one = run(1, 3);
    CHECK(std::get<1>(one).size() > 100);  // a discriminator was trained
    for (std::size_t threads : {2u, 3u}) {
        CAPTURE(threads);
        const auto many = run(threads, 3);
        CHECK(std::get<0>(many) == std::get<0>(one));
        CHECK(std::get<1>(many) == std::get<1>(one));
        CHECK(std::get<2>(many) == std::get<2>(one));
    }
    // The GAN term changes the generator's path; the loss includes w * bce(D(F(P-hat)), 1).
    auto plain = small_options();
    plain.batch = 5;
    set_num_threads(1);
    Trainer<4> p(plain), g(o);
    const StepResult rp = p.train_step(src), rg = g.train_step(src);
    CHECK(rg.loss == doctest::Approx(rp.loss + 0.05 * rg.adversarial).epsilon(1e-9));
    CHECK(rp.adversarial == 0.0);
    // Checkpoints: version 3 with D, resumable bit-identically; a GAN checkpoint does not resume a plain run.
    Trainer<4> a(o);
    a.train_step(src);
    const auto ck = a.checkpoint_bytes();
    Trainer<4> b(o);
    b.load_checkpoint(ck, "memory");
    b.train_step(src);
    b.train_step(src);
    CHECK(weights(b) == std::get<0>(one));
    CHECK(d_weights(b) == std::get<1>(one));
    Trainer<4> q(plain);
    CHECK_THROWS_WITH_AS(q.load_checkpoint(ck, "gan.ckpt"), doctest::Contains("holds a discriminator"), std::runtime_error);
    Trainer<4> r(o);
    CHECK_THROWS_WITH_AS(r.load_checkpoint(p.checkpoint_bytes(), "plain.ckpt"), doctest::Contains("has no discriminator"), std::runtime_error);
    TrainOptions bad = o;
    bad.gan_weight = -1.0;
    CHECK_THROWS_AS(Trainer<4>{bad}, std::invalid_argument);
    set_num_threads(0);
}

TEST_CASE("an error in one thread's lane of a parallel step propagates, without a hang, and the trainer stays usable") {
    struct FailingSource {
        ToySource good;
        std::uint64_t bad_index;
        TrainingSample sample(std::uint64_t i) const {
            if (i == bad_index) throw std::runtime_error("sample " + std::to_string(i) + " is unreadable");
            return good.sample(i);
        }
    };
    auto o = small_options();
    o.batch = 4;
    for (std::uint64_t bad : {0u, 1u, 3u}) {
        CAPTURE(bad);
        set_num_threads(2);
        Trainer<4> t(o);
        CHECK_THROWS_WITH_AS(t.train_step(FailingSource{ToySource{}, bad}), doctest::Contains("unreadable"), std::runtime_error);
        CHECK(t.step() == 0);  // no update was made
        // The next step works (the failed one is retried from the same samples).
        const auto r = t.train_step(ToySource{});
        CHECK(std::isfinite(r.loss));
        CHECK(t.step() == 1);
    }
    set_num_threads(0);
}

TEST_CASE("fine-tuning starts from a model file's weights; the T-hat head keeps its initialisation") {
    Trainer<4> a(small_options());
    TrainOptions other = small_options();
    other.seed = 99;
    Trainer<4> b(other), c(other);
    const std::vector<unsigned char> bytes = model_bytes(a.network());
    b.initialise_from(bytes, "a.pdnm");
    std::size_t same = 0, differ = 0;
    std::vector<std::string> differing;
    std::map<std::string, std::vector<float>> wa, wc;
    a.network().for_each_parameter([&](nn::ParameterRef<float> p) { wa[p.name].assign(p.values.begin(), p.values.end()); });
    c.network().for_each_parameter([&](nn::ParameterRef<float> p) { wc[p.name].assign(p.values.begin(), p.values.end()); });
    b.network().for_each_parameter([&](nn::ParameterRef<float> p) {
        const std::vector<float> v(p.values.begin(), p.values.end());
        if (v == wa[p.name]) ++same;
        else {
            ++differ;
            differing.push_back(p.name);
            CHECK(v == wc[p.name]);  // untouched: seed 99's initialisation
        }
    });
    CHECK(same > 20);
    REQUIRE(differ >= 1);
    for (const std::string& n : differing) CHECK(n.rfind("t_head", 0) == 0);
    std::vector<unsigned char> corrupt = bytes;
    corrupt[corrupt.size() / 2] ^= 0x5a;
    Trainer<4> d(other);
    CHECK_THROWS_AS(d.initialise_from(corrupt, "corrupt.pdnm"), std::runtime_error);
    Trainer<8> wrong_width(other);
    CHECK_THROWS_AS(wrong_width.initialise_from(bytes, "a.pdnm"), std::runtime_error);
}

TEST_CASE("the loss uses the sample's blur family: its F, with an exact gradient") {
    const std::size_t n = 24;
    Image t(n, n), sigma(n, n), atten(n, n, 0.85f);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) {
            t(i, j) = static_cast<float>(0.5 + 0.4 * std::sin(0.7 * double(i)) * std::cos(0.5 * double(j)));
            sigma(i, j) = static_cast<float>(0.5 + 2.0 * double(j) / double(n));
        }
    TrainingSample gauss{t, t, sigma, atten, {}};
    TrainingSample mixed = gauss;
    mixed.blur = blur_model(BlurFamily::mixture);
    // with_forward_model picks ForwardModel for the Gaussian, the family's scene otherwise
    const Image fg = with_forward_model(gauss, [&](const auto& F) { return F.apply(t); });
    const Image fm = with_forward_model(mixed, [&](const auto& F) { return F.apply(t); });
    const Image fg_ref = ForwardModel(sigma, atten).apply(t), fm_ref = surface_scene(sigma, atten, mixed.blur).apply_model(t);
    CHECK(std::equal(fg.data(), fg.data() + fg.size(), fg_ref.data()));
    CHECK(std::equal(fm.data(), fm.data() + fm.size(), fm_ref.data()));
    CHECK_FALSE(std::equal(fg.data(), fg.data() + fg.size(), fm.data()));
    // The loss's gradient through the family's F and Fᵀ against central differences (double).
    const SurfaceScene F = surface_scene(sigma, atten, mixed.blur);
    BasicImage<double> p(n, n), empty;
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = 0.3 + 0.4 * double((i * 37) % 11) / 11.0;
    BasicImage<double> td(n, n);
    for (std::size_t i = 0; i < td.size(); ++i) td[i] = t[i];
    const test_helpers::InDouble<SurfaceScene> Fd{F};  // F runs in float inside
    LossOptions lo;
    lo.lambda = 0.0;
    lo.reconstruction = ReconstructionLoss::ssim;
    const auto lv = loss_and_gradient(Fd, p, empty, td, lo);
    for (std::size_t k : {std::size_t(30), std::size_t(250), std::size_t(401)}) {
        const double h = 1e-3;
        BasicImage<double> a = p, b = p;
        a[k] += h;
        b[k] -= h;
        const double num = (loss_and_gradient(Fd, a, empty, td, lo).total - loss_and_gradient(Fd, b, empty, td, lo).total) / (2 * h);
        CAPTURE(k);
        CHECK(lv.d_p_hat[k] == doctest::Approx(num).epsilon(2e-2).scale(1e-4));  // F runs in float: 1e-3 steps, 2 % tolerance
    }
}

TEST_CASE("the loss decreases over a short run (1 thread, deterministic)") {
    // 12 steps of batch 2 on ToySource at a constant learning rate of 5e-3 (small_options'
    // seed 5 and gradient clipping, no schedule). The per-step loss depends on the samples
    // (step 10's are harder), so compare the means of the first and the last 3 steps.
    // Measured (AVX-512 build): first 1.984, last 1.394, ratio 0.70; the same ratio is 0.89
    // at lr 3e-3, 0.41 at 7e-3 and 0.36 at 1e-2, and 0.51-0.70 for init seeds 2, 3, 4 at
    // 5e-3 (seed 1 is an outlier that barely moves, 0.95), so requiring < 0.85 leaves a
    // margin of 0.15 for rounding differences between instruction sets.
    set_num_threads(1);
    ToySource src;
    auto o = small_options();
    o.adam.lr = 5e-3;
    o.adam.schedule = nullptr;
    Trainer<4> t(o);
    std::vector<double> loss;
    for (int s = 0; s < 12; ++s) loss.push_back(t.train_step(src).loss);
    set_num_threads(0);
    const double first = (loss[0] + loss[1] + loss[2]) / 3, last = (loss[9] + loss[10] + loss[11]) / 3;
    MESSAGE("mean loss of steps 1-3 " << first << ", of steps 10-12 " << last << " (ratio " << last / first << ")");
    CHECK(std::isfinite(first));
    CHECK(last < 0.85 * first);
}

TEST_CASE("the loss stays finite on extreme batches") {
    for (auto kind : {ToySource::black, ToySource::white, ToySource::max_blur}) {
        ToySource src;
        src.kind = kind;
        for (auto la : {ReconstructionLoss::ssim, ReconstructionLoss::l1, ReconstructionLoss::l1_ssim}) {
            auto o = small_options();
            o.loss.reconstruction = la;
            Trainer<4> t(o);
            for (int s = 0; s < 3; ++s) {
                const auto r = t.train_step(src);
                CHECK(std::isfinite(r.loss));
                CHECK(std::isfinite(r.grad_norm));
            }
        }
    }
}

TEST_CASE("validation reports compensated and uncompensated quality, the same on any thread count") {
    ToySource src;
    Trainer<4> t(small_options());
    std::vector<TrainingSample> val{src.sample(100), src.sample(101)};
    const auto v = t.validate(val);
    CHECK(std::isfinite(v.psnr));
    CHECK(v.ssim <= 1.0);
    CHECK(v.ssim_uncompensated > 0.0);
    // Samples are validated in parallel; the means do not depend on the thread count.
    std::vector<TrainingSample> five;
    for (std::uint64_t i = 0; i < 5; ++i) five.push_back(src.sample(200 + i));
    set_num_threads(1);
    const auto a = t.validate(five);
    set_num_threads(2);
    const auto b = t.validate(five);
    set_num_threads(3);
    const auto c = t.validate(five);
    set_num_threads(0);
    CHECK(a.psnr == b.psnr);
    CHECK(a.ssim == b.ssim);
    CHECK(a.psnr == c.psnr);
    CHECK(a.ssim_uncompensated == c.ssim_uncompensated);
    CHECK(t.validate(std::vector<TrainingSample>{}).psnr == 0.0);
}
}  // namespace test_trainer
