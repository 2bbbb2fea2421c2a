// SPDX-License-Identifier: MIT
// prodeb — training ProDebNet (docs/design.md §6): batches of simulated scenes, the loss through F,
// Adam, validation, and checkpoints that resume bit-identically.
//
// Samples come from any source with `TrainingSample sample(std::uint64_t index) const` that
// is a pure function of the index and safe to call from several threads (the scene sampler
// is). Step s uses samples s·batch … s·batch + batch − 1, so a resumed run sees exactly the
// samples an uninterrupted run would.
//
// Threads work on whole samples: with k = min(threads, batch) > 1, sample i runs on lane
// i mod k, a replica of the network holding only that sample's gradient; each sample's gradient
// is kept, and they are added to a total that starts at zero in sample order 0, 1, …, batch − 1
// (one step path for every run: a run of one process is a data-parallel run with a
// SingleProcess exchange, gradient_exchange.hpp). The sum does not depend on where a sample
// ran, so the weights are bit-identical for any thread count. Sampling, the forward model and the loss
// run on the lanes too, which is why this scales where splitting each layer over the threads
// did not (small maps, and a serial loss).
//
// GAN term (TrainOptions::gan_weight = w > 0; the paper's Table 2): a patch
// discriminator D (discriminator.hpp) judges what the camera sees. Per sample, from the same
// forward pass: the generator's loss gets w·bce(D(F(P̂)), 1) and its gradient through D (held
// fixed) and Fᵀ; D's gradient is that of bce(D(T'), 1) + bce(D(F(P̂)), 0). Every lane holds a copy
// of D with the step's weights; D's per-sample gradients are added in sample order like the
// generator's, so a GAN run is bit-identical on any thread count too. After the generator's Adam
// step, D takes its own (discriminator_adam). Checkpoints of a GAN run are version 3: D's
// parameters and Adam state follow the generator's.
//
// Data-parallel runs (train_step with a GradientExchange, gradient_exchange.hpp; over MPI:
// interop/mpi.hpp): each process computes the samples of its share of the batch, keeping each
// sample's gradient, and the exchange adds them in the same sample order across the processes, so
// the weights after any step are the one-process run's bit for bit, for any number of processes
// and threads.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/file_io.hpp"
#include "prodeb/metrics/psnr.hpp"
#include "prodeb/metrics/ssim.hpp"
#include "prodeb/nn/adam.hpp"
#include "prodeb/nn/init.hpp"
#include "prodeb/nn/serialize.hpp"
#include "prodeb/prodebnet/compensate.hpp"
#include "prodeb/prodebnet/discriminator.hpp"
#include "prodeb/prodebnet/gradient_exchange.hpp"
#include "prodeb/prodebnet/loss.hpp"
#include "prodeb/prodebnet/model_file.hpp"
#include "prodeb/prodebnet/network.hpp"
#include "prodeb/scene/blur_family.hpp"
#include "prodeb/scene/forward_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <iterator>
#include <memory>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

/// One simulated training scene: target T, observation R = F(T) + n, and F's maps.
struct TrainingSample {
    Image target, observed, sigma, atten;
    BlurModel blur{};  ///< the surface's blur family (PSF shape, scattering): F of the loss and of validation
};

/// Calls f(F) with the forward model of a sample: ForwardModel for the Gaussian blur without
/// scattering (as before blur families existed, bit for bit), else the family's SurfaceScene.
template <class Fn>
decltype(auto) with_forward_model(const TrainingSample& s, Fn&& f) {
    if (s.blur.is_gaussian()) return f(ForwardModel(s.sigma, s.atten));
    return f(surface_scene(s.sigma, s.atten, s.blur));
}

/// The discriminator's Adam defaults: lr 2e-4, β1 0.5 (the usual GAN settings).
inline nn::AdamOptions default_discriminator_adam() {
    nn::AdamOptions o;
    o.lr = 2e-4;
    o.beta1 = 0.5;
    return o;
}

struct TrainOptions {
    std::size_t batch = 8;
    LossOptions loss{};
    nn::AdamOptions adam{};
    std::uint64_t seed = 1;  // initialisation seed (D: seed + 1)
    double gan_weight = 0.0;  // w of the GAN term; 0: no discriminator
    nn::AdamOptions discriminator_adam = default_discriminator_adam();
};

