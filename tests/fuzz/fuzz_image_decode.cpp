// SPDX-License-Identifier: MIT
// libFuzzer harness: every image format prodeb reads (PNG, JPEG, BMP through stb; PGM/PPM, PFM
// through prodeb's parsers), from memory, as grey, colour planes and a depth map. A decoding error
// is an exception naming the problem; anything else (a crash, a sanitizer report, a leak) is a bug.
#include "prodeb/io/image_io.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::span<const unsigned char> bytes(data, size);
    prodeb::ReadOptions o;
    o.max_pixels = std::size_t(1) << 16;  // larger claims must fail before allocating; small images keep it fast
    try {
        (void)prodeb::read_image_planes_from_memory(bytes, "fuzz", o);
    } catch (const std::exception&) {
    }
    try {
        (void)prodeb::read_depth_from_memory(bytes, "fuzz", o);
    } catch (const std::exception&) {
    }
    return 0;
}
