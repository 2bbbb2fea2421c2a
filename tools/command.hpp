// SPDX-License-Identifier: MIT
// prodeb CLI — subcommand registry and a small, strict argument parser.
//
// Each subcommand lives in its own tools/cmd_<name>.cpp and registers itself with a static
// `Registrar`. Usage errors throw UsageError (exit code 2); anything else thrown is a runtime
// error (exit code 1).
//
// Every option a command declares (the names passed to Args) must appear as `--name` in its usage
// text: builds without NDEBUG (or with PRODEB_CLI_CHECK_USAGE defined) check that whenever a command
// constructs its Args, and abort naming the undocumented options.
//
// Every command also takes the resource-limit options (--max-pixels, --max-side,
// --max-model-parameters; limit_options() below): Args accepts them whatever the command
// declares, and sets resource_limits() from them; Registrar appends their help to every usage text.
#pragma once

#include <prodeb/decimal.hpp>
#include <prodeb/nn/precision.hpp>
#include <prodeb/io/image_io.hpp>
#include <prodeb/prodebnet/model_limits.hpp>
#include <prodeb/thread_pool.hpp>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace prodeb_cli {

struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// A library message without its "prodeb: " prefix (the CLI adds its own), e.g. for a usage error
/// that names the option.
inline std::string bare(const std::exception& e) {
    const std::string m = e.what();
    return m.rfind("prodeb: ", 0) == 0 ? m.substr(8) : m;
}

/// The entries of a comma-separated option value ("a,b,c"); UsageError on an empty entry.
inline std::vector<std::string> split_list(const std::string& text, const std::string& option) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        out.push_back(text.substr(start, comma - start));
        if (out.back().empty()) throw UsageError("option --" + option + ": empty entry in '" + text + "'");
        start = comma + 1;
    }
    return out;
}

/// One line of an option list in a usage text: "  " + `left` padded to `column`, then `text`.
inline std::string option_line(const std::string& left, const std::string& text, std::size_t column) {
    std::string line = "  " + left;
    line.append(line.size() < column ? column - line.size() : 1, ' ');
    return line + text + "\n";
}

/// The options of `valued` and `flags` that `usage` never mentions as `--name` (followed by
/// something other than a letter, digit or '-', so --target does not count for --target-scale).
inline std::vector<std::string> undocumented_options(const std::string& usage, const std::set<std::string>& valued,
                                                     const std::set<std::string>& flags) {
    auto mentioned = [&](const std::string& name) {
        const std::string key = "--" + name;
        for (std::size_t at = usage.find(key); at != std::string::npos; at = usage.find(key, at + 1)) {
            const std::size_t end = at + key.size();
            const char c = end < usage.size() ? usage[end] : ' ';
            if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-')) return true;
        }
        return false;
    };
    std::vector<std::string> out;
    for (const std::set<std::string>* names : {&valued, &flags})
        for (const std::string& n : *names)
            if (!mentioned(n)) out.push_back(n);
    return out;
}

/// The usage text of the command now running (set by Registrar around Command::run; null outside).
inline const std::string*& running_usage() {
    static const std::string* usage = nullptr;
    return usage;
}

/// The name of the command now running ("compensate"; set by main before it runs the command).
inline std::string& running_command() {
    static std::string name;
    return name;
}

/// Prints "prodeb <command>: warning: <text>" to stderr: input that is used, but probably not as meant.
inline void warn(const std::string& text) { std::fprintf(stderr, "prodeb %s: warning: %s\n", running_command().c_str(), text.c_str()); }

// ---- resource limits: options every command takes ----

/// What the running command reads: images within `read`, models within `model`.
struct ResourceLimits {
    prodeb::ReadOptions read;
    prodeb::prodebnet::ModelLimits model;
};

/// The limits of the command now running (its options, else the library's defaults).
inline ResourceLimits& resource_limits() {
    static ResourceLimits limits;
    return limits;
}

/// One resource-limit option: its name, the library field it sets (which library messages name), its
/// help, default, largest value and where it goes.
struct LimitOption {
    const char* name;
    const char* field;
    const char* help;
    std::uint64_t fallback;
    std::uint64_t max;
    void (*set)(ResourceLimits&, std::uint64_t);
};

