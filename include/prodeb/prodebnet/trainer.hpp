// prodeb — training ProDebNet (docs/design.md §6): batches of simulated scenes, the loss through F,
// Adam, validation, and checkpoints that resume bit-identically.
//
// Samples come from any source with `TrainingSample sample(std::uint64_t index) const` that
// is a pure function of the index (the scene sampler is). Step s uses samples
// s·batch … s·batch + batch − 1, so a resumed run sees exactly the samples an uninterrupted
// run would, and with the same thread count yields bit-identical weights.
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
#include "prodeb/prodebnet/loss.hpp"
#include "prodeb/prodebnet/model_file.hpp"
#include "prodeb/prodebnet/network.hpp"
#include "prodeb/scene/forward_model.hpp"

#include <cmath>
#include <cstdint>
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
};

struct TrainOptions {
    std::size_t batch = 8;
    LossOptions loss{};
    nn::AdamOptions adam{};
    std::uint64_t seed = 1;  // initialisation seed
};

struct StepResult {
    double loss = 0, projection_ssim = 0, grad_norm = 0;
};

struct ValidationResult {
    double psnr = 0, ssim = 0;  // means of metric(F(P), T')
    double psnr_uncompensated = 0, ssim_uncompensated = 0;  // F(T') against T'
};

template <std::size_t C>
class Trainer {
public:
    using Net = ProDebNetTraining<C>;
    explicit Trainer(TrainOptions o = {}) : opt_(std::move(o)), adam_(opt_.adam) {
        if (opt_.batch == 0 || opt_.batch > 4096) throw std::invalid_argument("prodeb: batch size must be in [1, 4096]");
        nn::he_initialise(net_, opt_.seed);
    }
    Net& network() { return net_; }
    std::uint64_t step() const { return adam_.steps(); }
    const TrainOptions& options() const { return opt_; }

    /// Loss, its gradient and the accumulated parameter gradient for one sample.
    LossValue<float> accumulate(const TrainingSample& s) {
        const Extent e = s.target.extent();
        if (e.h % Net::input_multiple != 0 || e.w % Net::input_multiple != 0)
            throw std::invalid_argument("prodeb: training crops must be multiples of " + std::to_string(Net::input_multiple) + ", got " +
                                        to_string(e));
        ForwardModel F(s.sigma, s.atten);
        const Tensor<2> x = network_input(s.target, s.observed);
        if (!(y_.extent() == e)) {
            y_.resize(e);
            dy_.resize(e);
        }
        net_.forward_train(x.cview(), y_.view(), cache_, ctx_);
        auto lv = loss_and_gradient(F, from_tensor(y_.cview(), 0), from_tensor(y_.cview(), 1), s.target, opt_.loss);
        if (!std::isfinite(lv.total)) throw std::domain_error("prodeb: training loss is not finite");
        dy_.fill(0);
        for (std::size_t r = 0; r < e.h; ++r) {
            std::memcpy(dy_.view().row(0, static_cast<std::ptrdiff_t>(r)), lv.d_p_hat.row(r), e.w * sizeof(float));
            if (!lv.d_t_hat.empty()) std::memcpy(dy_.view().row(1, static_cast<std::ptrdiff_t>(r)), lv.d_t_hat.row(r), e.w * sizeof(float));
        }
        net_.backward(x.cview(), y_.cview(), dy_.view(), TensorView<2, float>{}, cache_, ctx_, nn::GradMode::overwrite);
        return lv;
    }

    /// One optimisation step on samples [step·batch, (step+1)·batch) of `source`.
    template <class Source>
    StepResult train_step(const Source& source) {
        net_.zero_grad();
        StepResult res;
        const std::uint64_t first = adam_.steps() * opt_.batch;
        for (std::size_t i = 0; i < opt_.batch; ++i) {
            const TrainingSample s = source.sample(first + i);
            const auto lv = accumulate(s);
            res.loss += lv.total / double(opt_.batch);
            res.projection_ssim += lv.projection_ssim / double(opt_.batch);
        }
        res.grad_norm = adam_.step(net_, 1.0 / double(opt_.batch));  // Adam::step prepares the network
        return res;
    }

    /// Mean PSNR/SSIM of F(P) against T' over validation samples (deployment path: P from
    /// T and R only).
    template <class Samples>
    ValidationResult validate(const Samples& samples) {
        ValidationResult v;
        if (samples.empty()) return v;
        for (const TrainingSample& s : samples) {
            ForwardModel F(s.sigma, s.atten);
            Image scaled(s.target.extent());
            for (std::size_t i = 0; i < scaled.size(); ++i) scaled[i] = static_cast<float>(opt_.loss.target_scale * s.target[i]);
            const Image p = compensate(net_, s.target, s.observed, ctx_);
            const Image fp = F.apply(p), f0 = F.apply(scaled);
            v.psnr += psnr(fp, scaled);
            v.ssim += ssim(fp, scaled);
            v.psnr_uncompensated += psnr(f0, scaled);
            v.ssim_uncompensated += ssim(f0, scaled);
        }
        const double n = double(samples.size());
        v.psnr /= n; v.ssim /= n; v.psnr_uncompensated /= n; v.ssim_uncompensated /= n;
        return v;
    }

    // ---- checkpoints: "PRODEBCK", u32 version (2), u32 width, u64 batch, parameters (incl. T̂,
    // in the network's visiting order),
    // optimiser state, u64 FNV-1a checksum of everything before it. Written atomically.
    std::vector<unsigned char> checkpoint_bytes() {
        std::ostringstream os(std::ios::binary);
        os.write("PRODEBCK", 8);
        const std::uint32_t version = checkpoint_version, width = static_cast<std::uint32_t>(C);
        const std::uint64_t batch = opt_.batch;
        os.write(reinterpret_cast<const char*>(&version), 4);
        os.write(reinterpret_cast<const char*>(&width), 4);
        os.write(reinterpret_cast<const char*>(&batch), 8);
        nn::save_parameters(net_, os);
        adam_.save(os);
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
        if (version != checkpoint_version) fail("unsupported version " + std::to_string(version));
        if (width != C) fail("has width " + std::to_string(width) + ", expected " + std::to_string(C));
        if (batch != opt_.batch) fail("was written with batch " + std::to_string(batch) + ", this run uses " + std::to_string(opt_.batch));
        std::istringstream is(std::string(reinterpret_cast<const char*>(b.data()) + 24, b.size() - 32), std::ios::binary);
        nn::load_parameters(net_, is);
        adam_.load(is);
        net_.prepare();
    }
    void load_checkpoint_file(const std::string& path) {
        const auto b = io_detail::read_file_bytes(path, std::uint64_t(1) << 33);
        load_checkpoint(b, path);
    }

    static constexpr std::uint32_t checkpoint_version = 2;

private:
    TrainOptions opt_;
    Net net_;
    nn::Adam adam_;
    typename Net::Cache cache_;
    nn::Context<float> ctx_;
    Tensor<2> y_, dy_;  // [P̂ | T̂] and its gradient
};

}  // namespace prodebnet
PRODEB_END_NAMESPACE
