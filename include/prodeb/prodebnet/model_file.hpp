// prodeb — ProDebNet model files (DESIGN §9), from a file or from memory.
//
// Little-endian layout:
//   "PRODEBNM"            8 bytes magic
//   u32 version           (1)
//   u32 name length, name ("prodebnet")
//   u32 width C
//   u32 tensor count
//   per parameter tensor: u32 name length, name, u32 rank (4), 4 × u32 shape, u64 count,
//                         count × float32
//   u64 checksum          FNV-1a 64 of every byte before it
//   test vector:          u32 h, u32 w, f32 tolerance, h·w f32 T, h·w f32 R, h·w f32 expected P
// Loading checks, in order, and names what is wrong: magic, version, name, width, every
// tensor's name/shape/size, the checksum, then runs the test vector through the network.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/file_io.hpp"
#include "prodeb/nn/layer.hpp"
#include "prodeb/prodebnet/network.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

inline constexpr char model_magic[8] = {'P', 'R', 'O', 'D', 'E', 'B', 'N', 'M'};
inline constexpr std::uint32_t model_version = 1;
inline constexpr const char* model_name = "prodebnet";
inline constexpr std::size_t test_vector_size = 16;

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
    std::string str(const char* what, std::size_t max = 256) {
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
}  // namespace detail

/// Width C of a model in memory (reads only the header; validates magic/version/name).
inline std::size_t model_width(std::span<const unsigned char> bytes, const std::string& source = "(memory)") {
    detail::Reader r{bytes, 0, source};
    char magic[8];
    r.raw(magic, 8, "magic");
    if (std::memcmp(magic, model_magic, 8) != 0) r.fail("not a prodeb model file (bad magic)");
    const std::uint32_t v = r.u32("version");
    if (v != model_version) r.fail("unsupported format version " + std::to_string(v) + " (this build reads version " + std::to_string(model_version) + ")");
    const std::string name = r.str("network name");
    if (name != model_name) r.fail("network is '" + name + "', expected '" + model_name + "'");
    return r.u32("width");
}

/// Serialises a deployment or training network (the T̂ head, if any, is not stored).
template <class Net>
std::vector<unsigned char> model_bytes(Net& net) {
    constexpr std::size_t C = Net::width;
    ProDebNet<C> deploy;
    std::vector<nn::ParameterRef<float>> dst;
    deploy.for_each_parameter([&](nn::ParameterRef<float> p) { dst.push_back(p); });
    std::size_t k = 0;
    net.for_each_parameter([&](nn::ParameterRef<typename Net::scalar> p) {
        if (k < dst.size() && p.name == dst[k].name) {
            for (std::size_t i = 0; i < p.values.size(); ++i) dst[k].values[i] = static_cast<float>(p.values[i]);
            ++k;
        }
    });
    if (k != dst.size()) throw std::logic_error("prodeb: network parameters do not match ProDebNet");
    detail::Writer w;
    w.raw(model_magic, 8);
    w.u32(model_version);
    w.str(model_name);
    w.u32(static_cast<std::uint32_t>(C));
    w.u32(static_cast<std::uint32_t>(dst.size()));
    for (const auto& p : dst) {
        w.str(p.name);
        w.u32(4);
        for (std::size_t s : p.shape) w.u32(static_cast<std::uint32_t>(s));
        w.u64(p.values.size());
        for (float v : p.values) w.f32(v);
    }
    w.u64(fnv1a64(w.bytes));
    Tensor<1> t, r;
    detail::test_inputs(t, r);
    Tensor<1> p(t.extent());
    deploy.forward(t.cview(), r.cview(), p.view());
    w.u32(test_vector_size);
    w.u32(test_vector_size);
    w.f32(1e-4f);
    for (const Tensor<1>* img : {&t, &r, &p})
        for (std::size_t y = 0; y < test_vector_size; ++y)
            for (std::size_t x = 0; x < test_vector_size; ++x) w.f32((*img)(0, y, x));
    return w.bytes;
}

