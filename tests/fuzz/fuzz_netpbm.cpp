// SPDX-License-Identifier: MIT
// libFuzzer harness: prodeb's own PGM/PPM (P5, P6; other variants are refused) and PFM (Pf, PF) parsers, called
// directly (the image harness reaches them only through format detection), with their rasters
// converted to images so that every sample the header promises is read.
#include "prodeb/io/image_io.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace prodeb::io_detail;
    const std::span<const unsigned char> bytes(data, size);
    const prodeb::ReadOptions limits{std::size_t(1) << 16};  // larger claims must fail before allocating
    for (int which = 0; which < 2; ++which) {
        try {
            const Raster r = which == 0 ? decode_pnm(bytes, "fuzz", limits) : decode_pfm(bytes, "fuzz", limits);
            (void)raster_to_rgb(r, unit_scale(r), "fuzz");
        } catch (const std::exception&) {
        }
    }
    return 0;
}