/// The discriminator's width (a fixed, small patch critic).
inline constexpr std::size_t discriminator_width = 8;

struct StepResult {
    double loss = 0, projection_ssim = 0, grad_norm = 0;
    double adversarial = 0, discriminator = 0;  // GAN runs: mean bce(D(F(P̂)), 1) and D's loss
};

struct ValidationResult {
    double psnr = 0, ssim = 0;  // means of metric(F(P), T')
    double psnr_uncompensated = 0, ssim_uncompensated = 0;  // F(T') against T'
};

template <std::size_t C>
class Trainer {
public:
    using Net = ProDebNetTraining<C>;
    using Disc = Discriminator<discriminator_width>;
    explicit Trainer(TrainOptions o = {}) : opt_(std::move(o)), adam_(opt_.adam), disc_adam_(opt_.discriminator_adam) {
        if (opt_.batch == 0 || opt_.batch > 4096) throw std::invalid_argument("prodeb: batch size must be in [1, 4096]");
        if (!std::isfinite(opt_.gan_weight) || opt_.gan_weight < 0.0)
            throw std::invalid_argument("prodeb: the GAN weight must be finite and >= 0");
        nn::he_initialise(net_, opt_.seed);
        if (gan()) nn::he_initialise(disc_, opt_.seed + 1);
    }
    bool gan() const noexcept { return opt_.gan_weight > 0.0; }
    Disc& discriminator() { return disc_; }
    Net& network() { return net_; }
    std::uint64_t step() const { return adam_.steps(); }
    const TrainOptions& options() const { return opt_; }

    /// Loss, its gradient and the accumulated parameter gradient for one sample.
    LossValue<float> accumulate(const TrainingSample& s) { return accumulate(net_, main_lane_, s); }

    /// One optimisation step on samples [step·batch, (step+1)·batch) of `source`: the data-parallel
    /// step of a run of one process (the same code, the same bits).
    template <class Source>
    StepResult train_step(const Source& source) {
        SingleProcess one;
        return train_step(source, one);
    }

