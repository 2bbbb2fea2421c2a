// SPDX-License-Identifier: MIT
// prodeb train — trains ProDebNet on simulated scenes drawn from image and depth folders.
#include "blur_args.hpp"
#include "command.hpp"
#include "prodebnet_models.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/prodebnet/trainer.hpp>
#include <prodeb/report/csv.hpp>
#include <prodeb/report/training_plot.hpp>
#include <prodeb/scene/sampler.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <memory>
#include <sstream>

#if defined(PRODEB_WITH_MPI)
#include <prodeb/interop/mpi.hpp>
#endif

namespace cmd_train {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;
using namespace prodeb::prodebnet;

std::atomic<int> g_signal{0};
extern "C" void on_signal(int s) { g_signal.store(s); }

/// The scene sampler as a trainer sample source (F = diag(a)·A of the sample's maps).
struct SamplerSource {
    const SceneSampler& sampler;
    Split split = Split::training;
    TrainingSample sample(std::uint64_t i) const {
        SceneSample s = sampler.sample(i, split);
        return {std::move(s.target), std::move(s.observed), s.sigma(), s.attenuation(), s.blur};
    }
};

/// The training log with only the rows of steps up to `step` (and its header), rewritten
/// atomically: a run killed after its last checkpoint logged steps that --resume repeats.
/// Returns whether the log has its header (a run killed early may have left none, or no log).
bool trim_log(const std::string& path, std::uint64_t step) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::string line, kept;
    bool first = true, has_header = false;
    while (std::getline(in, line)) {
        if (first && line.rfind("step,", 0) == 0) {
            has_header = true;
        } else {
            char* end = nullptr;
            const unsigned long long s = std::strtoull(line.c_str(), &end, 10);
            if (end == line.c_str() || *end != ',' || s > step) continue;  // a later step, or a row cut short by the kill
        }
        first = false;
        kept += line + "\n";
    }
    in.close();
    if (!has_header) kept.clear();  // rows without the header: start the log again
    prodeb::report::write_text_file(path, kept);
    return has_header;
}

std::string hms(double seconds) {
    const long s = static_cast<long>(seconds + 0.5);
    char b[32];
    std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
    return b;
}

/// What a data-parallel run (mpirun -np N, PRODEB_WITH_MPI builds) shares between its processes:
/// process 0 reads the files every process needs and writes every output; the gradient exchange;
/// agreement on when to stop. One process: nothing is shared.
struct Job {
    prodeb_cli::Processes processes = prodeb_cli::processes();
#if defined(PRODEB_WITH_MPI)
    std::unique_ptr<prodeb::mpi::MpiGradientExchange> exchange;
    explicit Job(bool overlap)
        : exchange(processes.count > 1 ? std::make_unique<prodeb::mpi::MpiGradientExchange>(MPI_COMM_WORLD, std::size_t(1) << 16, overlap)
                                       : nullptr) {}
#else
    explicit Job(bool) {}
#endif
    bool leader() const { return processes.leader(); }
    /// `read()`'s bytes on process 0, sent to every process.
    template <class Read>
    std::vector<unsigned char> bytes_from_leader(Read&& read) const {
        std::vector<unsigned char> b;
        if (leader()) b = read();
#if defined(PRODEB_WITH_MPI)
        if (exchange) prodeb::mpi::broadcast_bytes(b);
#endif
        return b;
    }
    /// The signal any process got (0: none), the same on every process.
    int signal_anywhere(int own) const {
#if defined(PRODEB_WITH_MPI)
        if (exchange) return prodeb::mpi::max_over_processes(own);
#endif
        return own;
    }
    /// Process 0's time in the gradient exchange, per step (MPI runs).
    void report([[maybe_unused]] std::uint64_t steps, [[maybe_unused]] double seconds) const {
#if defined(PRODEB_WITH_MPI)
        if (!exchange || steps == 0) return;
        const double n = double(steps);
        std::fprintf(stderr, "  %.1f ms per step, of which %.1f ms in the gradient exchange after the backward and %.1f ms during it (process 0)\n",
                     1000.0 * seconds / n, 1000.0 * exchange->waiting_seconds() / n, 1000.0 * exchange->overlapped_seconds() / n);
#endif
    }
    template <class Trainer, class Source>
    StepResult step(Trainer& trainer, const Source& source) const {
#if defined(PRODEB_WITH_MPI)
        if (exchange) return trainer.train_step(source, *exchange);
#endif
        return trainer.train_step(source);
    }
};

