// SPDX-License-Identifier: MIT
// Peak memory of an inference forward against a training forward: for a ProDebNet-sized
// U-Net (the sub-generator S of docs/design.md §2 at width C, as an nn::Sequential) and for
// ProDebNet itself (deployment network [R | T] -> P̂ and training network [R | T] -> [P̂ | T̂]),
// 256x256 by default. Every feature map a pass needs comes from its nn::Context.
//
//   build/benchmarks/bench_nn_memory [size]
#include "bench_common.hpp"

#include <prodeb/prodebnet/network.hpp>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <utility>

using namespace prodeb;
using namespace prodeb::nn;

namespace {
template <std::size_t C>
using SubGenerator = Sequential<                                        //
    Conv3x3<1, C, act::ReLU>, Conv3x3<C, C, act::ReLU>,                 // s1 s2
    Concat<Sequential<MaxPool2, Conv3x3<C, 2 * C, act::ReLU>, Conv3x3<2 * C, 2 * C, act::ReLU>,  // s3 s4
                      Concat<Sequential<MaxPool2, Conv3x3<2 * C, 4 * C, act::ReLU>, Conv3x3<4 * C, 4 * C, act::ReLU>,  // s5 s6
                                        UpConv2<4 * C, 2 * C, act::ReLU>>,                                            // s7
                             Identity>,
                      Conv3x3<4 * C, 2 * C, act::ReLU>, Conv3x3<2 * C, 2 * C, act::ReLU>,  // s8 s9
                      UpConv2<2 * C, C, act::ReLU>>,                                       // s10
           Identity>,
    Conv3x3<2 * C, C, act::ReLU>, Conv3x3<C, C, act::ReLU>, Conv3x3<C, 1, act::Sigmoid>>;  // s11 s12 T-hat

constexpr double mib = 1024.0 * 1024.0;

/// Inference with a fresh Context: extra bytes at the peak of the call, and what the
/// Context holds afterwards (what a thread that keeps its Context keeps between calls).
struct InferenceMemory {
    std::size_t peak = 0, held = 0;
};
template <class Net>
InferenceMemory measure_inference(const Net& net, ConstView<Net::in_channels, float> x, TensorView<Net::out_channels, float> y) {
    InferenceMemory m;
    const std::size_t base = memory::current_bytes();
    memory::reset_peak();
    {
        Context<float> ctx;
        net.forward(x, y, ctx);
        m.held = ctx.held_elements() * sizeof(float);
        m.peak = memory::peak_bytes() - base;
    }
    return m;
}

/// A training forward with a fresh Cache and Context: extra bytes at the peak, bytes the
/// Cache keeps for backward, and what the Context holds afterwards.
struct TrainingMemory {
    std::size_t peak = 0, kept = 0, held = 0;
};
template <class Net>
TrainingMemory measure_training(Net& net, ConstView<Net::in_channels, float> x, TensorView<Net::out_channels, float> y) {
    TrainingMemory m;
    const std::size_t base = memory::current_bytes();
    memory::reset_peak();
    {
        auto cache = std::make_unique<typename Net::Cache>();
        Context<float> ctx;
        net.forward_train(x, y, *cache, ctx);
        m.peak = memory::peak_bytes() - base;
        m.held = ctx.held_elements() * sizeof(float);
        m.kept = memory::current_bytes() - base - m.held;  // the Cache's tensors
    }
    return m;
}

template <std::size_t C>
void report_sequential(std::size_t n) {
    using Net = SubGenerator<C>;
    static_assert(Net::out_extent(Extent{256, 256}) == Extent{256, 256});
    auto net = std::make_unique<Net>();
    he_initialise(*net, 1);
    Tensor<1> x(n, n), y(n, n);
    x.fill(0.5f);
    const InferenceMemory inf = measure_inference(std::as_const(*net), x.cview(), y.view());
    const TrainingMemory tr = measure_training(*net, x.cview(), y.view());
    Context<float> ctx;
    auto cache = std::make_unique<typename Net::Cache>();
    const double t_inf = bench::median_seconds([&] { std::as_const(*net).forward(x.cview(), y.view(), ctx); }, 3);
    const double t_tr = bench::median_seconds([&] { net->forward_train(x.cview(), y.view(), *cache, ctx); }, 3);
    std::printf("| %zu | %zux%zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", C, n, n, inf.peak / mib, inf.held / mib, tr.peak / mib,
                tr.kept / mib, t_inf * 1e3, t_tr * 1e3);
}

template <std::size_t C>
void report_prodebnet(std::size_t n) {
    using Deploy = prodebnet::ProDebNet<C>;
    using Train = prodebnet::ProDebNetTraining<C>;
    auto net = std::make_unique<Deploy>();
    auto tnet = std::make_unique<Train>();
    he_initialise(*net, 1);
    he_initialise(*tnet, 1);
    Tensor<2> x(n, n);  // [R | T]
    x.fill(0.5f);
    Tensor<1> p(n, n);
    Tensor<2> pt(n, n);
    const InferenceMemory inf = measure_inference(std::as_const(*net), x.cview(), p.view());
    const TrainingMemory tr = measure_training(*tnet, x.cview(), pt.view());
    Context<float> ctx;  // reused across the timed calls
    auto cache = std::make_unique<typename Train::Cache>();
    const double t_inf = bench::median_seconds([&] { std::as_const(*net).forward(x.cview(), p.view(), ctx); }, 3);
    const double t_tr = bench::median_seconds([&] { tnet->forward_train(x.cview(), pt.view(), *cache, ctx); }, 3);
    std::printf("| %zu | %zux%zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", C, n, n, inf.peak / mib, inf.held / mib,
                t_inf * 1e3, tr.peak / mib, tr.kept / mib, tr.held / mib, t_tr * 1e3);
}
}  // namespace

int main(int argc, char** argv) {
    const std::size_t n = argc > 1 ? static_cast<std::size_t>(std::atoi(argv[1])) : 256;
    if (n < 4 || n % 4 != 0) {
        std::fprintf(stderr, "size must be a positive multiple of 4\n");
        return 2;
    }
    std::printf("prodeb memory benchmark, %s kernels, %zu threads\n", isa_name, num_threads());
    std::printf("peak = extra bytes held by prodeb buffers during one call with a fresh Context (network parameters, "
                "input and output excluded); ms = median of 3 calls reusing one Context\n\n");
    std::printf("U-Net sub-generator of docs/design.md §2 as an nn::Sequential (input T, output T-hat):\n\n");
    std::printf("| C | size | inference forward peak MiB | Context held after inference MiB | training forward peak MiB | kept "
                "activations MiB | inference ms | training fwd ms |\n");
    std::printf("|---:|---|---:|---:|---:|---:|---:|---:|\n");
    report_sequential<8>(n);
    report_sequential<16>(n);
    report_sequential<32>(n);
    std::printf("\nProDebNet<C> deployment inference ([R | T] -> P-hat) and ProDebNetTraining<C> training forward "
                "([R | T] -> [P-hat | T-hat]):\n\n");
    std::printf("| C | size | inference peak MiB | Context held after inference MiB | inference ms | training forward peak MiB | "
                "kept activations MiB | Context held after training fwd MiB | training fwd ms |\n");
    std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
    report_prodebnet<8>(n);
    report_prodebnet<16>(n);
    report_prodebnet<32>(n);
    return 0;
}
