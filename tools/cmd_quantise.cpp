// SPDX-License-Identifier: MIT
// prodeb quantise — a model file with an int8 calibration (nn/int8_calibration.hpp): the per-channel
// input ranges of its int8 layers, measured on scenes of the training distribution.
#include "command.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/nn/int8_calibration.hpp>
#include <prodeb/scene/sampler.hpp>

#include <iostream>

namespace cmd_quantise {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(argv, prodeb_cli::with_threads_option({"model", "images", "depths", "out", "scenes", "crop", "seed"}), {});
    const std::string out = args.required("out"), images = args.required("images"), depths = args.required("depths");
    prodeb_cli::require_extension(out, ".pdnm", "out", "'" + out + "' must end in .pdnm");
    const auto scenes = static_cast<std::size_t>(args.integer("scenes", 32, 1, 100000));
    const auto crop = static_cast<std::size_t>(args.integer("crop", 256, 16, 4096));
    SamplerOptions so;  // the training distribution's defaults (prodeb train's)
    so.crop = {crop, crop};
    so.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1000000000));
    so.read = prodeb_cli::resource_limits().read;
    prodeb_cli::apply_threads_option(args);
    const prodeb_cli::ModelBytes bytes = prodeb_cli::model_bytes_from(args.get("model"));
    const SceneSampler sampler(images, depths, so);
    const std::size_t layers = prodebnet::with_width(prodebnet::model_width(bytes.bytes, bytes.source), [&](auto c) {
        prodebnet::ProDebNet<decltype(c)::value> net;
        prodebnet::load_model(net, bytes.bytes, bytes.source, prodeb_cli::resource_limits().model);
        nn::Int8Recorder recorder;
        nn::Context<float> ctx;
        ctx.int8_recorder = &recorder;
        for (std::size_t i = 0; i < scenes; ++i) {
            const SceneSample s = sampler.sample(i, Split::training);
            (void)prodebnet::compensate(net, s.target, s.observed, ctx);
        }
        const nn::Int8CalibrationTable table = recorder.table(net);
        net.prepare();
        prodebnet::save_model(net, out, table);
        return table.size();
    });
    std::cerr << "prodeb quantise: " << layers << " int8 layers calibrated on " << scenes << " training scenes of " << crop << "x" << crop
              << " from " << bytes.source << " -> " << out << "\n";
    return 0;
}

const prodeb_cli::Registrar reg({"quantise", "ProDebNet: add an int8 calibration to a model file",
                                 std::string("usage: prodeb quantise [--model FILE] --images DIR --depths DIR --out FILE.pdnm\n"
                                             "                       [--scenes N] [--crop N] [--seed S] [--threads N]\n\n"
                                             "Runs the model in fp32 on N pseudo-projected training scenes (the images and depth maps of\n"
                                             "`prodeb train`, its training split and default scene options) and writes it again with the\n"
                                             "range of every int8 layer's input channels (model format version 3): 1.25 times its typical\n"
                                             "largest value (the mean over scenes of each scene's maximum) and its mean. With that calibration\n"
                                             "`--precision int8` uses fixed activation scales and weights packed once at load (a call that\n"
                                             "clamps over 1/1000 of a layer's inputs measures that layer's scales itself); a model without one\n"
                                             "measures each layer's input per call. The shipped model carries one made with the defaults. The\n"
                                             "fp32 parameters and the test vector are unchanged.\n\n"
                                             "  --model FILE   the model to calibrate (default: the built-in model)\n"
                                             "  --images DIR   training images, as for prodeb train\n"
                                             "  --depths DIR   depth maps, as for prodeb train\n"
                                             "  --out FILE     the calibrated model, .pdnm, written atomically\n"
                                             "  --scenes N     calibration scenes, 1 to 100000 (default 32)\n"
                                             "  --crop N       their size N x N, 16 to 4096 (default 256)\n"
                                             "  --seed S       the scene sampler's seed (default 1)\n") +
                                     prodeb_cli::threads_option_help(17) +
                                     "\nExit codes: 0 success, 1 runtime error (unreadable or invalid model, images or depth maps), 2 usage error.\n",
                                 run});
}  // namespace cmd_quantise
