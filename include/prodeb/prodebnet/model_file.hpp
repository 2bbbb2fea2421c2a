// SPDX-License-Identifier: MIT
// prodeb — ProDebNet model files (docs/design.md §9), from a file or from memory.
//
// Little-endian layout:
//   "PRODEBNM"            8 bytes magic
//   u32 version           3 (versions 1 and 2 are read as well)
//   u32 name length, name ("prodebnet")
//   u32 width C
//   u32 tensor count
//   per parameter tensor: u32 name length, name, u32 rank (4), 4 × u32 shape, u64 count,
//                         count × float32
//   u64 checksum          FNV-1a 64 of every byte before it
//   test vector:          u32 h, u32 w, f32 tolerance, h·w f32 T, h·w f32 R, h·w f32 expected P
// Version 2 writes the tensors in the network's visiting order (m1, s1, …, m12, s12,
// p_head); version 1 wrote s1 … s12, m1 … m12, p_head. The byte layout is the same and the
// reader matches tensors by name, so both load. Version 3 may add, after the parameters, an
// int8 calibration (nn/int8_calibration.hpp) as two tensors per calibrated layer L:
// "L.int8_input_max" and "L.int8_input_mean", shape In × 1 × 1 × 1 (a file without them runs
// int8 with scales measured per call). Loading checks, in order, and names what is
// wrong: magic, version, name, width, every tensor's name/shape/size (unknown, repeated or
// missing names included), the checksum, then runs the test vector through the network.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/file_io.hpp"
#include "prodeb/nn/int8_calibration.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/prodebnet/model_limits.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

inline constexpr char model_magic[8] = {'P', 'R', 'O', 'D', 'E', 'B', 'N', 'M'};
inline constexpr std::uint32_t model_version = 3;
/// The first version that may hold an int8 calibration.
inline constexpr std::uint32_t calibrated_model_version = 3;
/// Tensor-name suffixes of a layer's int8 calibration (version 3).
inline constexpr const char* int8_max_suffix = ".int8_input_max";
inline constexpr const char* int8_mean_suffix = ".int8_input_mean";
inline constexpr std::uint32_t oldest_model_version = 1;
inline constexpr const char* model_name = "prodebnet";
inline std::uint64_t fnv1a64(std::span<const unsigned char> bytes) {
    std::uint64_t h = 0xcbf29ce484222325ull;
    for (unsigned char b : bytes) {
        h ^= b;
        h *= 0x100000001b3ull;
    }
    return h;
}

namespace detail {
struct Writer {
    std::vector<unsigned char> bytes;
    void raw(const void* p, std::size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        bytes.insert(bytes.end(), c, c + n);
    }
    void u32(std::uint32_t v) { raw(&v, 4); }
    void u64(std::uint64_t v) { raw(&v, 8); }
    void f32(float v) { raw(&v, 4); }
    void str(const std::string& s) { u32(static_cast<std::uint32_t>(s.size())); raw(s.data(), s.size()); }
};
struct Reader {
    std::span<const unsigned char> b;
    std::size_t pos = 0;
    std::string source;
    [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error("prodeb: model " + source + ": " + what); }
    void need(std::size_t n, const char* what) const {
        if (b.size() - pos < n) fail(std::string("truncated (while reading ") + what + ")");
    }
    void raw(void* p, std::size_t n, const char* what) { need(n, what); std::memcpy(p, b.data() + pos, n); pos += n; }
    std::uint32_t u32(const char* what) { std::uint32_t v; raw(&v, 4, what); return v; }
    std::uint64_t u64(const char* what) { std::uint64_t v; raw(&v, 8, what); return v; }
    float f32(const char* what) { float v; raw(&v, 4, what); return v; }
    std::string str(const char* what, std::size_t max = max_tensor_name) {
        const std::uint32_t n = u32(what);
        if (n > max) fail(std::string("corrupt ") + what + " (length " + std::to_string(n) + ")");
        need(n, what);
        std::string s(reinterpret_cast<const char*>(b.data() + pos), n);
        pos += n;
        return s;
    }
};
/// Deterministic inputs of the embedded test vector.
inline void test_inputs(Tensor<1>& t, Tensor<1>& r) {
    t.resize({test_vector_size, test_vector_size});
    r.resize({test_vector_size, test_vector_size});
    for (std::size_t y = 0; y < test_vector_size; ++y)
        for (std::size_t x = 0; x < test_vector_size; ++x) {
            t(0, y, x) = 0.5f + 0.45f * float(std::sin(0.7 * double(x) + 0.3 * double(y)));
            r(0, y, x) = 0.8f * t(0, y, x) + 0.05f * float((x * 7 + y * 3) % 5) / 5.0f;
        }
}
/// P̂ of a deployment network for target t and observation r (the test vector's check).
template <class Net>
Tensor<1> run_on(const Net& net, const Tensor<1>& t, const Tensor<1>& r) {
    Tensor<2> x(t.extent());
    copy<1, float>(r.cview(), x.view().template channels_view<0, 1>());
    copy<1, float>(t.cview(), x.view().template channels_view<1, 1>());
    Tensor<1> p(t.extent());
    nn::Context<float> ctx;
    net.forward(x.cview(), p.view(), ctx);
    return p;
}
}  // namespace detail

