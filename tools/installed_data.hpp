// SPDX-License-Identifier: MIT
// prodeb CLI — the data directory (<prefix>/share/prodeb), found from the executable's own
// location so that an installed tool works from any directory and under any prefix. The build tree
// has the same layout (<build>/share/prodeb holds the shipped models; tools/CMakeLists.txt), so the
// tool finds its models by name there too.
#pragma once

#include <algorithm>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#ifndef PRODEB_DATADIR_RELATIVE
#define PRODEB_DATADIR_RELATIVE "share/prodeb"  // CMake passes CMAKE_INSTALL_DATADIR + "/prodeb"
#endif

namespace prodeb_cli {

/// <directory of the running executable>/../share/prodeb when that directory exists (an installed
/// tool, or one in its build tree); nullopt otherwise.
inline std::optional<std::filesystem::path> installed_data_dir() {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::canonical("/proc/self/exe", ec);
    if (ec) return std::nullopt;
    const std::filesystem::path dir = exe.parent_path().parent_path() / PRODEB_DATADIR_RELATIVE;
    if (!std::filesystem::is_directory(dir, ec)) return std::nullopt;
    return dir;
}

/// The model names (file names without .pdnm) in `dir`, sorted, comma-separated.
inline std::string model_names_in(const std::filesystem::path& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec))
        if (entry.path().extension() == ".pdnm") names.push_back(entry.path().stem().string());
    std::sort(names.begin(), names.end());
    std::string out;
    for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
    return out.empty() ? "none" : out;
}

/// A --model value as a path: as given when that file exists or the value has a '/' (a path, not a
/// name); otherwise, for a bare name ("prodebnet_default" or "prodebnet_default.pdnm"), the model of
/// that name in the data directory. A bare name found in neither place is a std::runtime_error that
/// says where it was looked for and which models there are.
inline std::string resolve_model_path(const std::string& value) {
    std::error_code ec;
    if (std::filesystem::exists(value, ec) || value.find('/') != std::string::npos) return value;
    const auto dir = installed_data_dir();
    if (dir) {
        for (const std::string& name : {value, value + ".pdnm"}) {
            const std::filesystem::path p = *dir / name;
            if (std::filesystem::is_regular_file(p, ec)) return p.string();
        }
    }
    throw std::runtime_error("--model '" + value + "': no such file, and " +
                             (dir ? "no model of that name in " + dir->string() + " (the models there: " + model_names_in(*dir) + ")"
                                  : std::string("this tool has no models folder (" PRODEB_DATADIR_RELATIVE " beside its bin/ folder) to look the name up in")));
}

}  // namespace prodeb_cli
