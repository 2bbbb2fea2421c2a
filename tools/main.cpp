// prodeb — command-line entry point: dispatches to the registered subcommands.
#include "command.hpp"

#include <prodeb/prodeb.hpp>

#include <exception>
#include <iostream>

namespace {
void print_help(std::ostream& os) {
    os << "prodeb " << prodeb::version_major << "." << prodeb::version_minor << "." << prodeb::version_patch
       << " (" << prodeb::isa_name << ") — projector deblurring: compute the image a projector should show\n"
       << "so that what lands on a blurring surface looks sharp.\n\n"
       << "usage: prodeb <command> [options]     (prodeb <command> --help for a command's options)\n\ncommands:\n";
    for (const auto& [name, cmd] : prodeb_cli::registry()) {
        os << "  " << name;
        for (std::size_t i = name.size(); i < 12; ++i) os << ' ';
        os << cmd.summary << "\n";
    }
    os << "\nExit codes: 0 success, 1 runtime error, 2 usage error.\n";
}
}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) {
        print_help(std::cerr);
        return 2;
    }
    if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
        print_help(std::cout);
        return 0;
    }
    if (args[0] == "--version") {
        std::cout << prodeb::version_major << "." << prodeb::version_minor << "." << prodeb::version_patch << "\n";
        return 0;
    }
    auto it = prodeb_cli::registry().find(args[0]);
    if (it == prodeb_cli::registry().end()) {
        std::cerr << "prodeb: unknown command '" << args[0] << "' (see prodeb --help)\n";
        return 2;
    }
    std::vector<std::string> rest(args.begin() + 1, args.end());
    for (const auto& a : rest)
        if (a == "--help" || a == "-h") {
            std::cout << it->second.usage;
            return 0;
        }
    try {
        return it->second.run(rest);
    } catch (const prodeb_cli::UsageError& e) {
        std::cerr << "prodeb " << args[0] << ": " << e.what() << "\n(see prodeb " << args[0] << " --help)\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "prodeb " << args[0] << ": error: " << e.what() << "\n";
        return 1;
    }
}
