// SPDX-License-Identifier: MIT
// Training a small ProDebNet (C = 8) for a few minutes on simulated scenes, printing progress.
//
//   example_train_small [image_dir depth_dir] [steps]
// Without folders it trains on procedural targets and depth maps, so it runs anywhere.
// Built against the single header only.
#include <prodeb/prodeb.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {
/// Procedural scenes: a random smooth target on a random procedural surface.
struct ProceduralSource {
    std::size_t n = 64;
    TrainingSample sample(std::uint64_t i) const {
        SceneRng rng = SceneRng::for_item(7, 0, i);
        Image target = smooth_random_field({n, n}, rng, 0.05, 0.95);
        Image depth = random_procedural_depth({n, n}, rng);
        const double h = rng.uniform(0.0, 255.0);
        ForwardModel F = forward_model_from_depth(depth, h);
        Image observed = F.apply(target);
        add_gaussian_noise(observed, 0.01, rng.next());
        return {std::move(target), std::move(observed), F.sigma(), F.attenuation(), {}};
    }
};
}  // namespace

int main(int argc, char** argv) {
    const std::uint64_t steps = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : argc == 2 ? std::strtoull(argv[1], nullptr, 10) : 200;
    TrainOptions opt;
    opt.batch = 4;
    opt.adam.clip_grad_norm = 1.0;
    Trainer<8> trainer(opt);
    ProceduralSource procedural;
    const auto t0 = std::chrono::steady_clock::now();
    auto step_once = [&](auto& source) {
        const StepResult r = trainer.train_step(source);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (trainer.step() % 10 == 0 || trainer.step() == steps)
            std::printf("step %4llu/%llu  loss %.4f  SSIM(F(P), T') %.4f  %.1f img/s\n", static_cast<unsigned long long>(trainer.step()),
                        static_cast<unsigned long long>(steps), r.loss, r.projection_ssim, double(trainer.step() * opt.batch) / s);
    };
    if (argc > 2) {
        SamplerOptions so;
        so.crop = {64, 64};
        const SceneSampler sampler(argv[1], argv[2], so);
        struct {
            const SceneSampler& s;
            TrainingSample sample(std::uint64_t i) const {
                SceneSample x = s.sample(i);
                return {std::move(x.target), std::move(x.observed), x.sigma(), x.attenuation(), x.blur};
            }
        } source{sampler};
        while (trainer.step() < steps) step_once(source);
    } else {
        while (trainer.step() < steps) step_once(procedural);
    }
    std::vector<TrainingSample> val;
    for (std::uint64_t i = 0; i < 8; ++i) val.push_back(procedural.sample(1000000 + i));
    const ValidationResult v = trainer.validate(val);
    std::printf("validation: SSIM(F(P), T') %.4f (uncompensated %.4f), PSNR %.2f dB (uncompensated %.2f dB)\n", v.ssim,
                v.ssim_uncompensated, v.psnr, v.psnr_uncompensated);
    return 0;
}
