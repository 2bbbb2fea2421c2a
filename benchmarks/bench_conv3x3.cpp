// SPDX-License-Identifier: MIT
// conv3x3 forward and backward GFLOP/s on every conv layer shape of ProDebNet (C = 32,
// 256x256 input), on 1 and 2 threads, as a percentage of the machine's measured FMA peak.
//
//   build/benchmarks/bench_conv3x3 [--quick]
#include "bench_common.hpp"

#include <cstdio>
#include <cstring>
#include <random>
#include <string>

using namespace prodeb;
using namespace prodeb::nn;

namespace {
struct Row {
    std::string shape;
    double fwd[2], bwd[2];
};

template <std::size_t I, std::size_t O>
Row measure(std::size_t hw, const char* used_by, int reps) {
    Conv3x3<I, O, act::ReLU> conv;
    he_initialise(conv, 1);
    Tensor<I> x(hw, hw);
    std::mt19937 g(1);
    std::uniform_real_distribution<float> u(0, 1);
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t r = 0; r < hw; ++r)
            for (std::size_t q = 0; q < hw; ++q) x(c, r, q) = u(g);
    Tensor<O> y(hw, hw), dy(hw, hw);
    Tensor<I> dx(hw, hw);
    dy.fill(0.01f);
    NoCache cache;
    Context<float> ctx;  // the prepared (packed) weights need nothing from it
    const auto& cconv = conv;
    const double flops = 2.0 * double(I) * O * 9 * double(hw) * hw;
    Row row;
    char name[96];
    std::snprintf(name, sizeof name, "%4zu -> %-4zu @ %zux%zu  (%s)", I, O, hw, hw, used_by);
    row.shape = name;
    const std::size_t threads[2] = {1, 2};
    for (int t = 0; t < 2; ++t) {
        set_num_threads(threads[t]);
        cconv.forward(x.cview(), y.view(), ctx);
        row.fwd[t] = flops / bench::median_seconds([&] { cconv.forward(x.cview(), y.view(), ctx); }, reps) / 1e9;
        // Backward = weight gradient + input gradient: twice the forward's FLOPs. dy is scratch:
        // backward turns it into dz = dy ⊙ relu'(y) in place, which maps dz to itself, so
        // every timed call does the same work without a copy.
        row.bwd[t] = 2 * flops /
                     bench::median_seconds(
                         [&] { conv.backward(x.cview(), y.cview(), dy.view(), dx.view(), cache, ctx, GradMode::overwrite); }, reps) /
                     1e9;
    }
    return row;
}
}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    const int reps = quick ? 3 : 7;
    const double peak1 = bench::fma_peak_gflops(1), peak2 = bench::fma_peak_gflops(2);
    std::printf("prodeb conv3x3 benchmark (%s kernels, %zu-lane float vectors)\n", isa_name, simd::width<float>);
    std::printf("measured FMA peak: %.1f GFLOP/s on 1 thread, %.1f GFLOP/s on 2 threads\n\n", peak1, peak2);
    std::vector<Row> rows;
    rows.push_back(measure<1, 32>(256, "s1", reps));
    rows.push_back(measure<2, 32>(256, "m1", reps));
    rows.push_back(measure<32, 32>(256, "s2 s12", reps));
    rows.push_back(measure<64, 32>(256, "s11 m2 m12", reps));
    rows.push_back(measure<128, 32>(256, "m11", reps));
    rows.push_back(measure<32, 1>(256, "T-hat", reps));
    rows.push_back(measure<64, 1>(256, "P-hat", reps));
    rows.push_back(measure<32, 64>(128, "s3", reps));
    rows.push_back(measure<64, 64>(128, "s4 s9 m3", reps));
    rows.push_back(measure<128, 64>(128, "s8 m4 m9", reps));
    rows.push_back(measure<256, 64>(128, "m8", reps));
    rows.push_back(measure<64, 128>(64, "s5", reps));
    rows.push_back(measure<128, 128>(64, "s6 m5", reps));
    rows.push_back(measure<256, 128>(64, "m6", reps));
    std::printf("| layer shape (in -> out @ size) | fwd 1T GFLOP/s | %% of 1T peak | fwd 2T GFLOP/s | %% of 2T peak | bwd 1T GFLOP/s | bwd 2T GFLOP/s | bwd %% of 2T peak |\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (const auto& r : rows)
        std::printf("| %s | %.1f | %.0f%% | %.1f | %.0f%% | %.1f | %.1f | %.0f%% |\n", r.shape.c_str(), r.fwd[0], 100 * r.fwd[0] / peak1,
                    r.fwd[1], 100 * r.fwd[1] / peak2, r.bwd[0], r.bwd[1], 100 * r.bwd[1] / peak2);
    return 0;
}
