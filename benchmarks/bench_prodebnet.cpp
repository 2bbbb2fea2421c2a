// SPDX-License-Identifier: MIT
// ProDebNet inference latency (256x256, 512x512, 608x864 — a projector frame) for each
// width on 1 and 2 threads, and training throughput (images/s) at batch 8.
//
//   build/benchmarks/bench_prodebnet [--quick] [--algorithm automatic|direct|winograd|winograd2d] [--precision fp32|int8]
//                                    [--calibrated] [--band-rows N]
// --band-rows runs the inference in bands of N rows (nn/bands.hpp; 0: the whole image), and times the
// whole image on 2 threads in the same turns (last column); "maps MB" is what a fresh context
// allocates for one call.
// --precision sets the inference contexts' arithmetic (nn/precision.hpp; training is fp32); with
// --calibrated, int8 runs with static scales (nn/int8_calibration.hpp) recorded on one fp32 pass of
// the timed input, as a calibrated model file does, instead of measuring them per call. --algorithm forces the 3×3 convolution algorithm (nn::set_conv3x3_algorithm; default: the
// per-layer rule), so that two runs compare the paths on one machine. The 1- and 2-thread
// runs alternate (bench::median_seconds_interleaved), so their ratio survives a changing load.
// Training runs the samples of a batch in parallel (prodebnet/trainer.hpp).
#include "bench_common.hpp"

#include <prodeb/nn/int8_calibration.hpp>
#include <prodeb/prodebnet/compensate.hpp>
#include <prodeb/prodebnet/trainer.hpp>

#include <array>
#include <cstdio>
#include <cstring>
#include <utility>

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {
template <std::size_t C>
void latency(bool quick, nn::Precision precision, bool calibrated, std::size_t band_rows) {
    ProDebNet<C> net;
    nn::he_initialise(net, 1);
    net.prepare();  // weights packed once, as Model::load does
    const Extent sizes[] = {{256, 256}, {512, 512}, {608, 864}};
    for (Extent e : sizes) {
        if (quick && e.h > 256) continue;
        Tensor<2> x(e);  // [R | T]
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) {
                x(0, r, q) = 0.4f;  // R, the observation
                x(1, r, q) = 0.5f;  // T, the target
            }
        Tensor<1> p(e);
        nn::Int8Plan plan;
        if (calibrated) {
            nn::Int8Recorder recorder;
            nn::Context<float> record;
            record.int8_recorder = &recorder;
            net.forward(x.cview(), p.view(), record);
            plan = nn::Int8Plan(net, recorder.table(net));
            net.prepare();
        }
        const nn::Int8Plan* plan_or_none = calibrated ? &plan : nullptr;
        nn::Context<float> ctx;  // one per thread, reused: no allocation after the first call
        ctx.precision = precision;
        ctx.int8_plan = plan_or_none;
        ctx.band_rows = band_rows;
        const ProDebNet<C>& cnet = net;
        const auto on = [&](std::size_t threads) {
            return [&, threads] {
                set_num_threads(threads);
                cnet.forward(x.cview(), p.view(), ctx);
            };
        };
        // With bands, the whole image on 2 threads in the same turns: the two compare in one run.
        nn::Context<float> whole_ctx;
        whole_ctx.precision = precision;
        whole_ctx.int8_plan = plan_or_none;
        const auto whole = [&] {
            set_num_threads(2);
            cnet.forward(x.cview(), p.view(), whole_ctx);
        };
        const int reps = quick ? 3 : 5;
        const auto s = band_rows ? bench::median_seconds_interleaved(reps, true, on(1), on(2), whole)
                                 : [&] {
                                       const auto t = bench::median_seconds_interleaved(reps, true, on(1), on(2));
                                       return std::array<double, 3>{t[0], t[1], 0.0};
                                   }();
        const double ms[3] = {1e3 * s[0], 1e3 * s[1], 1e3 * s[2]};
        const double gflop = (C / 32.0) * (C / 32.0) * 38.0 * double(e.h * e.w) / (256.0 * 256.0);
        // The maps' memory: what a fresh context allocates for one call.
        memory::reset_peak();
        const std::size_t before = memory::current_bytes();
        {
            nn::Context<float> fresh;
            fresh.precision = precision;
            fresh.int8_plan = plan_or_none;
            fresh.band_rows = band_rows;
            cnet.forward(x.cview(), p.view(), fresh);
        }
        const double maps_mb = double(memory::peak_bytes() - before) / 1e6;
        char whole_ms[32] = "-";
        if (band_rows) std::snprintf(whole_ms, sizeof whole_ms, "%.1f", ms[2]);
        std::printf("| %zu | %zux%zu | %.1f | %.1f | %.2f | %.0f | %.1f | %s |\n", C, e.h, e.w, ms[0], ms[1], ms[0] / ms[1],
                    gflop / (ms[1] * 1e-3), maps_mb, whole_ms);
    }
}

