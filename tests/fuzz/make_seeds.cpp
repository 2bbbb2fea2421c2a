// SPDX-License-Identifier: MIT
// Writes the seed inputs of the fuzz harnesses that are too large to commit: a C=8 model file
// (fuzz_model) and a C=8 training checkpoint without its checksum (fuzz_checkpoint).
//     make_seeds OUT_DIR        (writes OUT_DIR/model/c8.pdnm and OUT_DIR/checkpoint/c8.ckpt)
#include "prodeb/io/file_io.hpp"
#include "prodeb/prodebnet/model_file.hpp"
#include "prodeb/prodebnet/trainer.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <vector>

namespace {
void write(const std::filesystem::path& path, const std::vector<unsigned char>& bytes) {
    std::filesystem::create_directories(path.parent_path());
    prodeb::io_detail::write_file_atomic(path.string(), bytes);
}
}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
        return 2;
    }
    try {
        const std::filesystem::path out = argv[1];
        prodeb::prodebnet::ProDebNet<8> net;
        prodeb::nn::he_initialise(net, 1);
        write(out / "model" / "c8.pdnm", prodeb::prodebnet::model_bytes(net));
        prodeb::prodebnet::Trainer<8> trainer;
        std::vector<unsigned char> ck = trainer.checkpoint_bytes();
        ck.resize(ck.size() - 8);  // the harness appends the checksum itself
        write(out / "checkpoint" / "c8.ckpt", ck);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
