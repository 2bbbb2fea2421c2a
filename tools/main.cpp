// prodeb — command-line entry point: dispatches to the registered subcommands.
#include "command.hpp"
#include "installed_data.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/prodebnet/model_file.hpp>

#include <exception>
#include <iostream>
#include <memory>

#if defined(PRODEB_WITH_MPI)
#include <prodeb/interop/mpi.hpp>
#endif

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

// --version: the first line is "prodeb X.Y.Z" (scripts may read it); then what this binary is.
void print_version(std::ostream& os) {
    namespace pn = prodeb::prodebnet;
    os << "prodeb " << prodeb::version_major << "." << prodeb::version_minor << "." << prodeb::version_patch << "\n"
       << "instruction set: " << prodeb::isa_name << "\n"
       << "model format: version " << pn::model_version << " (reads versions " << pn::oldest_model_version << " to " << pn::model_version
       << ")\n";
    if (prodeb_default_model_size > 0) {
        const std::span<const unsigned char> bytes(prodeb_default_model, prodeb_default_model_size);
        os << "built-in model: ProDebNet C=" << pn::model_width(bytes, "(built-in default model)") << " (" << prodeb_default_model_size
           << " bytes)\n";
    } else {
        os << "built-in model: none (pass --model FILE)\n";
    }
    if (const auto dir = prodeb_cli::installed_data_dir()) os << "installed models: " << dir->string() << "\n";
}
}  // namespace

static int run_command_line(int argc, char** argv) {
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
        try {
            print_version(std::cout);
        } catch (const std::exception& e) {
            std::cerr << "prodeb: error: " << e.what() << "\n";
            return 1;
        }
        return 0;
    }
    auto it = prodeb_cli::registry().find(args[0]);
    if (it == prodeb_cli::registry().end()) {
        std::cerr << "prodeb: unknown command '" << args[0] << "' (see prodeb --help)\n";
        return 2;
    }
    if (prodeb_cli::processes().count > 1 && !it->second.runs_under_mpi) {
        if (prodeb_cli::processes().leader())
            std::cerr << "prodeb " << args[0] << ": runs as one process; under mpirun with more than one (here "
                      << prodeb_cli::processes().count << ") only train and eval do\n";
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

int main(int argc, char** argv) {
#if defined(PRODEB_WITH_MPI)
    // Under mpirun: MPI for the whole run; an error on one process ends all of them (the others
    // would wait for it forever).
    std::unique_ptr<prodeb::mpi::MpiSession> mpi;
    try {
        mpi = std::make_unique<prodeb::mpi::MpiSession>();
    } catch (const std::exception& e) {
        std::cerr << "prodeb: error: " << e.what() << "\n";
        return 1;
    }
    prodeb_cli::processes() = {mpi->rank(), mpi->size()};
    const int rc = run_command_line(argc, argv);
    if (rc == 1 && mpi->size() > 1) mpi->abort(rc);  // (exit codes 2 and 130 come from every process alike)
    return rc;
#else
    return run_command_line(argc, argv);
#endif
}
