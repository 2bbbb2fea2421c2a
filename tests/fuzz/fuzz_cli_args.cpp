// SPDX-License-Identifier: MIT
// libFuzzer harness: the command-line tool's argument parsing. The input is split at NUL bytes
// into argv words; they are parsed with the union of the image commands' options (scene, blur,
// colour, threads, target scale) and every option parser runs on the result. A bad command line
// must end in a UsageError (or std::invalid_argument from a value check) naming the option: no
// crash, no file read (the parsers read none).
#include "blur_args.hpp"
#include "colour_args.hpp"
#include "command.hpp"
#include "scene_args.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <set>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::string> argv(1);
    for (std::size_t i = 0; i < size; ++i) {
        if (data[i] == 0) argv.emplace_back();
        else argv.back() += static_cast<char>(data[i]);
    }
    using namespace prodeb_cli;
    static const std::set<std::string> valued = with_target_scale_option(
        with_threads_option(with_colour_options(with_blur_options(with_scene_options({"target", "observed", "out", "model"}), BlurUse::one))));
    try {
        const Args args(argv, valued, {"verbose"}, 1);
        (void)parse_scene_options(args);
        (void)parse_colour_choice(args);
        (void)parse_blur_choice(args, BlurUse::one);
        (void)parse_threads_option(args);
        (void)parse_target_scale(args);
    } catch (const std::exception&) {
    }
    return 0;
}
