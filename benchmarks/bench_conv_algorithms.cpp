// SPDX-License-Identifier: MIT
// The 3×3 convolution algorithms side by side: direct, Winograd F(2×1), F(4×1), F(6×1)
// (kernels/conv3x3_winograd.hpp) and F(4×4) (kernels/conv3x3_winograd2d.hpp), and int8 (kernels/conv3x3_int8.hpp: the layer in an int8 context,
// its range and quantisation passes included, and the kernel alone on a quantised input), forward ms on 1 and 2 threads and max |error| against a
// double-precision direct reference, on the layer shapes of ProDebNet at C = 16 and 256×256
// (the error is taken at 64×64, where the reference is quick; it does not depend on the size).
// Inputs in [0, 1), He-initialised weights, ReLU as in the network.
//
//   build/benchmarks/bench_conv_algorithms [--quick]
#include "bench_common.hpp"

#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

using namespace prodeb;
using namespace prodeb::nn;

namespace {

template <std::size_t I>
void fill_input(Tensor<I>& x, std::uint32_t seed) {
    std::mt19937 g(seed);
    std::uniform_real_distribution<float> u(0, 1);
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t r = 0; r < x.height(); ++r)
            for (std::size_t q = 0; q < x.width(); ++q) x(c, r, q) = u(g);
}

/// The algorithm ids of run() and pack(): 0 = direct, m = F(m×1), f4x4 = F(4×4).
constexpr int f4x4 = 44;

/// Runs algorithm M on x into y with prepared packs.
template <int M, std::size_t I, std::size_t O>
void run(const std::vector<float>& b, const std::vector<float>& packed, const Tensor<I>& x, Tensor<O>& y, AlignedBuffer<float>& scratch) {
    const auto in = kernels::Planes<const float>::of(x.cview());
    const auto out = kernels::Planes<float>::of(y.view());
    if constexpr (M == 0) {
        kernels::conv3x3_forward<float, act::ReLU>(in, out, packed.data(), b.data());
    } else if constexpr (M == f4x4) {
        const kernels::Winograd2DPlan<float> plan(x.extent(), I, num_threads());
        scratch.reserve(plan.scratch_size());
        kernels::conv3x3_winograd2d_forward<float, act::ReLU>(in, out, packed.data(), b.data(), plan, scratch.data());
    } else {
        const kernels::WinogradPlan<float, M> plan(x.extent(), I, num_threads());
        scratch.reserve(plan.scratch_size());
        kernels::conv3x3_winograd_forward<float, M, act::ReLU>(in, out, packed.data(), b.data(), plan, scratch.data());
    }
}

template <int M>
std::vector<float> pack(const std::vector<float>& w, std::size_t O, std::size_t I) {
    if constexpr (M == 0) {
        std::vector<float> p(kernels::packed_conv3x3_size<float>(O, I, false));
        kernels::pack_conv3x3(w.data(), O, I, false, p.data());
        return p;
    } else if constexpr (M == f4x4) {
        std::vector<float> p(kernels::packed_conv3x3_winograd2d_size<float>(O, I, false));
        kernels::pack_conv3x3_winograd2d<float>(w.data(), O, I, false, p.data());
        return p;
    } else {
        std::vector<float> p(kernels::packed_conv3x3_winograd_size<float, M>(O, I, false));
        kernels::pack_conv3x3_winograd<float, M>(w.data(), O, I, false, p.data());
        return p;
    }
}

template <int M, std::size_t I, std::size_t O>
void measure_algorithm(const char* name, const std::vector<float>& w, const std::vector<float>& b, std::size_t hw, int reps) {
    const std::vector<float> packed = pack<M>(w, O, I);
    AlignedBuffer<float> scratch;  // 64-byte aligned, as a Context's: the kernels' vectors do not split cache lines
    double ms[2];
    {
        Tensor<I> x(hw, hw);
        fill_input(x, 1);
        Tensor<O> y(hw, hw);
        for (std::size_t t = 1; t <= 2; ++t) {
            set_num_threads(t);
            ms[t - 1] = 1e3 * bench::median_seconds([&] { run<M, I, O>(b, packed, x, y, scratch); }, reps);
        }
    }
    // Error against the double reference, at 64×64.
    const Extent e{64, 64};
    Tensor<I> x(e);
    fill_input(x, 2);
    Tensor<O> y(e);
    run<M, I, O>(b, packed, x, y, scratch);
    Tensor<I, double> xd(e);
    Tensor<O, double> yd(e);
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) xd(c, r, q) = x(c, r, q);
    const std::vector<double> wd(w.begin(), w.end()), bd(b.begin(), b.end());
    kernels::conv3x3_forward_reference<double, act::ReLU>(kernels::Planes<const double>::of(xd.cview()), kernels::Planes<double>::of(yd.view()),
                                                          wd.data(), bd.data());
    std::printf(" %s %7.2f %7.2f %9.2e |", name, ms[0], ms[1], max_abs_diff(y.cview(), yd.cview()));
    std::fflush(stdout);
}

