// prodeb CLI — the installed data directory (<prefix>/share/prodeb), found from the executable's
// own location so that an installed tool works from any directory and under any prefix.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <system_error>

#ifndef PRODEB_DATADIR_RELATIVE
#define PRODEB_DATADIR_RELATIVE "share/prodeb"  // CMake passes CMAKE_INSTALL_DATADIR + "/prodeb"
#endif

namespace prodeb_cli {

/// <directory of the running executable>/../share/prodeb when that directory exists (an installed
/// tool); nullopt otherwise (a tool run from its build tree).
inline std::optional<std::filesystem::path> installed_data_dir() {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::canonical("/proc/self/exe", ec);
    if (ec) return std::nullopt;
    const std::filesystem::path dir = exe.parent_path().parent_path() / PRODEB_DATADIR_RELATIVE;
    if (!std::filesystem::is_directory(dir, ec)) return std::nullopt;
    return dir;
}

/// A --model value as a path: as given when that file exists or the value has a '/' (a path, not a
/// name); otherwise, for a bare name ("prodebnet_default" or "prodebnet_default.pdnm"), the installed
/// model of that name when there is one. Anything else is returned unchanged (the loader then
/// reports the missing file under the name the user gave).
inline std::string resolve_model_path(const std::string& value) {
    std::error_code ec;
    if (std::filesystem::exists(value, ec) || value.find('/') != std::string::npos) return value;
    if (const auto dir = installed_data_dir()) {
        for (const std::string& name : {value, value + ".pdnm"}) {
            const std::filesystem::path p = *dir / name;
            if (std::filesystem::is_regular_file(p, ec)) return p.string();
        }
    }
    return value;
}

}  // namespace prodeb_cli