template <std::size_t C>
int train(const prodeb_cli::Args& args) {
    const Job job(!args.flag("no-overlap"));
    const bool leader = job.leader();
    const std::string out = args.required("out");
    const std::string ckpt = out + ".ckpt";
    const std::string log_path = args.get("log").value_or(out + ".log.csv");
    const auto steps = static_cast<std::uint64_t>(args.integer("steps", 1000, 1, 100000000));
    // --stop-after ends this run early (model and checkpoint written) without changing the schedule,
    // which --steps fixes: runs joined by --resume then give the weights of one uninterrupted run.
    const auto stop_after = static_cast<std::uint64_t>(args.integer("stop-after", static_cast<long long>(steps), 1, static_cast<long long>(steps)));
    const auto ckpt_every = static_cast<std::uint64_t>(args.integer("checkpoint-every", 100, 1, 100000000));
    const auto val_every = static_cast<std::uint64_t>(args.integer("validate-every", 250, 1, 100000000));
    const auto val_count = static_cast<std::size_t>(args.integer("validation-samples", 16, 0, 100000));
    const std::string schedule = args.get("schedule").value_or("cosine");
    if (schedule != "constant" && schedule != "cosine") throw prodeb_cli::UsageError("--schedule must be constant or cosine");

    TrainOptions to;
    to.batch = static_cast<std::size_t>(args.integer("batch", 8, 1, 4096));
    to.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, (1ll << 62)));
    to.adam.lr = args.number("lr", 1e-3, 1e-8, 1.0);
    to.adam.clip_grad_norm = args.number("clip", 1.0, 0.0, 1e6);
    if (schedule == "cosine") to.adam.schedule = nn::cosine_schedule(steps, std::min<std::uint64_t>(100, steps / 20));
    try {
        to.loss.reconstruction = parse_reconstruction_loss(args.get("loss").value_or("ssim"));
    } catch (const std::invalid_argument& e) {
        throw prodeb_cli::UsageError("option --loss: " + prodeb_cli::bare(e));
    }
    to.loss.lambda = args.number("lambda", 1.0, 0.0, 1e6);
    to.gan_weight = args.number("gan", 0.0, 0.0, 1e3);
    to.discriminator_adam.lr = args.number("gan-lr", to.discriminator_adam.lr, 1e-8, 1.0);
    if (args.has("gan-lr") && to.gan_weight == 0.0) throw prodeb_cli::UsageError("--gan-lr goes with --gan W (W > 0)");
    to.loss.target_scale = prodeb_cli::parse_target_scale(args);

    SamplerOptions so;
    const auto crop = static_cast<std::size_t>(args.integer("crop", 128, 12, 4096));
    so.crop = {crop, crop};
    if (to.gan_weight > 0.0 && crop % 8 != 0)  // before any file is read: the discriminator pools three times by 2
        throw prodeb_cli::UsageError("--gan needs --crop to be a multiple of 8 (the discriminator pools three times by 2), not " +
                                     std::to_string(crop));
    so.seed = to.seed;
    so.read = prodeb_cli::resource_limits().read;
    so.noise_max = args.number("noise-max", 0.02, 0.0, 1.0);
    so.procedural_probability = args.number("procedural", 0.5, 0.0, 1.0);
    so.validation_every = static_cast<std::size_t>(args.integer("validation-every", 10, 0, 1000000));
    so.blur_gain_min = so.blur_gain_max = prodeb_cli::parse_blur_gain(args);
    so.atten_gain = prodeb_cli::parse_atten_gain(args);
    so.blur_families = prodeb_cli::parse_blur_choice(args, prodeb_cli::BlurUse::training).families;
    so.blur_gain_max = args.number("blur-gain-max", so.blur_gain_min, so.blur_gain_min, prodeb::max_blur_sigma);
    so.synthetic_probability = args.number("synthetic", 0.0, 0.0, 1.0);
    so.target_rotations = args.flag("rotate");
    const double gamma = args.number("gamma-max", 1.0, 1.0, 10.0);
    so.gamma_min = 1.0 / gamma;
    so.gamma_max = gamma;
    so.contrast_min = args.number("contrast-min", 1.0, 0.0, 1.0);
    const std::optional<std::string> init = args.get("init");
    const std::optional<std::string> plot_path = args.get("plot");
    if (plot_path) prodeb_cli::require_extension(*plot_path, ".svg", "plot", "'" + *plot_path + "' must end in .svg");
    if (init && args.flag("resume")) throw prodeb_cli::UsageError("--init starts a new run; --resume continues one: give one of them");
    if (leader)
        std::cerr << "prodeb train: loading images from " << args.required("images") << " and depth maps from " << args.required("depths") << "\n";
    const SceneSampler sampler(args.required("images"), args.required("depths"), so);
    if (leader)
        std::cerr << "  " << sampler.image_files().size() << " training images, " << sampler.image_files(Split::validation).size()
              << " validation images; " << sampler.depth_files().size() << " + " << sampler.depth_files(Split::validation).size()
              << " depth maps; width C=" << C << ", crop " << crop << ", batch " << to.batch << ", " << steps << " steps, "
              << num_threads() << " threads"
              << (job.processes.count > 1 ? " in each of " + std::to_string(job.processes.count) + " processes (MPI)" : std::string()) << "\n";
    const SamplerSource source{sampler};
    std::vector<TrainingSample> validation;
    if (leader && val_count > 0 && !sampler.image_files(Split::validation).empty()) {  // process 0 validates
        const SamplerSource vs{sampler, Split::validation};
        for (std::size_t i = 0; i < val_count; ++i) validation.push_back(vs.sample(i));
    }

    Trainer<C> trainer(to);
    if (init) {
        const auto bytes = job.bytes_from_leader([&] { return prodeb::prodebnet::read_model_file(*init, prodeb_cli::resource_limits().model); });
        trainer.initialise_from(bytes, *init, prodeb_cli::resource_limits().model);
        if (leader) std::cerr << "  initialised from " << *init << "\n";
    }
    const bool resume = args.flag("resume");
    bool log_has_header = false;
    if (resume) {
        trainer.load_checkpoint(job.bytes_from_leader([&] { return trainer.read_checkpoint_file(ckpt); }), ckpt);
        if (leader) {
            std::cerr << "  resumed from " << ckpt << " at step " << trainer.step() << "\n";
            log_has_header = trim_log(log_path, trainer.step());
        }
    } else if (leader) {
        // Step 0 is a checkpoint too: a run stopped at any moment after its set-up can be resumed.
        trainer.save_checkpoint(ckpt);
        save_model(trainer.network(), out);
    }
    if (leader && trainer.step() >= stop_after)
        std::cerr << "  already at step " << trainer.step() << " of " << steps
                  << (stop_after < steps ? " (--stop-after " + std::to_string(stop_after) + ")" : std::string()) << "\n";
    std::ofstream log;  // process 0's
    if (leader) log.open(log_path, resume ? std::ios::app : std::ios::trunc);
    if (leader && !log) throw std::runtime_error("cannot write the training log " + log_path);
    if (leader && !log_has_header)
        log << "step,loss,projection_ssim,grad_norm,val_psnr,val_ssim,val_psnr_uncompensated,val_ssim_uncompensated,seconds" << std::endl;

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t start = trainer.step();
    double ema_loss = 0;
    auto validate_and_log = [&](const StepResult& r, double elapsed) {
        const ValidationResult v = trainer.validate(validation);
        log << trainer.step() << "," << r.loss << "," << r.projection_ssim << "," << r.grad_norm << "," << v.psnr << "," << v.ssim << ","
            << v.psnr_uncompensated << "," << v.ssim_uncompensated << "," << elapsed << "\n";
        log.flush();
        if (plot_path) {  // the whole log, earlier runs joined by --resume included
            std::ifstream in(log_path, std::ios::binary);
            const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
            prodeb::report::write_text_file(*plot_path, prodeb::report::render_training_plot(text, "prodeb train: validation of " + out));
        }
        std::fprintf(stderr, "\n  step %llu: validation PSNR %.2f dB SSIM %.4f (uncompensated %.2f dB, %.4f)\n",
                     static_cast<unsigned long long>(trainer.step()), v.psnr, v.ssim, v.psnr_uncompensated, v.ssim_uncompensated);
    };
    StepResult last{};
    while (trainer.step() < stop_after) {
        last = job.step(trainer, source);
        ema_loss = trainer.step() == start + 1 ? last.loss : 0.95 * ema_loss + 0.05 * last.loss;
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double done = double(trainer.step() - start);
        const double ips = done * double(to.batch) / elapsed;
        const double eta = elapsed / done * double(stop_after - trainer.step());
        const int sig = job.signal_anywhere(g_signal.load());
        if (!leader) {  // the others only compute their shares, and stop at the same step
            if (sig) return 130;
            continue;
        }
        std::fprintf(stderr, "\r  [%llu/%llu] loss %.4f (avg %.4f) F(P) SSIM %.4f | %.1f img/s | ETA %s   ",
                     static_cast<unsigned long long>(trainer.step()), static_cast<unsigned long long>(steps), last.loss, ema_loss,
                     last.projection_ssim, ips, hms(eta).c_str());
        if (!validation.empty() && (trainer.step() % val_every == 0 || trainer.step() == steps)) validate_and_log(last, elapsed);
        else {
            log << trainer.step() << "," << last.loss << "," << last.projection_ssim << "," << last.grad_norm << ",,,,," << elapsed << "\n";
        }
        if (trainer.step() % ckpt_every == 0 || trainer.step() == stop_after || sig) {
            log.flush();  // the log holds every step up to the checkpoint before the checkpoint exists
            if (!log) throw std::runtime_error("cannot write the training log " + log_path);
            trainer.save_checkpoint(ckpt);
            save_model(trainer.network(), out);
        }
        if (sig) {
            std::fprintf(stderr, "\n  interrupted (signal %d): checkpoint %s written at step %llu; continue with --resume\n", sig,
                         ckpt.c_str(), static_cast<unsigned long long>(trainer.step()));
            return 130;
        }
    }
    if (!leader) return 0;
    if (trainer.step() == start) {  // nothing to do: still write the model
        save_model(trainer.network(), out);
    }
    std::fprintf(stderr, "\n  wrote %s (and checkpoint %s)\n", out.c_str(), ckpt.c_str());
    job.report(trainer.step() - start, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (trainer.step() < steps)
        std::fprintf(stderr, "  stopped at step %llu of %llu (--stop-after); continue with --resume\n",
                     static_cast<unsigned long long>(trainer.step()), static_cast<unsigned long long>(steps));
    return 0;
}

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(argv,
                          prodeb_cli::with_threads_option(prodeb_cli::with_target_scale_option(
                              {"images", "depths", "width", "steps", "out", "batch", "crop", "lr", "clip", "schedule", "loss", "lambda", "seed",
                               "checkpoint-every", "validate-every", "validation-samples", "validation-every", "log", "noise-max", "procedural",
                               "blur-gain", "atten-gain", "blur", "blur-gain-max", "synthetic", "gamma-max", "contrast-min", "init", "plot", "gan", "gan-lr",
                               "stop-after"})),
                          {"resume", "rotate", "no-overlap"});
    prodeb_cli::apply_threads_option(args);
    const auto width = static_cast<std::size_t>(args.integer("width", 16, 1, 1024));
    bool known = false;
    for (std::size_t w : prodeb::prodebnet::supported_widths) known = known || w == width;
    if (!known) throw prodeb_cli::UsageError("--width must be one of " + prodeb::prodebnet::supported_widths_text());
    (void)args.required("images");
    (void)args.required("depths");
    (void)args.required("out");
    return prodeb::prodebnet::with_width(width, [&](auto c) { return train<decltype(c)::value>(args); });
}