/// One parameter tensor as stored in a model file.
struct StoredTensor {
    std::uint32_t shape[4] = {1, 1, 1, 1};
    std::span<const unsigned char> data;  // count × float32, little-endian
};

/// A model file checked for structure and checksum (not yet against a network).
struct ModelFileContents {
    std::uint32_t version = 0;
    std::size_t width = 0;
    std::map<std::string, StoredTensor> tensors;
    float tolerance = 0;
    Tensor<1> test_target, test_observed, test_expected;
    std::string source;
    [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error("prodeb: model " + source + ": " + what); }
};

/// Width C of a model in memory (reads only the header; validates magic/version/name).
inline std::size_t model_width(std::span<const unsigned char> bytes, const std::string& source = "(memory)") {
    detail::Reader r{bytes, 0, source};
    char magic[8];
    r.raw(magic, 8, "magic");
    if (std::memcmp(magic, model_magic, 8) != 0) r.fail("not a prodeb model file (bad magic)");
    const std::uint32_t v = r.u32("version");
    if (v < oldest_model_version || v > model_version)
        r.fail("unsupported format version " + std::to_string(v) + " (this build reads versions " + std::to_string(oldest_model_version) +
               " to " + std::to_string(model_version) + ")");
    const std::string name = r.str("network name");
    if (name != model_name) r.fail("network is '" + name + "', expected '" + model_name + "'");
    return r.u32("width");
}

/// Parses and checks everything that does not need the network: header, tensor records,
/// checksum, test vector, no trailing bytes.
inline ModelFileContents parse_model(std::span<const unsigned char> bytes, const std::string& source = "(memory)",
                                     const ModelLimits& limits = {}) {
    if (limits.max_parameters == 0) throw std::invalid_argument("prodeb: ModelLimits::max_parameters must be positive");
    ModelFileContents m;
    m.source = source;
    m.width = model_width(bytes, source);
    detail::Reader r{bytes, 8, source};
    m.version = r.u32("version");
    (void)r.str("network name");
    (void)r.u32("width");
    const std::uint32_t count = r.u32("tensor count");
    if (count > max_model_tensors)
        r.fail("claims " + std::to_string(count) + " parameter tensors, more than the limit of " + std::to_string(max_model_tensors));
    std::uint64_t total = 0;  // parameters so far, at most limits.max_parameters
    for (std::uint32_t k = 0; k < count; ++k) {
        const std::string name = r.str("tensor name");
        if (r.u32("rank") != 4) r.fail("tensor " + name + " has a rank other than 4");
        StoredTensor t;
        // The shape's product, saturated: 4 × u32 can exceed 2^64.
        std::uint64_t elements = 1;
        for (auto& s : t.shape) {
            s = r.u32("shape");
            elements = s != 0 && elements > std::numeric_limits<std::uint64_t>::max() / s ? std::numeric_limits<std::uint64_t>::max()
                                                                                            : elements * s;
        }
        const std::uint64_t n = r.u64("size");
        if (elements > limits.max_parameters - total || n > limits.max_parameters - total)
            r.fail("tensor " + name + " claims " + std::to_string(std::max(n, elements)) + " parameters, more than the limit of " +
                   std::to_string(limits.max_parameters) + " parameters in all (max_parameters; " + std::to_string(total) +
                   " in the tensors before it)");
        if (n != elements) r.fail("tensor " + name + " has " + std::to_string(n) + " values for its shape of " + std::to_string(elements));
        total += n;
        if (n > (bytes.size() - r.pos) / 4) r.fail("truncated (while reading tensor data of " + name + ")");
        t.data = bytes.subspan(r.pos, n * 4);
        r.pos += n * 4;
        if (!m.tensors.emplace(name, t).second) r.fail("tensor '" + name + "' appears twice");
    }
    const std::size_t body = r.pos;
    const std::uint64_t sum = r.u64("checksum");
    if (sum != fnv1a64(bytes.subspan(0, body))) r.fail("checksum mismatch (the file is corrupt)");
    const std::uint32_t th = r.u32("test vector height"), tw = r.u32("test vector width");
    if (th != test_vector_size || tw != test_vector_size) r.fail("test vector has an unexpected size");
    m.tolerance = r.f32("test vector tolerance");
    if (!(m.tolerance > 0 && m.tolerance < 1)) r.fail("test vector tolerance is invalid");
    for (Tensor<1>* img : {&m.test_target, &m.test_observed, &m.test_expected}) {
        img->resize({th, tw});
        for (std::size_t y = 0; y < th; ++y)
            for (std::size_t x = 0; x < tw; ++x) (*img)(0, y, x) = r.f32("test vector");
    }
    if (r.pos != bytes.size()) r.fail("has " + std::to_string(bytes.size() - r.pos) + " unexpected trailing bytes");
    return m;
}