    /// One step of a data-parallel run (see the file comment): this process computes the samples
    /// of its share of the batch, `exchange` sums all processes' gradients in sample order, and
    /// every process takes the same Adam step. Collective: every process calls it at every step.
    template <class Source>
    StepResult train_step(const Source& source, GradientExchange& exchange) {
        const BatchShare share = exchange.share(opt_.batch);
        const std::uint64_t first = adam_.steps() * opt_.batch + share.begin;
        const auto disc_total = parameter_table(disc_);
        std::vector<double> local_stats(share.size() * sample_statistics);
        // Sample i's gradients, generator's then discriminator's, at slot i of local_gradients_.
        auto keep = [&](std::size_t i, const std::vector<nn::ParameterRef<float>>& table, const Lane& lane, const LossValue<float>& lv) {
            float* out = local_gradients_.data() + i * gradient_floats_;
            for (const auto& p : table) out = std::copy(p.grads.begin(), p.grads.end(), out);
            if (gan())
                for (const auto& p : lane.disc_parameters) out = std::copy(p.grads.begin(), p.grads.end(), out);
            const double stats[sample_statistics] = {lv.total, lv.projection_ssim, lane.adversarial, lane.discriminator};
            std::copy(stats, stats + sample_statistics, local_stats.begin() + std::ptrdiff_t(i * sample_statistics));
        };
        const auto generator = parameter_table(net_);  // its spans stay valid through prepare()
        std::vector<std::size_t> offsets(generator.size() + 1, 0);  // each tensor's start in a sample's slot; back(): D's
        for (std::size_t t = 0; t < generator.size(); ++t) offsets[t + 1] = offsets[t] + generator[t].grads.size();
        if (gradient_floats_ == 0) {
            gradient_floats_ = offsets.back();
            for (const auto& p : disc_total) gradient_floats_ += gan() ? p.grads.size() : 0;
        }
        local_gradients_.resize(share.size() * gradient_floats_);
        std::vector<float> sum(gradient_floats_);
        const std::span<const float> local(local_gradients_.data(), share.size() * gradient_floats_);
        const std::size_t lanes = std::min(num_threads(), share.size());
        try {
            if (lanes <= 1) {
                net_.prepare();  // taking its table marked the packed weights stale
                sync_discriminator(main_lane_, disc_total);
                if (share.size() == 0) exchange.begin_sum(local, gradient_floats_, sum);
                for (std::size_t i = 0; i < share.size(); ++i) {
                    net_.zero_grad();
                    const bool last = i + 1 == share.size();
                    // The last sample's backward hands each parameter's gradient to the exchange as
                    // soon as its layer has it: the sum overlaps the rest of the backward.
                    std::vector<bool> reported(generator.size(), false);
                    auto report = [&](std::size_t t) {
                        if (reported[t]) return;
                        reported[t] = true;
                        std::copy(generator[t].grads.begin(), generator[t].grads.end(),
                                  local_gradients_.begin() + std::ptrdiff_t(i * gradient_floats_ + offsets[t]));
                        exchange.gradient_final(offsets[t], generator[t].grads.size());
                    };
                    if (last) {
                        exchange.begin_sum(local, gradient_floats_, sum);
                        main_lane_.ctx.on_gradient_ready = [&](const float* g) {
                            for (std::size_t t = 0; t < generator.size(); ++t)
                                if (generator[t].grads.data() == g) report(t);
                        };
                    }
                    struct Unhook {
                        nn::Context<float>& ctx;
                        ~Unhook() { ctx.on_gradient_ready = nullptr; }
                    } unhook{main_lane_.ctx};
                    const auto lv = accumulate(net_, main_lane_, source.sample(first + i));
                    keep(i, generator, main_lane_, lv);
                    if (last) {
                        for (std::size_t t = 0; t < generator.size(); ++t) report(t);  // any the backward did not hand over
                        if (gradient_floats_ > offsets.back()) exchange.gradient_final(offsets.back(), gradient_floats_ - offsets.back());  // D's
                    }
                }
            } else {
                prepare_replicas(lanes, generator, disc_total);
                on_lanes(share.size(), lanes, [&](std::size_t i, std::size_t k) {
                    Replica& r = *replicas_[k];
                    r.net.zero_grad();
                    keep(i, r.parameters, r.lane, accumulate(r.net, r.lane, source.sample(first + i)));
                    return true;
                });
                exchange.begin_sum(local, gradient_floats_, sum);  // (the exchange is called from this thread only)
                exchange.gradient_final(0, gradient_floats_);
            }
        } catch (...) {
            net_.prepare();
            throw;
        }
        exchange.finish_sum();
        const float* in = sum.data();
        auto take = [&](const std::vector<nn::ParameterRef<float>>& table) {
            for (const auto& p : table) {
                std::copy(in, in + p.grads.size(), p.grads.begin());
                in += p.grads.size();
            }
        };
        take(generator);
        if (gan()) take(disc_total);
        std::vector<double> all(opt_.batch * sample_statistics);
        exchange.gather_statistics(local_stats, all);
        StepResult res;
        for (std::size_t i = 0; i < opt_.batch; ++i) {  // the same sums as the one-process step's
            const double* st = all.data() + i * sample_statistics;
            res.loss += st[0] / double(opt_.batch);
            res.projection_ssim += st[1] / double(opt_.batch);
            res.adversarial += st[2] / double(opt_.batch);
            res.discriminator += st[3] / double(opt_.batch);
        }
        res.grad_norm = adam_.step(net_, 1.0 / double(opt_.batch));
        if (gan()) disc_adam_.step(disc_, 1.0 / double(opt_.batch));
        return res;
    }

