// SPDX-License-Identifier: MIT
// libFuzzer harness: ProDebNet model files. The file's FNV-1a checksum would stop almost every
// mutation at "checksum mismatch", so the harness walks the layout (model_file.hpp) and writes the
// right checksum into the mutated bytes first: the parser's later checks and the test vector run
// are reached too. A file the walk cannot follow is given to the loader unchanged.
#include "prodeb/prodebnet/model.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <optional>
#include <span>
#include <vector>

namespace {
// The offset of the checksum, or nullopt when the layout before it cannot be followed.
std::optional<std::size_t> checksum_offset(const std::vector<unsigned char>& b) {
    std::size_t pos = 8;  // magic
    auto u32 = [&](std::uint32_t& v) {
        if (b.size() - pos < 4 || pos > b.size()) return false;
        std::memcpy(&v, b.data() + pos, 4);
        pos += 4;
        return true;
    };
    auto skip = [&](std::uint64_t n) {
        if (pos > b.size() || n > b.size() - pos) return false;
        pos += static_cast<std::size_t>(n);
        return true;
    };
    std::uint32_t version, name_len, width, count;
    if (b.size() < 8 || !u32(version) || !u32(name_len) || !skip(name_len) || !u32(width) || !u32(count)) return std::nullopt;
    for (std::uint32_t t = 0; t < count; ++t) {
        std::uint32_t len, rank, dim;
        std::uint64_t n;
        if (!u32(len) || !skip(len) || !u32(rank) || rank > 8) return std::nullopt;
        for (std::uint32_t d = 0; d < rank; ++d)
            if (!u32(dim)) return std::nullopt;
        if (b.size() - pos < 8 || pos > b.size()) return std::nullopt;
        std::memcpy(&n, b.data() + pos, 8);
        pos += 8;
        if (n > (std::uint64_t(1) << 40) || !skip(4 * n)) return std::nullopt;
    }
    if (b.size() - pos < 8 || pos > b.size()) return std::nullopt;
    return pos;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<unsigned char> b(data, data + size);
    if (const std::optional<std::size_t> at = checksum_offset(b)) {
        const std::uint64_t sum = prodeb::prodebnet::fnv1a64(std::span<const unsigned char>(b.data(), *at));
        std::memcpy(b.data() + *at, &sum, 8);
    }
    try {
        (void)prodeb::prodebnet::Model::load(b, "fuzz");
    } catch (const std::exception&) {
    }
    return 0;
}
