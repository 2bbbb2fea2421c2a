// prodeb compensate — ProDebNet: P from the target T and the observed projection R = F(T) + n.
#include "command.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>

#include <chrono>
#include <iostream>

namespace cmd_compensate {  // named, not anonymous: the tool is built as a unity build

int run(const std::vector<std::string>& argv) {
    prodeb_cli::Args args(argv, prodeb_cli::with_threads_option({"target", "observed", "model", "out"}), {});
    const std::string target_path = args.required("target"), observed_path = args.required("observed"), out = args.required("out");
    prodeb_cli::apply_threads_option(args);
    const prodeb::prodebnet::Model model = prodeb_cli::load_model(prodeb_cli::model_bytes_from(args.get("model")));
    const prodeb::Image target = prodeb::read_image(target_path);
    const prodeb::Image observed = prodeb::read_image(observed_path);
    if (target.extent() != observed.extent())
        throw std::runtime_error("target " + target_path + " is " + prodeb::to_string(target.extent()) + " but observed " + observed_path +
                                 " is " + prodeb::to_string(observed.extent()));
    const auto t0 = std::chrono::steady_clock::now();
    const prodeb::Image p = model.compensate(target, observed);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    prodeb::write_image(out, p);
    std::cerr << "prodeb compensate: " << prodeb::to_string(p.extent()) << " in " << ms << " ms -> " << out << "\n";
    return 0;
}

const prodeb_cli::Registrar reg({"compensate", "ProDebNet: compute P from the target and its observed projection",
                                 std::string("usage: prodeb compensate --target T --observed R [--model FILE] [--threads N] --out P\n\n"
                                             "T is the target, R = F(T) + n the captured projection of the unscaled target (any size >= 4x4,\n"
                                             "same size as T). Writes the compensation image P. What a viewer then sees is\n"
                                             "`prodeb project --image P ...`.\n\n"
                                             "  --target T     the unscaled target (any readable image; colour becomes luma)\n"
                                             "  --observed R   the camera's capture of T projected on the scene, same size as T\n"
                                             "  --model FILE   a ProDebNet model file (default: the built-in model, when this build has one)\n"
                                             "  --out P        by extension: .png (8-bit), .pgm (16-bit) or .pfm (float32)\n") +
                                     prodeb_cli::threads_option_help(17),
                                 run});
}  // namespace cmd_compensate