inline const std::vector<LimitOption>& limit_options() {
    static const std::vector<LimitOption> options = {
        {"max-pixels", "max_pixels", "largest width*height of an image read", prodeb::ReadOptions{}.max_pixels, prodeb::io_detail::absolute_max_pixels,
         [](ResourceLimits& l, std::uint64_t v) { l.read.max_pixels = static_cast<std::size_t>(v); }},
        {"max-side", "max_side", "largest width and largest height of an image read", prodeb::ReadOptions{}.max_side, prodeb::io_detail::absolute_max_pixels,
         [](ResourceLimits& l, std::uint64_t v) { l.read.max_side = static_cast<std::size_t>(v); }},
        {"max-model-parameters", "max_parameters", "largest parameter count of a model read", prodeb::prodebnet::ModelLimits{}.max_parameters,
         std::uint64_t(1) << 40, [](ResourceLimits& l, std::uint64_t v) { l.model.max_parameters = v; }},
    };
    return options;
}

/// Parsed `--name value` options and `--flag` switches; rejects anything not declared.
class Args {
public:
    /// `valued`: options that take a value; `flags`: switches without one; `positional`: how
    /// many bare words are allowed.
    /// The resource-limit options are accepted too; they set resource_limits() (defaults for
    /// those not given).
    Args(const std::vector<std::string>& argv, std::set<std::string> valued, const std::set<std::string>& flags,
         std::size_t positional = 0) {
#if !defined(NDEBUG) || defined(PRODEB_CLI_CHECK_USAGE)
        if (const std::string* usage = running_usage()) {
            const std::vector<std::string> missing = undocumented_options(*usage, valued, flags);
            if (!missing.empty()) {
                std::string list;
                for (const std::string& n : missing) list += " --" + n;
                std::fprintf(stderr, "prodeb: internal error: options missing from the usage text:%s\n", list.c_str());
                std::abort();
            }
        }
#endif
        for (const LimitOption& o : limit_options()) valued.insert(o.name);
        for (std::size_t i = 0; i < argv.size(); ++i) {
            const std::string& a = argv[i];
            if (a.rfind("--", 0) == 0) {
                std::string name = a.substr(2), value;
                const auto eq = name.find('=');
                bool has_inline = eq != std::string::npos;
                if (has_inline) { value = name.substr(eq + 1); name = name.substr(0, eq); }
                if (flags.count(name)) {
                    if (has_inline) throw UsageError("option --" + name + " takes no value");
                    flags_.insert(name);
                } else if (valued.count(name)) {
                    if (!has_inline) {
                        if (i + 1 >= argv.size()) throw UsageError("option --" + name + " needs a value");
                        value = argv[++i];
                    }
                    if (values_.count(name)) throw UsageError("option --" + name + " given twice");
                    values_[name] = value;
                } else {
                    throw UsageError("unknown option --" + name);
                }
            } else {
                if (positional_.size() >= positional) throw UsageError("unexpected argument '" + a + "'");
                positional_.push_back(a);
            }
        }
        ResourceLimits limits;
        for (const LimitOption& o : limit_options())
            o.set(limits, static_cast<std::uint64_t>(integer(o.name, static_cast<long long>(o.fallback), 1, static_cast<long long>(o.max))));
        resource_limits() = limits;
    }
    bool flag(const std::string& name) const { return flags_.count(name) != 0; }
    bool has(const std::string& name) const { return values_.count(name) != 0; }
    std::optional<std::string> get(const std::string& name) const {
        auto it = values_.find(name);
        if (it == values_.end()) return std::nullopt;
        return it->second;
    }
    std::string required(const std::string& name) const {
        auto v = get(name);
        if (!v) throw UsageError("missing required option --" + name);
        return *v;
    }
    /// A finite decimal number (prodeb::parse_decimal: no hexadecimal, inf or nan); `lo`/`hi` bound
    /// it (inclusive); anything else is a usage error.
    double number(const std::string& name, double fallback, double lo = -1e300, double hi = 1e300) const {
        auto v = get(name);
        if (!v) return fallback;
        const std::optional<double> d = prodeb::parse_decimal(*v);
        if (!d || *d < lo || *d > hi)
            throw UsageError("option --" + name + ": '" + *v + "' is not a decimal number in [" + fmt(lo) + ", " + fmt(hi) + "]");
        return *d;
    }
    /// A non-negative integer in [lo, hi].
    long long integer(const std::string& name, long long fallback, long long lo, long long hi) const {
        auto v = get(name);
        if (!v) return fallback;
        // from_chars, not strtoll: no leading spaces, and a value beyond long long is an error, not LLONG_MAX.
        const char* first = v->data() + (v->size() > 1 && (*v)[0] == '+' && (*v)[1] != '-');
        long long d = 0;
        const auto [end, ec] = std::from_chars(first, v->data() + v->size(), d, 10);
        if (v->empty() || ec != std::errc() || end != v->data() + v->size() || d < lo || d > hi)
            throw UsageError("option --" + name + ": '" + *v + "' is not a decimal integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        return d;
    }
    const std::vector<std::string>& positional() const { return positional_; }

private:
    static std::string fmt(double d) {
        if (d <= -1e300) return "-inf";
        if (d >= 1e300) return "inf";
        std::string s = std::to_string(d);
        while (s.size() > 1 && s.back() == '0') s.pop_back();
        if (!s.empty() && s.back() == '.') s.pop_back();
        return s;
    }
    std::map<std::string, std::string> values_;
    std::set<std::string> flags_;
    std::vector<std::string> positional_;
};

struct Command {
    std::string name;
    std::string summary;  // one line for `prodeb --help`
    std::string usage;    // full text for `prodeb <name> --help`
    std::function<int(const std::vector<std::string>&)> run;
    bool runs_under_mpi = false;  // whether `mpirun -np N prodeb <name>` with N > 1 is meaningful (PRODEB_WITH_MPI builds)
    // The library option fields this command's errors may name, each with the command's option
    // that sets it (e.g. {"allow_partial", "allow-partial"}; the resource limits' are added for all).
    std::vector<std::pair<std::string, std::string>> option_fields = {};
};

/// The processes of the job: under mpirun in a PRODEB_WITH_MPI build, this process's rank and
/// their number (set by main); otherwise process 0 of 1.
struct Processes {
    std::size_t rank = 0, count = 1;
    bool leader() const noexcept { return rank == 0; }  // the one that reads shared inputs and writes outputs
};
inline Processes& processes() {
    static Processes p;
    return p;
}

inline std::map<std::string, Command>& registry() {
    static std::map<std::string, Command> r;
    return r;
}

/// The help of the resource-limit options, appended to every command's usage text.
inline std::string limit_options_help() {
    std::string text = "resource limits (every command; an input beyond one is an error that names the limit):\n";
    for (const LimitOption& o : limit_options())
        text += option_line("--" + std::string(o.name) + " N", std::string(o.help) + " (default " + std::to_string(o.fallback) + ")", 27);
    return text;
}

/// `message` with the library fields it names replaced by the options that set them: library
/// messages say "(max_pixels)", the tool's say "(--max-pixels)". `fields`: {field, option name}
/// pairs; a field counts only as a whole word (letters, digits and '_' on neither side).
inline std::string with_option_names(std::string message, const std::vector<std::pair<std::string, std::string>>& fields) {
    auto word_char = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'; };
    for (const auto& [field, option] : fields) {
        for (std::size_t at = message.find(field); at != std::string::npos; at = message.find(field, at + 1)) {
            const std::size_t end = at + field.size();
            if ((at > 0 && word_char(message[at - 1])) || (end < message.size() && word_char(message[end]))) continue;
            message.replace(at, field.size(), "--" + option);
        }
    }
    return message;
}

/// A runtime error's message as the tool prints it: without the library's "prodeb: " prefix (the
/// tool prints its own) and with option names for the library fields of `c` and the resource limits.
inline std::string runtime_error_text(const std::exception& e, const Command& c) {
    std::vector<std::pair<std::string, std::string>> fields = c.option_fields;
    for (const LimitOption& o : limit_options()) fields.emplace_back(o.field, o.name);
    return with_option_names(bare(e), fields);
}

/// Flushes stdout; the reason (errno's text) when that or an earlier write to it failed, else nullopt.
/// Every command's output to stdout is checked by this once it returns (main).
inline std::optional<std::string> stdout_failure() {
    errno = 0;
    const bool flushed = std::fflush(stdout) == 0;
    if (flushed && !std::ferror(stdout)) return std::nullopt;
    return errno != 0 ? std::generic_category().message(errno) : std::string("write error");
}

/// Registers a command (its usage text gets limit_options_help()); its run() sees that usage
/// text as running_usage() (for Args' check).
struct Registrar {
    explicit Registrar(Command c) {
        c.usage += limit_options_help();
        c.run = [run = std::move(c.run), usage = c.usage](const std::vector<std::string>& argv) {
            struct Scope {
                const std::string* previous;
                ~Scope() { running_usage() = previous; }
            } scope{running_usage()};
            running_usage() = &usage;
            return run(argv);
        };
        registry()[c.name] = std::move(c);
    }
};

// ---- --threads: one option, one rule, one help text for every command that has it ----

inline constexpr long long max_threads_option = 1024;

/// Adds --threads to a set of option names.
inline std::set<std::string> with_threads_option(std::set<std::string> own) {
    own.insert("threads");
    return own;
}

/// The usage line of --threads, its text starting at `column`.
inline std::string threads_option_help(std::size_t column) {
    return option_line("--threads N", "threads, 0 to " + std::to_string(max_threads_option) + " (default 0: all cores)", column);
}

/// --threads N, N in [0, 1024] (0: all cores); UsageError otherwise. Only reads it.
inline std::size_t parse_threads_option(const Args& args) {
    return static_cast<std::size_t>(args.integer("threads", 0, 0, max_threads_option));
}

/// parse_threads_option, then sets the default pool to it; returns the thread count in use.
inline std::size_t apply_threads_option(const Args& args) {
    prodeb::set_num_threads(parse_threads_option(args));
    return prodeb::num_threads();
}

/// Adds --precision to a set of option names.
inline std::set<std::string> with_precision_option(std::set<std::string> own) {
    own.insert("precision");
    return own;
}

/// The usage lines of --precision, their text starting at `column`.
inline std::string precision_option_help(std::size_t column) {
    return option_line("--precision P", "the network's arithmetic: fp32, int8 or auto (default fp32; int8 runs its inner", column) +
           option_line("", "convolutions in int8 and needs AVX-512 VNNI; auto: int8 where the CPU has it)", column);
}

/// A --precision name (fp32, int8, auto); UsageError otherwise. Only reads it.
inline prodeb::nn::PrecisionRequest parse_precision_name(const std::string& name, const std::string& option) {
    try {
        return prodeb::nn::parse_precision(name);
    } catch (const std::invalid_argument& e) {
        throw UsageError("option --" + option + ": " + e.what());
    }
}
inline prodeb::nn::PrecisionRequest parse_precision_option(const Args& args) {
    return parse_precision_name(args.get("precision").value_or("fp32"), "precision");
}

/// `path`'s extension, lower-cased, must be one write_image writes for a grey image (.png, .pgm,
/// .pfm); UsageError naming `option` otherwise. Returns the extension.
inline std::string require_image_extension(const std::string& path, const std::string& option) {
    try {
        (void)prodeb::io_detail::format_for_path(path, false);
    } catch (const std::invalid_argument& e) {
        throw UsageError("option --" + option + ": " + bare(e));
    }
    return prodeb::lower_extension(path);
}

/// `path` must end in `ext` (lower-case, e.g. ".pfm"; compared case-insensitively); UsageError
/// `option --<option>: <why>` otherwise.
inline void require_extension(const std::string& path, const std::string& ext, const std::string& option, const std::string& why) {
    if (prodeb::lower_extension(path) != ext) throw UsageError("option --" + option + ": " + why);
}

}  // namespace prodeb_cli