const std::string usage =
    std::string(
        "usage: prodeb train --images DIR --depths DIR [--width 8|16|32|64] [--steps N] --out MODEL [--resume] [--stop-after N]\n"
        "                    [--batch 8] [--crop 128] [--lr 1e-3] [--clip 1] [--schedule cosine|constant]\n"
        "                    [--loss ssim|l1|l1+ssim] [--lambda 1] [--seed 1] [--checkpoint-every 100]\n"
        "                    [--validate-every 250] [--validation-samples 16] [--validation-every 10] [--log F.csv]\n"
        "                    [--noise-max 0.02] [--procedural 0.5] [--blur-gain 3] [--atten-gain 0.15]\n"
        "                    [--blur F[,F...]|random] [--blur-gain-max G2] [--synthetic P] [--rotate] [--gamma-max G]\n"
        "                    [--contrast-min C] [--init MODEL] [--plot F.svg] [--gan W] [--gan-lr X] [--target-scale S]\n"
        "                    [--threads N] [--no-overlap]\n\n"
        "Draws (target crop, depth map, focus, noise) scenes reproducibly from --seed; every --validation-every-th\n"
        "file (by name) is held out for validation. Progress goes to stderr, the log (default MODEL.log.csv) gets\n"
        "one row per step with validation PSNR/SSIM of F(P) against T' every --validate-every steps. The model and\n"
        "a checkpoint MODEL.ckpt are written atomically before the first step, every --checkpoint-every steps and\n"
        "on SIGINT/SIGTERM; --resume continues from MODEL.ckpt (also after SIGKILL: it loses at most the steps\n"
        "since the last checkpoint, and drops their log rows) and gives the same weights as an uninterrupted run.\n\n"
        "data:\n"
        "  --images DIR             the target images (every readable image file of DIR)\n"
        "  --depths DIR             the depth maps (8/16-bit: value/maxval*255; PFM: as stored, in [0,255])\n"
        "  --crop N                 side of the square training crops, 12 to 4096 (default 128)\n"
        "  --procedural P           share of scenes with a procedural depth map, in [0,1] (default 0.5)\n"
        "  --noise-max S            camera noise sigma drawn from [0, S], S in [0,1] (default 0.02)\n"
        "  --validation-every K     every K-th file of each folder (by name) is validation; 0: none (default 10)\n"
        "  --validation-samples N   validation scenes scored every --validate-every steps (default 16; 0: none)\n"
        "augmentation (off by default; validation scenes are drawn the same way):\n"
        "  --synthetic P            share of targets replaced by synthetic edges, lines, discs, stripes and text\n"
        "  --rotate                 quarter turns of the target crop\n"
        "  --gamma-max G            target gamma T^g, g log-uniform in [1/G, G], G in [1, 10] (default 1)\n"
        "  --contrast-min C         target contrast scaled about its mean by c uniform in [C, 1] (default 1)\n"
        "  --blur-gain-max G2       blur gain uniform in [--blur-gain, G2] per scene (default: --blur-gain)\n"
        "the forward model (the same rules as every command's):\n") +
    prodeb_cli::blur_gain_help(27) + prodeb_cli::atten_gain_help(27) + prodeb_cli::target_scale_help(27) +
    prodeb_cli::blur_options_help(27, prodeb_cli::BlurUse::training) +
    "training:\n"
    "  --width C                network width C: 8, 16, 32 or 64 (default 16)\n"
    "  --steps N                optimiser steps in all, also when resuming (default 1000)\n"
    "  --stop-after N           end this run after step N <= --steps (model and checkpoint written; the schedule\n"
    "                           still spans --steps): continue later with --resume\n"
    "  --batch N                scenes per step, 1 to 4096 (default 8)\n"
    "  --lr X                   Adam learning rate in [1e-8, 1] (default 1e-3)\n"
    "  --clip X                 cap on the global gradient L2 norm; 0: none (default 1)\n"
    "  --schedule S             learning rate: cosine (default; warm-up of min(100, N/20) steps) or constant\n"
    "  --loss L                 the projection term: ssim (1 - SSIM, default), l1, or l1+ssim\n"
    "  --lambda X               weight of the 1 - SSIM(T, T-hat) term, >= 0 (default 1)\n"
    "  --gan W                  add W * the GAN term: a patch discriminator on F(P-hat) against T', trained with the\n"
    "                           generator (paper Table 2; default 0: none). Crops must be multiples of 8\n"
    "  --gan-lr X               the discriminator's Adam learning rate (default 2e-4, beta1 0.5)\n"
    "  --seed N                 seeds the scenes and the initial weights (default 1)\n"
    "output:\n"
    "  --out MODEL              the model file (checkpoint: MODEL.ckpt)\n"
    "  --plot F.svg             validation SSIM and PSNR against the step, rewritten at every validation from the\n"
    "                           log (all runs joined by --resume)\n"
    "  --log F.csv              the training log (default MODEL.log.csv; appended to with --resume)\n"
    "  --checkpoint-every N     write model and checkpoint every N steps (default 100)\n"
    "  --validate-every N       score the validation scenes every N steps (default 250)\n"
    "  --resume                 continue from MODEL.ckpt\n"
    "data-parallel (mpirun -np N prodeb train ..., a build with -DPRODEB_WITH_MPI=ON; docs/benchmarks.md):\n"
    "  each process computes its contiguous share of every batch (--threads per process); the gradients are\n"
    "  summed in sample order, so the weights are the one-process run's bit for bit, for any N; process 0 reads\n"
    "  --resume's checkpoint and --init's model and writes every output; every process reads the data folders\n"
    "  --no-overlap             sum the gradients after the backward of a process's last sample, not during it\n"
    "                           (for measuring the overlap; the result is the same)\n" +
    prodeb_cli::threads_option_help(27) +
    "\nExit codes: 0 success (also --stop-after), 1 runtime error (unreadable folder, file or checkpoint, a\n"
    "write that fails), 2 usage error, 130 interrupted by SIGINT or SIGTERM (the checkpoint is written:\n"
    "continue with --resume).\n";

const prodeb_cli::Registrar reg({"train", "train ProDebNet on simulated scenes from image and depth folders", usage, run, true});
}  // namespace cmd_train
