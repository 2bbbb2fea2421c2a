// SPDX-License-Identifier: MIT
// prodeb — the size bounds of ProDebNet model files: the fixed ones of the format and the
// parameter limit a reader applies (ModelLimits), so that a file claiming more is refused
// before anything of that size is allocated or read.
#pragma once

#include "prodeb/config.hpp"

#include <cstddef>
#include <cstdint>
#include <limits>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

inline constexpr std::size_t test_vector_size = 16;      // side of the embedded test vector's images
inline constexpr std::uint32_t max_model_tensors = 4096;  // tensor records a file may hold
inline constexpr std::size_t max_tensor_name = 256;       // bytes of a tensor's name

/// What model loading accepts. The parameter count a file claims is checked against it before
/// the tensor data is read (the file is only ever read as a whole within the derived size, so
/// nothing larger is allocated either); a file beyond it is an error that names the limit.
struct ModelLimits {
    /// Largest number of parameters of all tensors together (default 2^26: 256 MiB of float32;
    /// ProDebNet at C=64 has about 5.5 million).
    std::uint64_t max_parameters = std::uint64_t(1) << 26;
};

/// The largest model file within `l`: the parameters, plus every tensor record's header, the
/// file header and the test vector.
inline std::uint64_t max_model_file_bytes(const ModelLimits& l) {
    const std::uint64_t overhead = std::uint64_t(max_model_tensors) * (4 + max_tensor_name + 4 + 16 + 8) + 4096 +
                                   3 * test_vector_size * test_vector_size * 4;
    if (l.max_parameters > (std::numeric_limits<std::uint64_t>::max() - overhead) / 4) return std::numeric_limits<std::uint64_t>::max();
    return l.max_parameters * 4 + overhead;
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