    /// Mean PSNR/SSIM of F(P) against T' over validation samples (deployment path: P from
    /// T and R only). Samples run in parallel, one Context per lane; the means are summed in
    /// sample order, so they do not depend on the thread count. `samples` is a random-access
    /// range of TrainingSample.
    template <class Samples>
    ValidationResult validate(const Samples& samples) {
        ValidationResult v;
        const std::size_t n = std::size(samples);
        if (n == 0) return v;
        const std::size_t lanes = std::max<std::size_t>(1, std::min(num_threads(), n));
        while (validation_contexts_.size() < lanes) validation_contexts_.push_back(std::make_unique<nn::Context<float>>());
        std::vector<ValidationResult> per(n);
        on_lanes(n, lanes, [&](std::size_t i, std::size_t k) {
            const TrainingSample& s = samples[i];
            const Image scaled = scaled_target(s.target, opt_.loss.target_scale);
            const Image p = compensate(net_, s.target, s.observed, *validation_contexts_[k]);
            with_forward_model(s, [&](const auto& F) {
                const Image fp = F.apply(p), f0 = F.apply(scaled);
                per[i] = {psnr(fp, scaled), ssim(fp, scaled), psnr(f0, scaled), ssim(f0, scaled)};
            });
            return true;
        });
        for (const ValidationResult& r : per) {
            v.psnr += r.psnr;
            v.ssim += r.ssim;
            v.psnr_uncompensated += r.psnr_uncompensated;
            v.ssim_uncompensated += r.ssim_uncompensated;
        }
        const double d = double(n);
        v.psnr /= d; v.ssim /= d; v.psnr_uncompensated /= d; v.ssim_uncompensated /= d;
        return v;
    }

    // ---- checkpoints: "PRODEBCK", u32 version (2), u32 width, u64 batch, parameters (incl. T̂,
    // in the network's visiting order),
    // optimiser state, u64 FNV-1a checksum of everything before it. Written atomically.
    std::vector<unsigned char> checkpoint_bytes() {
        std::ostringstream os(std::ios::binary);
        os.write("PRODEBCK", 8);
        const std::uint32_t version = gan() ? checkpoint_version_gan : checkpoint_version, width = static_cast<std::uint32_t>(C);
        const std::uint64_t batch = opt_.batch;
        os.write(reinterpret_cast<const char*>(&version), 4);
        os.write(reinterpret_cast<const char*>(&width), 4);
        os.write(reinterpret_cast<const char*>(&batch), 8);
        nn::save_parameters(net_, os);
        adam_.save(os);
        if (gan()) {
            nn::save_parameters(disc_, os);
            disc_adam_.save(os);
        }
        const std::string s = os.str();
        std::vector<unsigned char> b(s.begin(), s.end());
        const std::uint64_t sum = fnv1a64(b);
        const auto* p = reinterpret_cast<const unsigned char*>(&sum);
        b.insert(b.end(), p, p + 8);
        return b;
    }
    void save_checkpoint(const std::string& path) { io_detail::write_file_atomic(path, checkpoint_bytes()); }
    void load_checkpoint(std::span<const unsigned char> b, const std::string& source) {
        auto fail = [&](const std::string& what) { throw std::runtime_error("prodeb: checkpoint " + source + ": " + what); };
        if (b.size() < 32 || std::memcmp(b.data(), "PRODEBCK", 8) != 0) fail("not a prodeb checkpoint (bad magic or too short)");
        std::uint64_t sum = 0;
        std::memcpy(&sum, b.data() + b.size() - 8, 8);
        if (sum != fnv1a64(b.subspan(0, b.size() - 8))) fail("checksum mismatch (the file is corrupt or truncated)");
        std::uint32_t version = 0, width = 0;
        std::uint64_t batch = 0;
        std::memcpy(&version, b.data() + 8, 4);
        std::memcpy(&width, b.data() + 12, 4);
        std::memcpy(&batch, b.data() + 16, 8);
        if (version == 1)
            fail("was written by an earlier prodeb (checkpoint version 1, parameters in another order) and cannot be resumed; "
                 "start a new run");
        if (version != checkpoint_version && version != checkpoint_version_gan) fail("unsupported version " + std::to_string(version));
        if ((version == checkpoint_version_gan) != gan())
            fail(gan() ? "has no discriminator (a run without the GAN term cannot be resumed with one)"
                       : "holds a discriminator (a GAN run: resume it with the same GAN weight)");
        if (width != C) fail("has width " + std::to_string(width) + ", expected " + std::to_string(C));
        if (batch != opt_.batch) fail("was written with batch " + std::to_string(batch) + ", this run uses " + std::to_string(opt_.batch));
        std::istringstream is(std::string(reinterpret_cast<const char*>(b.data()) + 24, b.size() - 32), std::ios::binary);
        nn::load_parameters(net_, is);
        adam_.load(is);
        if (gan()) {
            nn::load_parameters(disc_, is);
            disc_adam_.load(is);
            disc_.prepare();
        }
        net_.prepare();
    }
    /// A checkpoint file's bytes, for load_checkpoint (which checks them): read whole, but refused
    /// unread when larger than a checkpoint of this trainer can be — 16 bytes per value (the value
    /// and Adam's two moments take 12) plus room for the records' headers.
    std::vector<unsigned char> read_checkpoint_file(const std::string& path) {
        std::uint64_t values = 0;
        for (const auto& p : parameter_table(net_)) values += p.values.size();
        if (gan())
            for (const auto& p : parameter_table(disc_)) values += p.values.size();
        net_.prepare();  // taking the tables marked the packed weights stale
        if (gan()) disc_.prepare();
        return io_detail::read_file_bytes(path, 16 * values + (std::uint64_t(1) << 20), "a checkpoint of this network");
    }
    void load_checkpoint_file(const std::string& path) { load_checkpoint(read_checkpoint_file(path), path); }