/// Loads a model of width C from memory into `net` (a ProDebNet<C> or ProDebNetTraining<C>;
/// the T̂ head of a training network is left as it is).
template <class Net>
void load_model(Net& net, std::span<const unsigned char> bytes, const std::string& source = "(memory)") {
    constexpr std::size_t C = Net::width;
    const std::size_t width = model_width(bytes, source);
    detail::Reader r{bytes, 0, source};
    if (width != C) r.fail("has width " + std::to_string(width) + ", expected " + std::to_string(C));
    r.pos = 8 + 4 + 4 + std::strlen(model_name) + 4;
    ProDebNet<C> deploy;
    std::vector<nn::ParameterRef<float>> dst;
    deploy.for_each_parameter([&](nn::ParameterRef<float> p) { dst.push_back(p); });
    const std::uint32_t count = r.u32("tensor count");
    if (count != dst.size()) r.fail("has " + std::to_string(count) + " parameter tensors, expected " + std::to_string(dst.size()));
    for (auto& p : dst) {
        const std::string name = r.str("tensor name");
        if (name != p.name) r.fail("tensor '" + name + "' found where '" + p.name + "' was expected");
        if (r.u32("rank") != 4) r.fail("tensor " + name + " has a rank other than 4");
        for (std::size_t d = 0; d < 4; ++d) {
            const std::uint32_t s = r.u32("shape");
            if (s != p.shape[d])
                r.fail("tensor " + name + " dimension " + std::to_string(d) + " is " + std::to_string(s) + ", expected " + std::to_string(p.shape[d]));
        }
        const std::uint64_t n = r.u64("size");
        if (n != p.values.size()) r.fail("tensor " + name + " has " + std::to_string(n) + " values, expected " + std::to_string(p.values.size()));
        r.need(n * 4, "tensor data");
        std::memcpy(p.values.data(), bytes.data() + r.pos, n * 4);
        r.pos += n * 4;
        for (float v : p.values)
            if (!std::isfinite(v)) r.fail("tensor " + name + " holds a non-finite value");
    }
    const std::size_t body = r.pos;
    const std::uint64_t sum = r.u64("checksum");
    if (sum != fnv1a64(bytes.subspan(0, body))) r.fail("checksum mismatch (the file is corrupt)");
    const std::uint32_t th = r.u32("test vector height"), tw = r.u32("test vector width");
    if (th != test_vector_size || tw != test_vector_size) r.fail("test vector has an unexpected size");
    const float tol = r.f32("test vector tolerance");
    if (!(tol > 0 && tol < 1)) r.fail("test vector tolerance is invalid");
    Tensor<1> t(th, tw), o(th, tw), expected(th, tw);
    for (Tensor<1>* img : {&t, &o, &expected})
        for (std::size_t y = 0; y < th; ++y)
            for (std::size_t x = 0; x < tw; ++x) (*img)(0, y, x) = r.f32("test vector");
    if (r.pos != bytes.size()) r.fail("has " + std::to_string(bytes.size() - r.pos) + " unexpected trailing bytes");
    Tensor<1> p(t.extent());
    deploy.forward(t.cview(), o.cview(), p.view());
    const double err = max_abs_diff(p.cview(), expected.cview());
    if (!(err <= tol)) r.fail("test vector mismatch (max error " + std::to_string(err) + " > " + std::to_string(tol) + ")");
    // Copy into the destination network (same names, in order).
    std::size_t k = 0;
    net.for_each_parameter([&](nn::ParameterRef<typename Net::scalar> p2) {
        if (k < dst.size() && p2.name == dst[k].name) {
            for (std::size_t i = 0; i < p2.values.size(); ++i) p2.values[i] = static_cast<typename Net::scalar>(dst[k].values[i]);
            ++k;
        }
    });
}

inline std::vector<unsigned char> read_model_file(const std::string& path) {
    return io_detail::read_file_bytes(path, std::uint64_t(1) << 32);
}

template <class Net>
void save_model(Net& net, const std::string& path) {
    const auto bytes = model_bytes(net);
    io_detail::write_file_atomic(path, bytes);
}

}  // namespace prodebnet
PRODEB_END_NAMESPACE
