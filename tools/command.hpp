// prodeb CLI — subcommand registry and a small, strict argument parser.
//
// Each subcommand lives in its own tools/cmd_<name>.cpp and registers itself with a static
// `Registrar`. Usage errors throw UsageError (exit code 2); anything else thrown is a runtime
// error (exit code 1).
#pragma once

#include <cstdlib>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace prodeb_cli {

struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// Parsed `--name value` options and `--flag` switches; rejects anything not declared.
class Args {
public:
    /// `valued`: options that take a value; `flags`: switches without one; `positional`: how
    /// many bare words are allowed.
    Args(const std::vector<std::string>& argv, const std::set<std::string>& valued, const std::set<std::string>& flags,
         std::size_t positional = 0) {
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
    /// A finite number; `lo`/`hi` bound it (inclusive); out of range is a usage error.
    double number(const std::string& name, double fallback, double lo = -1e300, double hi = 1e300) const {
        auto v = get(name);
        if (!v) return fallback;
        char* end = nullptr;
        const double d = std::strtod(v->c_str(), &end);
        if (v->empty() || end != v->c_str() + v->size() || !(d == d) || d < lo || d > hi)
            throw UsageError("option --" + name + ": '" + *v + "' is not a number in [" + fmt(lo) + ", " + fmt(hi) + "]");
        return d;
    }
    /// A non-negative integer in [lo, hi].
    long long integer(const std::string& name, long long fallback, long long lo, long long hi) const {
        auto v = get(name);
        if (!v) return fallback;
        char* end = nullptr;
        const long long d = std::strtoll(v->c_str(), &end, 10);
        if (v->empty() || end != v->c_str() + v->size() || d < lo || d > hi)
            throw UsageError("option --" + name + ": '" + *v + "' is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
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
};

inline std::map<std::string, Command>& registry() {
    static std::map<std::string, Command> r;
    return r;
}

struct Registrar {
    explicit Registrar(Command c) { registry()[c.name] = std::move(c); }
};

}  // namespace prodeb_cli