struct ConstantSource {
    std::size_t n;
    TrainingSample sample(std::uint64_t i) const {
        TrainingSample s{Image(n, n), Image(), Image(n, n, 1.5f), Image(n, n, 0.8f), {}};
        for (std::size_t k = 0; k < s.target.size(); ++k) s.target[k] = float((k * 13 + i) % 97) / 97.0f;
        s.observed = ForwardModel(s.sigma, s.atten).apply(s.target);
        return s;
    }
};

template <std::size_t C>
void throughput(std::size_t crop, bool quick) {
    TrainOptions o;
    o.batch = 8;
    Trainer<C> tr(o);
    ConstantSource src{crop};
    const auto on = [&](std::size_t threads) {
        return [&, threads] {
            set_num_threads(threads);
            tr.train_step(src);
        };
    };
    const auto s = bench::median_seconds_interleaved(quick ? 3 : 5, true, on(1), on(2));
    const double ips[2] = {8.0 / s[0], 8.0 / s[1]};
    std::printf("| %zu | %zux%zu | 8 | %.2f | %.2f |\n", C, crop, crop, ips[0], ips[1]);
}
}  // namespace

int main(int argc, char** argv) {
    bool quick = false;
    const char* algorithm = "automatic";
    nn::Precision precision = nn::Precision::fp32;
    std::size_t band_rows = 0;
    bool calibrated = false;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--quick") == 0) quick = true;
        else if (std::strcmp(argv[i], "--calibrated") == 0) calibrated = true;
        else if (std::strcmp(argv[i], "--band-rows") == 0 && i + 1 < argc) band_rows = std::strtoul(argv[++i], nullptr, 10);
        else if (std::strcmp(argv[i], "--precision") == 0 && i + 1 < argc) {
            try {
                precision = nn::resolve(nn::parse_precision(argv[++i]));
            } catch (const std::exception& e) {
                std::fprintf(stderr, "bench_prodebnet: %s\n", e.what());
                return 2;
            }
        }
        else if (std::strcmp(argv[i], "--algorithm") == 0 && i + 1 < argc) algorithm = argv[++i];
        else {
            std::fprintf(stderr,
                         "usage: bench_prodebnet [--quick] [--algorithm automatic|direct|winograd|winograd2d] [--precision fp32|int8|auto] "
                         "[--calibrated] [--band-rows N]\n");
            return 2;
        }
    }
    const std::pair<const char*, nn::Conv3x3Algorithm> algorithms[] = {
        {"automatic", nn::Conv3x3Algorithm::automatic}, {"direct", nn::Conv3x3Algorithm::direct}, {"winograd", nn::Conv3x3Algorithm::winograd}, {"winograd2d", nn::Conv3x3Algorithm::winograd_2d}};
    bool known = false;
    for (const auto& [name, a] : algorithms)
        if (std::strcmp(name, algorithm) == 0) {
            nn::set_conv3x3_algorithm(a);
            known = true;
        }
    calibrated = calibrated && precision == nn::Precision::int8;  // static scales are int8's only
    if (!known) {
        std::fprintf(stderr, "bench_prodebnet: unknown --algorithm '%s' (automatic, direct, winograd or winograd2d)\n", algorithm);
        return 2;
    }
    std::printf("ProDebNet benchmark (%s kernels, conv3x3 algorithm: %s, inference precision: %s%s, band rows: %zu)\n\n", isa_name,
                algorithm, nn::to_string(precision), calibrated ? " (calibrated)" : "", band_rows);
    std::printf("| width C | size | 1 thread ms | 2 threads ms | speed-up | 2-thread GFLOP/s (nominal) | maps MB | whole image 2 threads ms |\n"
                "|---:|---|---:|---:|---:|---:|---:|---:|\n");
    latency<8>(quick, precision, calibrated, band_rows);
    latency<16>(quick, precision, calibrated, band_rows);
    latency<32>(quick, precision, calibrated, band_rows);
    if (!quick) latency<64>(quick, precision, calibrated, band_rows);
    std::printf("\n| width C | crop | batch | train images/s 1 thread | train images/s 2 threads |\n|---:|---|---:|---:|---:|\n");
    throughput<8>(128, quick);
    throughput<16>(128, quick);
    if (!quick) {
        throughput<32>(128, quick);
        throughput<16>(256, quick);
        throughput<32>(256, quick);
    }
    return 0;
}
