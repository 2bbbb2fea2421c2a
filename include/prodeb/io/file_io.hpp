// SPDX-License-Identifier: MIT
// prodeb — whole files as bytes: bounded reading, and atomic writing.
//
// Writing goes to a fresh temporary file in the destination's directory, which is flushed
// to disk and then renamed over the destination, so a reader (or a crash) never sees a
// half-written output: either the old file or the complete new one exists.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/io_error.hpp"

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>  // fsync, getpid
#define PRODEB_IO_POSIX 1
#endif

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

struct FileCloser {
    void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

/// Reads the whole file. More than max_bytes is an error (so a huge or endless file such as
/// a device cannot exhaust memory or hang the reader); `within` names what that bound is for
/// ("an image within the pixel limit (max_pixels)").
inline std::vector<unsigned char> read_file_bytes(const std::string& path, std::uint64_t max_bytes, const char* within) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::is_directory(path, ec)) fail(path, "is a directory, not an image file");
    errno = 0;
    FilePtr f(std::fopen(path.c_str(), "rb"));
    if (!f) fail(path, std::string("cannot open: ") + (errno ? std::strerror(errno) : "unknown error"));
    std::vector<unsigned char> out;
    if (fs::is_regular_file(path, ec)) {
        const std::uintmax_t size = fs::file_size(path, ec);
        if (!ec) {
            if (size > max_bytes)
                fail(path, "file is " + std::to_string(size) + " bytes, more than " + within + " can need (" + std::to_string(max_bytes) + ")");
            out.resize(static_cast<std::size_t>(size));  // read in one go; the loop below sees EOF
            out.resize(std::fread(out.data(), 1, out.size(), f.get()));
            if (std::ferror(f.get())) fail(path, std::string("read error: ") + std::strerror(errno));
        }
    }
    constexpr std::size_t chunk = std::size_t(1) << 16;
    for (;;) {  // files of unknown size (pipes, devices), or a file that grew meanwhile
        const std::size_t old = out.size();
        out.resize(old + chunk);
        const std::size_t n = std::fread(out.data() + old, 1, chunk, f.get());
        out.resize(old + n);
        if (out.size() > max_bytes)
            fail(path, std::string("file is larger than ") + within + " can need (" + std::to_string(max_bytes) + " bytes)");
        if (n < chunk) {
            if (std::ferror(f.get())) fail(path, std::string("read error: ") + std::strerror(errno));
            break;
        }
    }
    return out;
}

/// Process-wide counter that makes temporary names unique between threads.
inline std::atomic<unsigned long long>& temp_counter() {
    static std::atomic<unsigned long long> n{0};
    return n;
}

/// Writes `bytes` to `path` atomically (temporary file + flush + rename). On any failure the
/// temporary file is removed, the destination is left as it was, and std::runtime_error
/// names the destination and the problem.
inline void write_file_atomic(const std::string& path, std::span<const unsigned char> bytes) {
    namespace fs = std::filesystem;
    const fs::path dst(path);
    const std::string base = dst.filename().string();
    if (base.empty() || base == "." || base == "..") fail(path, "cannot write: not a file name");
    const fs::path dir = dst.parent_path();
#if defined(PRODEB_IO_POSIX)
    const std::string pid = std::to_string(static_cast<long long>(::getpid()));
#else
    const std::string pid = "0";
#endif
    // Leading dot: hidden; the base name is shortened so the name stays within NAME_MAX.
    const std::string stem = "." + base.substr(0, 160) + ".prodeb-tmp-" + pid + "-";
    fs::path tmp;
    FilePtr f;
    for (int attempt = 0; attempt < 100 && !f; ++attempt) {
        tmp = dir / (stem + std::to_string(temp_counter().fetch_add(1)));
        errno = 0;
        f.reset(std::fopen(tmp.string().c_str(), "wbx"));  // "x": exclusive create, never reuse a file
        if (!f && errno != EEXIST)
            fail(path, "cannot write: cannot create a temporary file in '" + (dir.empty() ? std::string(".") : dir.string()) +
                           "': " + (errno ? std::strerror(errno) : "unknown error"));
    }
    if (!f) fail(path, "cannot write: no unused temporary file name");

    auto abandon = [&](const std::string& problem) {
        f.reset();
        std::error_code ec;
        fs::remove(tmp, ec);
        fail(path, "cannot write: " + problem);
    };
    errno = 0;
    if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f.get()) != bytes.size())
        abandon(errno ? std::strerror(errno) : "short write");
    if (std::fflush(f.get()) != 0) abandon(std::strerror(errno));
#if defined(PRODEB_IO_POSIX)
    if (::fsync(::fileno(f.get())) != 0) abandon(std::string("fsync failed: ") + std::strerror(errno));
#endif
    if (std::fclose(f.release()) != 0) abandon(std::strerror(errno));
    std::error_code ec;
    fs::rename(tmp, dst, ec);
    if (ec) abandon("cannot rename the temporary file into place: " + ec.message());
}

}  // namespace io_detail
PRODEB_END_NAMESPACE
