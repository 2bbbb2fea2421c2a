// SPDX-License-Identifier: MIT
// prodeb — command-line entry point: dispatches to the registered subcommands.
#include "command.hpp"
#include "installed_data.hpp"
#include "prodebnet_models.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/prodebnet/model_file.hpp>

#include <exception>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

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
    if (const auto dir = prodeb_cli::installed_data_dir()) os << "models (--model NAME): " << dir->string() << "\n";
}
}  // namespace

// Output to stdout is checked once it is all written: a failed write (a full disk, a closed pipe
// with SIGPIPE ignored) is an error with its reason and exit code 1, not a silent success.
static int checked_stdout(int rc, const std::string& who) {
    // std::cout writes through to stdout (synced with stdio): stdout's flush is the one that can fail.
    std::optional<std::string> why = prodeb_cli::stdout_failure();
    if (!std::cout.flush() && !why) why = "write error";
    if (!why || rc != 0) return rc;  // a command that failed has said why already
    std::cerr << who << ": error: cannot write to stdout: " << *why << "\n";
    return 1;
}

static int run_command_line(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) {
        print_help(std::cerr);
        return 2;
    }
    if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
        print_help(std::cout);
        return checked_stdout(0, "prodeb");
    }
    if (args[0] == "--version") {
        try {
            print_version(std::cout);
        } catch (const std::exception& e) {
            std::cerr << "prodeb: error: " << prodeb_cli::bare(e) << "\n";
            return 1;
        }
        return checked_stdout(0, "prodeb");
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
    const std::string who = "prodeb " + args[0];
    for (const auto& a : rest)
        if (a == "--help" || a == "-h") {
            std::cout << it->second.usage;
            return checked_stdout(0, who);
        }
    prodeb_cli::running_command() = args[0];
    int rc = 0;
    try {
        rc = it->second.run(rest);
    } catch (const prodeb_cli::UsageError& e) {
        std::cerr << who << ": " << prodeb_cli::bare(e) << "\n(see prodeb " << args[0] << " --help)\n";
        rc = 2;
    } catch (const std::exception& e) {
        std::cerr << who << ": error: " << prodeb_cli::runtime_error_text(e, it->second) << "\n";
        rc = 1;
    }
    return checked_stdout(rc, who);
}

int main(int argc, char** argv) {
#if defined(PRODEB_WITH_MPI)
    // Under mpirun: MPI for the whole run; an error on one process ends all of them (the others
    // would wait for it forever).
    std::unique_ptr<prodeb::mpi::MpiSession> mpi;
    try {
        mpi = std::make_unique<prodeb::mpi::MpiSession>();
    } catch (const std::exception& e) {
        std::cerr << "prodeb: error: " << prodeb_cli::bare(e) << "\n";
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