    /// Fine-tuning: starts from a model file's weights (checked, test vector included: load_model);
    /// the training-only T̂ head keeps its He initialisation. Only before the first step
    /// (std::logic_error after); std::runtime_error for a bad model or one of another width.
    void initialise_from(std::span<const unsigned char> model_bytes, const std::string& source, const ModelLimits& limits = {}) {
        if (adam_.steps() != 0) throw std::logic_error("prodeb: Trainer::initialise_from: training has already started");
        load_model(net_, model_bytes, source, limits);
        net_.prepare();
    }

    static constexpr std::uint32_t checkpoint_version = 2;
    static constexpr std::uint32_t checkpoint_version_gan = 3;

private:
    /// What one sample's forward and backward need besides the network.
    struct Lane {
        typename Net::Cache cache;
        nn::Context<float> ctx;
        Tensor<2> y, dy;  // [P̂ | T̂] and its gradient
        // GAN runs: a copy of D with the step's weights, holding one sample's D gradient.
        Disc disc;
        std::vector<nn::ParameterRef<float>> disc_parameters;
        nn::Context<float> disc_ctx;
        double adversarial = 0, discriminator = 0;  // the last sample's losses
    };

    void sync_discriminator(Lane& lane, const std::vector<nn::ParameterRef<float>>& total) {
        if (!gan()) return;
        lane.disc_parameters = parameter_table(lane.disc);
        for (std::size_t p = 0; p < total.size(); ++p)
            std::copy(total[p].values.begin(), total[p].values.end(), lane.disc_parameters[p].values.begin());
        lane.disc.prepare();
    }
    /// A lane of the sample-parallel step: a replica of the network (current weights, its own
    /// gradient) and the replica's parameter table.
    struct Replica {
        Net net;
        Lane lane;
        std::vector<nn::ParameterRef<float>> parameters;
    };

    template <class AnyNet>
    static std::vector<nn::ParameterRef<float>> parameter_table(AnyNet& net) {
        std::vector<nn::ParameterRef<float>> t;
        net.for_each_parameter([&](nn::ParameterRef<float> p) { t.push_back(std::move(p)); });
        return t;
    }

