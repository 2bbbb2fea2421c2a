// Peak memory of an inference forward against a training forward for a ProDebNet-sized
// U-Net (the sub-generator S of DESIGN §2 at width C), 256x256 by default.
//
//   build/benchmarks/bench_nn_memory [size]
#include "bench_common.hpp"

#include <cstdio>
#include <cstdlib>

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

template <std::size_t C>
void report(std::size_t n) {
    using Net = SubGenerator<C>;
    static_assert(Net::out_extent(Extent{256, 256}) == Extent{256, 256});
    auto* net = new Net;
    he_initialise(*net, 1);
    Tensor<1> x(n, n), y(n, n);
    x.fill(0.5f);
    const double mib = 1024.0 * 1024.0;
    const std::size_t base = memory::current_bytes();
    memory::reset_peak();
    net->forward(x.cview(), y.view());
    const std::size_t infer_peak = memory::peak_bytes() - base;
    const std::size_t after_infer = memory::current_bytes();
    auto* cache = new typename Net::Cache;
    memory::reset_peak();
    net->forward_train(x.cview(), y.view(), *cache);
    const std::size_t train_peak = memory::peak_bytes() - after_infer;
    const std::size_t kept = cache->kept_elements() * sizeof(float);
    const double t_inf = bench::median_seconds([&] { net->forward(x.cview(), y.view()); }, 3);
    const double t_tr = bench::median_seconds([&] { net->forward_train(x.cview(), y.view(), *cache); }, 3);
    std::printf("| %zu | %zux%zu | %.1f | %.1f | %.1f | %.1f | %.1f |\n", C, n, n, infer_peak / mib, train_peak / mib, kept / mib, t_inf * 1e3,
                t_tr * 1e3);
    delete cache;
    delete net;
}
}  // namespace

int main(int argc, char** argv) {
    const std::size_t n = argc > 1 ? static_cast<std::size_t>(std::atoi(argv[1])) : 256;
    std::printf("prodeb memory benchmark: U-Net sub-generator of DESIGN §2, %s kernels, %zu threads\n", isa_name, num_threads());
    std::printf("peak = extra bytes held by prodeb buffers during the call (network parameters excluded)\n\n");
    std::printf("| C | size | inference forward peak MiB | training forward peak MiB | kept activations MiB | inference ms | training fwd ms |\n");
    std::printf("|---:|---|---:|---:|---:|---:|---:|\n");
    report<8>(n);
    report<16>(n);
    report<32>(n);
    return 0;
}
