// SPDX-License-Identifier: MIT
// libFuzzer harness: training checkpoints (a C=8 trainer). The input is a checkpoint without its
// trailing FNV-1a checksum; the harness appends the right one, so mutations reach the parameter and
// optimiser-state readers instead of stopping at "checksum mismatch".
#include "prodeb/prodebnet/trainer.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <span>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static prodeb::prodebnet::Trainer<8> trainer;  // built once: loading replaces its state or throws
    std::vector<unsigned char> b(data, data + size);
    const std::uint64_t sum = prodeb::prodebnet::fnv1a64(b);
    const auto* p = reinterpret_cast<const unsigned char*>(&sum);
    b.insert(b.end(), p, p + 8);
    try {
        trainer.load_checkpoint(b, "fuzz");
    } catch (const std::exception&) {
    }
    return 0;
}
