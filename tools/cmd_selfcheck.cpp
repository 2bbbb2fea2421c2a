// prodeb selfcheck — runs a small composed U-Net forward and backward and checks it.
#include "command.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

namespace {
using namespace prodeb;
using namespace prodeb::nn;

template <class T>
using SelfcheckNet = Sequential<                                //
    Conv3x3<1, 8, act::ReLU, T>, Conv3x3<8, 8, act::ReLU, T>,   //
    Concat<Sequential<MaxPool2, Conv3x3<8, 16, act::ReLU, T>,   //
                      Concat<Sequential<MaxPool2, Conv3x3<16, 16, act::ReLU, T>, UpConv2<16, 16, act::ReLU, T>>, Identity>,
                      Conv3x3<32, 16, act::ReLU, T>, UpConv2<16, 8, act::ReLU, T>>,
           Identity>,
    Conv3x3<16, 8, act::ReLU, T>, Conv3x3<8, 1, act::Sigmoid, T>>;

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(argv, {"threads", "size"}, {});
    set_num_threads(static_cast<std::size_t>(args.integer("threads", 0, 0, 1024)));
    const std::size_t n = static_cast<std::size_t>(args.integer("size", 128, 4, 4096));
    bool ok = true;
    auto report = [&](const char* what, bool pass, const std::string& detail) {
        std::printf("  [%s] %s%s%s\n", pass ? "ok" : "FAIL", what, detail.empty() ? "" : ": ", detail.c_str());
        ok = ok && pass;
    };
    std::printf("prodeb selfcheck (%s kernels, %zu threads)\n", isa_name, num_threads());

    SelfcheckNet<float> net;
    he_initialise(net, 1);
    Tensor<1> x(n, n);
    std::mt19937 g(2);
    std::uniform_real_distribution<float> u(0, 1);
    for (std::size_t r = 0; r < n; ++r)
        for (std::size_t q = 0; q < n; ++q) x(0, r, q) = u(g);
    Tensor<1> y(n, n), yt(n, n), dy(n, n), dx(n, n);
    const auto t0 = std::chrono::steady_clock::now();
    net.forward(x.cview(), y.view());
    const auto t1 = std::chrono::steady_clock::now();
    SelfcheckNet<float>::Cache cache;
    net.forward_train(x.cview(), yt.view(), cache);
    dy.fill(1.0f / float(n * n));
    net.zero_grad();
    net.backward(x.cview(), yt.cview(), dy.cview(), dx.view(), cache);
    const auto t2 = std::chrono::steady_clock::now();
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu parameters, %zux%zu, forward %.1f ms, training forward+backward %.1f ms", parameter_count(net), n,
                  n, std::chrono::duration<double, std::milli>(t1 - t0).count(), std::chrono::duration<double, std::milli>(t2 - t1).count());
    report("composed U-Net (conv, pool, up-conv, skip, concat) runs", true, buf);
    report("inference and training forward agree", max_abs_diff(y.cview(), yt.cview()) == 0.0, "");
    bool finite = true;
    try {
        check_finite(y.cview(), "output");
        check_finite(dx.cview(), "input gradient");
    } catch (const std::exception&) {
        finite = false;
    }
    report("output and gradients are finite", finite, "");

    SelfcheckNet<double> dnet;
    he_initialise(dnet, 3);
    Tensor<1, double> xd(8, 12);
    std::mt19937_64 gd(4);
    std::uniform_real_distribution<double> ud(0, 1);
    for (std::size_t r = 0; r < 8; ++r)
        for (std::size_t q = 0; q < 12; ++q) xd(0, r, q) = ud(gd);
    const auto res = check_gradients(dnet, xd);
    std::snprintf(buf, sizeof buf, "max relative error %.2e over %zu inputs and %zu parameters (limit 1e-3)", res.max_error(),
                  res.inputs_checked, res.parameters_checked);
    report("backward matches finite differences (double)", res.max_error() < 1e-3, buf);

    Tensor<1> odd(13, 7);
    for (std::size_t r = 0; r < 13; ++r)
        for (std::size_t q = 0; q < 7; ++q) odd(0, r, q) = u(g);
    const auto yo = run_padded(net, odd.cview());
    report("any size >= 4x4 via reflect padding", yo.extent() == odd.extent(), "13x7 in, " + to_string(yo.extent()) + " out");
    bool nan_caught = false;
    odd(0, 2, 3) = std::numeric_limits<float>::quiet_NaN();
    try {
        (void)run_padded(net, odd.cview());
    } catch (const std::domain_error&) {
        nan_caught = true;
    }
    report("NaN input is reported", nan_caught, "");
    std::printf("%s\n", ok ? "selfcheck passed" : "selfcheck FAILED");
    return ok ? 0 : 1;
}

const prodeb_cli::Registrar reg({"selfcheck", "run a small composed network forward and backward and check it",
                                 "usage: prodeb selfcheck [--threads N] [--size N]\n\n"
                                 "Builds a small U-Net (conv, pooling, up-convolution, skip, concat), runs inference and a\n"
                                 "training forward + backward on an N x N image (default 128), checks the gradients against\n"
                                 "finite differences in double precision, odd sizes and NaN detection, and prints the result.\n"
                                 "Exit code 0 when every check passes, 1 otherwise.\n",
                                 run});
}  // namespace