namespace detail {
inline bool ends_with(const std::string& s, const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}
inline bool is_calibration_name(const std::string& name) { return ends_with(name, int8_max_suffix) || ends_with(name, int8_mean_suffix); }
inline std::vector<float> stored_values(const StoredTensor& t) {
    std::vector<float> v(t.data.size() / 4);
    if (!v.empty()) std::memcpy(v.data(), t.data.data(), v.size() * 4);
    return v;
}
}  // namespace detail

/// The int8 calibration a checked file holds (version 3; empty otherwise), by layer name. Each
/// layer needs both of its tensors, shaped In × 1 × 1 × 1; the values are checked by nn::Int8Plan.
inline nn::Int8CalibrationTable stored_calibration(const ModelFileContents& m) {
    nn::Int8CalibrationTable table;
    if (m.version < calibrated_model_version) return table;
    for (const auto& [name, t] : m.tensors) {
        if (!detail::ends_with(name, int8_max_suffix)) continue;
        const std::string layer = name.substr(0, name.size() - std::strlen(int8_max_suffix));
        const auto mean = m.tensors.find(layer + int8_mean_suffix);
        if (mean == m.tensors.end()) m.fail("tensor '" + name + "' has no '" + layer + int8_mean_suffix + "' beside it");
        for (const StoredTensor* s : {&t, &mean->second})
            if (s->shape[1] != 1 || s->shape[2] != 1 || s->shape[3] != 1) m.fail("int8 calibration of '" + layer + "' is not shaped In x 1 x 1 x 1");
        table[layer] = nn::Int8Calibration{detail::stored_values(t), detail::stored_values(mean->second)};
    }
    for (const auto& entry : m.tensors)
        if (detail::ends_with(entry.first, int8_mean_suffix)) {
            const std::string layer = entry.first.substr(0, entry.first.size() - std::strlen(int8_mean_suffix));
            if (!table.count(layer)) m.fail("tensor '" + entry.first + "' has no '" + layer + int8_max_suffix + "' beside it");
        }
    return table;
}

/// Fills a deployment network from checked contents (every tensor by name, shapes checked)
/// and runs the test vector. The int8 calibration tensors of a version-3 file are not parameters
/// (stored_calibration reads them).
template <std::size_t C>
void fill_model(ProDebNet<C>& net, const ModelFileContents& m) {
    if (m.width != C) m.fail("has width " + std::to_string(m.width) + ", expected " + std::to_string(C));
    std::size_t used = 0;
    if (m.version >= calibrated_model_version)
        for (const auto& entry : m.tensors) used += detail::is_calibration_name(entry.first) ? 1 : 0;
    net.for_each_parameter([&](nn::ParameterRef<float> p) {
        const auto it = m.tensors.find(p.name);
        if (it == m.tensors.end()) m.fail("tensor '" + p.name + "' is missing");
        for (std::size_t d = 0; d < 4; ++d)
            if (it->second.shape[d] != p.shape[d])
                m.fail("tensor " + p.name + " dimension " + std::to_string(d) + " is " + std::to_string(it->second.shape[d]) + ", expected " +
                       std::to_string(p.shape[d]));
        std::memcpy(p.values.data(), it->second.data.data(), p.values.size() * 4);
        for (float v : p.values)
            if (!std::isfinite(v)) m.fail("tensor " + p.name + " holds a non-finite value");
        ++used;
    });
    if (used != m.tensors.size())
        for (const auto& entry : m.tensors) {
            const std::string& name = entry.first;
            bool known = m.version >= calibrated_model_version && detail::is_calibration_name(name);
            net.for_each_parameter([&](nn::ParameterRef<float> p) { known = known || p.name == name; });
            if (!known) m.fail("tensor '" + name + "' is not a parameter of ProDebNet");
        }
    net.prepare();
    const Tensor<1> p = detail::run_on(net, m.test_target, m.test_observed);
    const double err = max_abs_diff(p.cview(), m.test_expected.cview());
    if (!(err <= m.tolerance))
        m.fail("test vector mismatch (max error " + std::to_string(err) + " > " + std::to_string(m.tolerance) + ")");
}