    LossValue<float> accumulate(Net& net, Lane& lane, const TrainingSample& s) {
        const Extent e = s.target.extent();
        if (e.h % Net::input_multiple != 0 || e.w % Net::input_multiple != 0)
            throw std::invalid_argument("prodeb: training crops must be multiples of " + std::to_string(Net::input_multiple) + ", got " +
                                        to_string(e));
        const Tensor<2> x = network_input(s.target, s.observed);
        if (!(lane.y.extent() == e)) {
            lane.y.resize(e);
            lane.dy.resize(e);
        }
        net.forward_train(x.cview(), lane.y.view(), lane.cache, lane.ctx);
        auto lv = with_forward_model(s, [&](const auto& F) {
            const Image p_hat = from_tensor(lane.y.cview(), 0);
            auto v = loss_and_gradient(F, p_hat, from_tensor(lane.y.cview(), 1), s.target, opt_.loss);
            if (gan()) {
                lane.disc.zero_grad();
                Image fp;  // F(P̂), once for the generator's adversarial term and the discriminator's pass
                F.apply(p_hat, fp);
                const AdversarialValue<float> a = adversarial_gradient_of_projection(lane.disc, F, fp, lane.disc_ctx);  // D held fixed
                const float w = static_cast<float>(opt_.gan_weight);
                for (std::size_t i = 0; i < v.d_p_hat.size(); ++i) v.d_p_hat[i] += w * a.d_input[i];
                v.total += opt_.gan_weight * a.loss;
                lane.adversarial = a.loss;
                const Image scaled = scaled_target(s.target, opt_.loss.target_scale);
                lane.discriminator = discriminator_pass(lane.disc, scaled, 1.0, false, lane.disc_ctx).loss +
                                     discriminator_pass(lane.disc, fp, 0.0, false, lane.disc_ctx).loss;
            }
            return v;
        });
        if (!std::isfinite(lv.total)) throw std::domain_error("prodeb: training loss is not finite");
        lane.dy.fill(0);
        for (std::size_t r = 0; r < e.h; ++r) {
            std::memcpy(lane.dy.view().row(0, static_cast<std::ptrdiff_t>(r)), lv.d_p_hat.row(r), e.w * sizeof(float));
            if (!lv.d_t_hat.empty())
                std::memcpy(lane.dy.view().row(1, static_cast<std::ptrdiff_t>(r)), lv.d_t_hat.row(r), e.w * sizeof(float));
        }
        net.backward(x.cview(), lane.y.cview(), lane.dy.view(), TensorView<2, float>{}, lane.cache, lane.ctx, nn::GradMode::overwrite);
        return lv;
    }

    /// `lanes` replicas holding the current weights (the generator's in `total`, D's in `disc_total`).
    void prepare_replicas(std::size_t lanes, const std::vector<nn::ParameterRef<float>>& total,
                          const std::vector<nn::ParameterRef<float>>& disc_total) {
        while (replicas_.size() < lanes) replicas_.push_back(std::make_unique<Replica>());
        for (std::size_t k = 0; k < lanes; ++k) {
            Replica& r = *replicas_[k];
            r.parameters = parameter_table(r.net);
            for (std::size_t p = 0; p < total.size(); ++p)
                std::copy(total[p].values.begin(), total[p].values.end(), r.parameters[p].values.begin());
            r.net.prepare();  // the table's spans stay valid; prepare() only repacks
            sync_discriminator(r.lane, disc_total);
        }
    }

    /// Runs f(i, i mod lanes) for i in [0, n) on `lanes` threads. A pool part may be handed
    /// several lanes (a busy pool runs them all on one thread): it visits their items in
    /// increasing order, so an item that waits for a lower one never blocks the thread that
    /// holds it. f returns false to stop its part.
    template <class F>
    static void on_lanes(std::size_t n, std::size_t lanes, F&& f) {
        parallel_for(lanes, [&](std::size_t lane_begin, std::size_t lane_end) {
            for (std::size_t i = 0; i < n; ++i) {
                const std::size_t k = i % lanes;
                if (k >= lane_begin && k < lane_end && !f(i, k)) return;
            }
        });
    }

    TrainOptions opt_;
    Net net_;
    nn::Adam adam_;
    Disc disc_;
    nn::Adam disc_adam_;
    Lane main_lane_;
    std::vector<std::unique_ptr<Replica>> replicas_;
    std::size_t gradient_floats_ = 0;   // data-parallel steps: floats of one sample's gradients (D's included)
    std::vector<float> local_gradients_;  // data-parallel steps: this process's samples' gradients
    std::vector<std::unique_ptr<nn::Context<float>>> validation_contexts_;
};

}  // namespace prodebnet
PRODEB_END_NAMESPACE
