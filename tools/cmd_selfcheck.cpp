// SPDX-License-Identifier: MIT
// prodeb selfcheck — checks the model, ProDebNet itself and the framework, each check able to fail.
#include "command.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <random>
#include <thread>

namespace cmd_selfcheck {  // named, not anonymous: the tool is built as a unity build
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
    prodeb_cli::Args args(argv, prodeb_cli::with_threads_option({"size", "model"}), {});
    prodeb_cli::apply_threads_option(args);
    const std::size_t n = static_cast<std::size_t>(args.integer("size", 128, 4, 4096));
    bool ok = true;
    auto report = [&](const char* what, bool pass, const std::string& detail) {
        std::printf("  [%s] %s%s%s\n", pass ? "ok" : "FAIL", what, detail.empty() ? "" : ": ", detail.c_str());
        ok = ok && pass;
    };
    auto succeeds = [](auto&& f, std::string& why) {
        try {
            f();
            return true;
        } catch (const std::exception& e) {
            why = e.what();
            return false;
        }
    };
    std::printf("prodeb selfcheck (%s kernels, %zu threads)\n", isa_name, num_threads());
    char buf[200];
    std::mt19937 g(2);
    std::uniform_real_distribution<float> u(0, 1);

    // 1. The model: loads (its test vector is checked on load) and compensates.
    if (args.has("model") || prodeb_default_model_size > 0) {
        std::string why;
        std::optional<prodebnet::Model> model;
        const bool loaded = succeeds([&] { model = prodeb_cli::load_model(prodeb_cli::model_bytes_from(args.get("model"))); }, why);
        report("model loads and reproduces its test vector", loaded, loaded ? "width " + std::to_string(model->width()) : why);
        if (loaded) {
            Image t(n, n + 3), r(n, n + 3);
            for (std::size_t i = 0; i < t.size(); ++i) {
                t[i] = u(g);
                r[i] = 0.8f * t[i];
            }
            prodebnet::Model::Context ctx;
            const auto t0 = std::chrono::steady_clock::now();
            const Image p = model->compensate(t, r, ctx);
            const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            bool in_range = p.extent() == t.extent();
            for (std::size_t i = 0; i < p.size(); ++i) in_range = in_range && p[i] > 0.0f && p[i] < 1.0f;
            std::snprintf(buf, sizeof buf, "%s in %.1f ms", to_string(t.extent()).c_str(), ms);
            report("P has the target's size and lies in (0, 1)", in_range, buf);
            // Two threads on the one model give what one thread gives.
            Image a, b;
            std::thread other([&] { prodebnet::Model::Context c2; a = model->compensate(t, r, c2); });
            b = model->compensate(t, r, ctx);
            other.join();
            bool same = true;
            for (std::size_t i = 0; i < p.size(); ++i) same = same && a[i] == p[i] && b[i] == p[i];
            report("one model on two threads gives bit-identical results", same, "");
        }
    } else {
        std::printf("  [skip] no model in this build and no --model: the model checks do not run\n");
    }

    // 2. ProDebNet itself: training and deployment forward agree; gradients match finite differences.
    {
        prodebnet::ProDebNetTraining<8> train;
        he_initialise(train, 5);
        prodebnet::ProDebNet<8> deploy;
        prodebnet::copy_parameters_by_name(deploy, train);
        Tensor<2> x(32, 36);
        for (std::size_t c = 0; c < 2; ++c)
            for (std::size_t r = 0; r < 32; ++r)
                for (std::size_t q = 0; q < 36; ++q) x(c, r, q) = u(g);
        Tensor<2> yt(32, 36);
        Tensor<1> yd(32, 36);
        Context<float> ctx;
        typename prodebnet::ProDebNetTraining<8>::Cache cache;
        train.forward_train(x.cview(), yt.view(), cache, ctx);
        deploy.forward(x.cview(), yd.view(), ctx);
        const double d = max_abs_diff(yt.cview().channels_view<0, 1>(), yd.cview());
        std::snprintf(buf, sizeof buf, "max |difference| %.1e", d);
        report("ProDebNet<8>: training forward's P equals the deployment network's", d == 0.0, buf);

        prodebnet::ProDebNetTraining<2, double> dnet;
        he_initialise(dnet, 3);
        // Non-zero biases: with zero biases a dead input puts ReLUs exactly at their kink, where
        // finite differences see half a slope.
        dnet.for_each_parameter([](ParameterRef<double> p) {
            if (p.is_bias)
                for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = 0.05 + 0.02 * double(i % 3);
        });
        Tensor<2, double> xd(8, 12);
        std::mt19937_64 gd(4);
        std::uniform_real_distribution<double> ud(0, 1);
        for (std::size_t c = 0; c < 2; ++c)
            for (std::size_t r = 0; r < 8; ++r)
                for (std::size_t q = 0; q < 12; ++q) xd(c, r, q) = ud(gd);
        const auto res = check_gradients(dnet, xd);
        std::snprintf(buf, sizeof buf, "max relative error %.2e over %zu inputs and %zu parameters (limit 1e-3)", res.max_error(),
                      res.inputs_checked, res.parameters_checked);
        report("ProDebNetTraining<2> backward matches finite differences (double)",
               res.max_error() < 1e-3 && res.inputs_checked > 0 && res.parameters_checked > 0, buf);
    }

    // 3. The framework on a plain U-Net: gradients, odd sizes, NaN.
    SelfcheckNet<double> unet;
    he_initialise(unet, 3);
    Tensor<1, double> xu(8, 12);
    std::mt19937_64 gu(6);
    std::uniform_real_distribution<double> uu(0, 1);
    for (std::size_t r = 0; r < 8; ++r)
        for (std::size_t q = 0; q < 12; ++q) xu(0, r, q) = uu(gu);
    const auto ures = check_gradients(unet, xu);
    std::snprintf(buf, sizeof buf, "max relative error %.2e over %zu inputs and %zu parameters (limit 1e-3)", ures.max_error(),
                  ures.inputs_checked, ures.parameters_checked);
    report("composed U-Net backward matches finite differences (double)",
           ures.max_error() < 1e-3 && ures.inputs_checked > 0 && ures.parameters_checked > 0, buf);

    SelfcheckNet<float> net;
    he_initialise(net, 1);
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

const prodeb_cli::Registrar reg({"selfcheck", "check the model, ProDebNet and the framework",
                                 std::string("usage: prodeb selfcheck [--model FILE] [--threads N] [--size N]\n\n"
                                             "Loads the model (built-in default without --model; its test vector is checked), compensates an\n"
                                             "(N+3)xN image (WxH) and checks P's size and range and that two threads on one model agree bit for\n"
                                             "bit; checks that ProDebNet's training and deployment forwards agree and its gradients against\n"
                                             "finite differences in double precision; the same for a plain composed U-Net, plus odd sizes\n"
                                             "and NaN detection. Prints each check.\n\n"
                                             "  --model FILE   the model file to check (default: the built-in model; without either, the\n"
                                             "                 model checks are skipped)\n"
                                             "  --size N       side of the compensated test image, 4 to 4096 (default 128)\n") +
                                     prodeb_cli::threads_option_help(17) +
                                     "\nExit codes: 0 every check passed, 1 a check failed (or a runtime error), 2 usage error.\n",
                                 run});
}  // namespace cmd_selfcheck
