// SPDX-License-Identifier: MIT
// prodeb CLI — ProDebNet models: the embedded default or a file, loaded as a prodebnet::Model.
#pragma once

#include <prodeb/prodeb.hpp>
#include <prodeb/prodebnet/model.hpp>

#include "command.hpp"
#include "installed_data.hpp"

#include <cstddef>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

extern const unsigned char prodeb_default_model[];
extern const std::size_t prodeb_default_model_size;

namespace prodeb_cli {

struct ModelBytes {
    std::vector<unsigned char> owned;
    std::span<const unsigned char> bytes;
    std::string source;
};

/// The model file at `path` (a bare name is also looked up among the models of the data directory,
/// see resolve_model_path), or the embedded default when path is empty.
inline ModelBytes model_bytes_from(const std::optional<std::string>& path) {
    ModelBytes m;
    if (path) {
        m.source = resolve_model_path(*path);
        m.owned = prodeb::prodebnet::read_model_file(m.source, prodeb_cli::resource_limits().model);
        m.bytes = m.owned;
    } else {
        if (prodeb_default_model_size == 0)
            throw std::runtime_error("this build has no default model (models/prodebnet_default.pdnm was missing); pass --model FILE");
        m.bytes = std::span<const unsigned char>(prodeb_default_model, prodeb_default_model_size);
        m.source = "(built-in default model)";
    }
    return m;
}

/// The loaded (and checked) model; its width is read from the file.
inline prodeb::prodebnet::Model load_model(const ModelBytes& m) { return prodeb::prodebnet::Model::load(m.bytes, m.source, prodeb_cli::resource_limits().model); }

}  // namespace prodeb_cli