/// The int8 layer (range, quantisation, kernel) and the kernel alone: ms on 1 and 2 threads, error.
template <std::size_t I, std::size_t O>
void measure_int8(const Conv3x3<I, O, act::ReLU>& conv, std::size_t hw, int reps) {
    if (!kernels::int8_supported()) {
        std::printf(" (no VNNI) |");
        return;
    }
    Context<float> ctx;
    ctx.precision = Precision::int8;
    double layer_ms[2], kernel_ms[2];
    {
        Tensor<I> x(hw, hw);
        fill_input(x, 1);
        Tensor<O> y(hw, hw);
        // The kernel alone: the input quantised once, the weights packed once.
        const auto in = kernels::Planes<const float>::of(x.cview());
        std::vector<kernels::ValueRange> ranges(I);
        std::vector<float> s_in(I);
        std::vector<std::uint8_t> q(kernels::QuantisedPlanes::bytes(x.extent(), I));
        const auto qp = kernels::QuantisedPlanes::over(q.data(), x.extent(), I);
        kernels::measure_activations(in, ranges.data(), s_in.data());
        std::vector<float> inv(I);
        for (std::size_t c = 0; c < I; ++c) inv[c] = kernels::inverse_scale(s_in[c]);
        kernels::quantise(in, inv.data(), qp);
        const auto w = conv.weights();
        std::vector<float> scale(O);
        kernels::conv3x3_int8_weight_scales(w.data(), O, I, s_in.data(), scale.data());
        std::vector<std::int32_t> packed(kernels::packed_conv3x3_int8_size(O, I));
        kernels::pack_conv3x3_int8(w.data(), O, I, s_in.data(), scale.data(), packed.data());
        for (std::size_t t = 1; t <= 2; ++t) {
            set_num_threads(t);
            layer_ms[t - 1] = 1e3 * bench::median_seconds([&] { conv.forward(x.cview(), y.view(), ctx); }, reps);
            kernel_ms[t - 1] = 1e3 * bench::median_seconds(
                                         [&] {
                                             kernels::conv3x3_int8_forward<act::ReLU>(qp, kernels::Planes<float>::of(y.view()), packed.data(),
                                                                                      scale.data(), conv.bias().data());
                                         },
                                         reps);
        }
    }
    const Extent e{64, 64};
    Tensor<I> x(e);
    fill_input(x, 2);
    Tensor<O> y(e);
    conv.forward(x.cview(), y.view(), ctx);
    Tensor<I, double> xd(e);
    Tensor<O, double> yd(e);
    for (std::size_t c = 0; c < I; ++c)
        for (std::size_t r = 0; r < e.h; ++r)
            for (std::size_t q = 0; q < e.w; ++q) xd(c, r, q) = x(c, r, q);
    const auto cw = conv.weights();
    const auto cb = conv.bias();
    const std::vector<double> wd(cw.begin(), cw.end()), bd(cb.begin(), cb.end());
    kernels::conv3x3_forward_reference<double, act::ReLU>(kernels::Planes<const double>::of(xd.cview()), kernels::Planes<double>::of(yd.view()),
                                                          wd.data(), bd.data());
    std::printf(" int8 %7.2f %7.2f %9.2e | kernel %7.2f %7.2f |", layer_ms[0], layer_ms[1], max_abs_diff(y.cview(), yd.cview()), kernel_ms[0],
                kernel_ms[1]);
    std::fflush(stdout);
}

template <std::size_t I, std::size_t O>
void measure(std::size_t hw, const char* used_by, int reps) {
    Conv3x3<I, O, act::ReLU> conv;
    he_initialise(conv, 7);
    const auto cw = std::as_const(conv).weights();
    const auto cb = std::as_const(conv).bias();
    std::vector<float> w(cw.begin(), cw.end()), b(cb.begin(), cb.end());
    std::printf("| %3zu -> %-3zu @ %3zux%-3zu (%s) |", I, O, hw, hw, used_by);
    measure_algorithm<0, I, O>("direct", w, b, hw, reps);
    measure_algorithm<2, I, O>("F2", w, b, hw, reps);
    measure_algorithm<4, I, O>("F4", w, b, hw, reps);
    measure_algorithm<6, I, O>("F6", w, b, hw, reps);
    measure_algorithm<f4x4, I, O>("F4x4", w, b, hw, reps);
    conv.prepare();
    if constexpr (I >= 4) measure_int8<I, O>(conv, hw, reps);
    else std::printf(" (fp32 only) | |");
    std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
    const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    const int reps = quick ? 3 : 9;
    std::printf("prodeb conv3x3 algorithms (%s kernels); per algorithm: 1-thread ms, 2-thread ms, max |error| vs double\n\n",
                PRODEB_ISA_NAME);
    std::printf("| layer (ProDebNet C=16) | direct 1T 2T err | F(2x1) 1T 2T err | F(4x1) 1T 2T err | F(6x1) 1T 2T err | F(4x4) 1T 2T err | int8 layer 1T 2T err | int8 kernel 1T 2T |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    measure<2, 16>(256, "m1", reps);
    measure<16, 16>(256, "s2 s12", reps);
    measure<32, 16>(256, "s11 m2 m12", reps);
    measure<64, 16>(256, "m11", reps);
    measure<16, 1>(256, "T-hat", reps);
    measure<32, 1>(256, "P-hat", reps);
    measure<16, 32>(128, "s3", reps);
    measure<32, 32>(128, "s4 s9 m3", reps);
    measure<64, 32>(128, "s8 m4 m9", reps);
    measure<128, 32>(128, "m8", reps);
    measure<32, 64>(64, "s5", reps);
    measure<64, 64>(64, "s6 m5", reps);
    measure<128, 64>(64, "m6", reps);
    if (!quick) {
        measure<8, 8>(256, "C=8 s2", reps);
        measure<64, 64>(256, "C=32 s2", reps);
    }
    return 0;
}