/// Copies the parameters that `dst` and `src` share by name (T̂ head and scalar type may differ).
template <class Dst, class Src>
std::size_t copy_parameters_by_name(Dst& dst, Src& src) {
    std::map<std::string, nn::ParameterRef<typename Src::scalar>> from;
    src.for_each_parameter([&](nn::ParameterRef<typename Src::scalar> p) { from.emplace(p.name, p); });
    std::size_t copied = 0;
    dst.for_each_parameter([&](nn::ParameterRef<typename Dst::scalar> p) {
        const auto it = from.find(p.name);
        if (it == from.end() || it->second.values.size() != p.values.size()) return;
        for (std::size_t i = 0; i < p.values.size(); ++i) p.values[i] = static_cast<typename Dst::scalar>(it->second.values[i]);
        ++copied;
    });
    dst.prepare();
    return copied;
}

/// Serialises a deployment or training network of any scalar type (the T̂ head is not stored),
/// with an int8 calibration when one is given (nn::Int8Recorder::table; checked against the network).
template <class Net>
std::vector<unsigned char> model_bytes(Net& net, const nn::Int8CalibrationTable& calibration = {}) {
    constexpr std::size_t C = width_of<Net>;
    ProDebNet<C> deploy;
    const std::size_t copied = copy_parameters_by_name(deploy, net);
    std::size_t expected = 0;
    deploy.for_each_parameter([&](nn::ParameterRef<float>) { ++expected; });
    if (copied != expected) throw std::logic_error("prodeb: network parameters do not match ProDebNet");
    (void)nn::Int8Plan(deploy, calibration);  // every entry names a 3×3 convolution and fits it
    detail::Writer w;
    w.raw(model_magic, 8);
    w.u32(model_version);
    w.str(model_name);
    w.u32(static_cast<std::uint32_t>(C));
    w.u32(static_cast<std::uint32_t>(expected + 2 * calibration.size()));
    const auto tensor = [&](const std::string& name, const std::size_t* shape, std::span<const float> values) {
        w.str(name);
        w.u32(4);
        for (std::size_t d = 0; d < 4; ++d) w.u32(static_cast<std::uint32_t>(shape[d]));
        w.u64(values.size());
        for (float v : values) w.f32(v);
    };
    deploy.for_each_parameter([&](nn::ParameterRef<float> p) { tensor(p.name, p.shape, p.values); });
    for (const auto& [layer, c] : calibration) {
        const std::size_t shape[4] = {c.max.size(), 1, 1, 1};
        tensor(layer + int8_max_suffix, shape, c.max);
        tensor(layer + int8_mean_suffix, shape, c.mean);
    }
    deploy.prepare();
    w.u64(fnv1a64(w.bytes));
    Tensor<1> t, r;
    detail::test_inputs(t, r);
    const Tensor<1> p = detail::run_on(deploy, t, r);
    w.u32(test_vector_size);
    w.u32(test_vector_size);
    w.f32(1e-4f);
    for (const Tensor<1>* img : std::initializer_list<const Tensor<1>*>{&t, &r, &p})
        for (std::size_t y = 0; y < test_vector_size; ++y)
            for (std::size_t x = 0; x < test_vector_size; ++x) w.f32((*img)(0, y, x));
    return w.bytes;
}

/// Loads a model of width C from memory into `net` (a ProDebNet<C> or ProDebNetTraining<C>,
/// of any scalar type; the T̂ head of a training network is left as it is).
template <class Net>
void load_model(Net& net, std::span<const unsigned char> bytes, const std::string& source = "(memory)", const ModelLimits& limits = {}) {
    constexpr std::size_t C = width_of<Net>;
    const ModelFileContents m = parse_model(bytes, source, limits);
    ProDebNet<C> deploy;
    fill_model(deploy, m);
    copy_parameters_by_name(net, deploy);
}

/// A model file's bytes, at most max_model_file_bytes(limits).
inline std::vector<unsigned char> read_model_file(const std::string& path, const ModelLimits& limits = {}) {
    return io_detail::read_file_bytes(path, max_model_file_bytes(limits), "a model within the parameter limit (max_parameters)");
}

template <class Net>
void save_model(Net& net, const std::string& path, const nn::Int8CalibrationTable& calibration = {}) {
    const auto bytes = model_bytes(net, calibration);
    io_detail::write_file_atomic(path, bytes);
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
