// SPDX-License-Identifier: MIT
// prodeb — saving and loading a network's parameters (layer-level serialisation).
//
// Stream format (little-endian): for every parameter tensor in for_each_parameter order:
// u32 name length, name bytes, 4 × u64 shape, u64 element count, float32 values. The model
// file of docs/design.md §9 (magic, version, checksum, test vector) wraps this stream.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/layer.hpp"

#include <bit>
#include <cstdint>
#include <cstring>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

namespace detail {
static_assert(std::endian::native == std::endian::little, "prodeb: serialisation assumes a little-endian machine");
inline void write_u64(std::ostream& os, std::uint64_t v) { os.write(reinterpret_cast<const char*>(&v), 8); }
inline std::uint64_t read_u64(std::istream& is, const std::string& what) {
    std::uint64_t v = 0;
    if (!is.read(reinterpret_cast<char*>(&v), 8)) throw std::runtime_error("prodeb: truncated parameter stream (reading " + what + ")");
    return v;
}
}  // namespace detail

template <class Net>
void save_parameters(Net& net, std::ostream& os) {
    net.for_each_parameter([&](ParameterRef<typename Net::scalar> p) {
        const std::uint32_t n = static_cast<std::uint32_t>(p.name.size());
        os.write(reinterpret_cast<const char*>(&n), 4);
        os.write(p.name.data(), n);
        for (std::size_t s : p.shape) detail::write_u64(os, s);
        detail::write_u64(os, p.values.size());
        for (auto v : p.values) {
            const float f = static_cast<float>(v);
            os.write(reinterpret_cast<const char*>(&f), 4);
        }
    });
    if (!os) throw std::runtime_error("prodeb: writing parameters failed");
}

/// Loads parameters saved by save_parameters into a network of the same type; any mismatch
/// of name, shape or size is an error naming the tensor.
template <class Net>
void load_parameters(Net& net, std::istream& is) {
    net.for_each_parameter([&](ParameterRef<typename Net::scalar> p) {
        std::uint32_t n = 0;
        if (!is.read(reinterpret_cast<char*>(&n), 4)) throw std::runtime_error("prodeb: truncated parameter stream before " + p.name);
        if (n > 4096) throw std::runtime_error("prodeb: corrupt parameter stream (name length " + std::to_string(n) + ")");
        std::string name(n, '\0');
        if (!is.read(name.data(), n)) throw std::runtime_error("prodeb: truncated parameter stream in a name");
        if (name != p.name) throw std::runtime_error("prodeb: parameter stream has '" + name + "' where '" + p.name + "' was expected");
        for (std::size_t k = 0; k < 4; ++k) {
            const std::uint64_t s = detail::read_u64(is, name + " shape");
            if (s != p.shape[k])
                throw std::runtime_error("prodeb: parameter " + name + ": dimension " + std::to_string(k) + " is " + std::to_string(s) +
                                         ", expected " + std::to_string(p.shape[k]));
        }
        const std::uint64_t count = detail::read_u64(is, name + " size");
        if (count != p.values.size())
            throw std::runtime_error("prodeb: parameter " + name + " has " + std::to_string(count) + " values, expected " +
                                     std::to_string(p.values.size()));
        std::vector<float> buf(count);
        if (!is.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(count * 4)))
            throw std::runtime_error("prodeb: truncated parameter stream in " + name);
        for (std::size_t i = 0; i < count; ++i) p.values[i] = static_cast<typename Net::scalar>(buf[i]);
    });
    net.prepare();
}

}  // namespace nn
PRODEB_END_NAMESPACE
