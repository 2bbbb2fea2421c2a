// prodeb CLI — ProDebNet models: the embedded default, files, and the runtime width dispatch.
#pragma once

#include <prodeb/prodeb.hpp>
#include <prodeb/prodebnet/compensate.hpp>
#include <prodeb/prodebnet/model_file.hpp>

#include <cstddef>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

extern const unsigned char prodeb_default_model[];
extern const std::size_t prodeb_default_model_size;

namespace prodeb_cli {

/// Widths this build instantiates (DESIGN §2: 8, 16, 32, 64).
inline const std::vector<std::size_t>& supported_widths() {
    static const std::vector<std::size_t> w{8, 16, 32, 64};
    return w;
}

/// Calls f(std::integral_constant<std::size_t, C>{}) for the runtime width c.
template <class F>
decltype(auto) with_width(std::size_t c, F&& f) {
    switch (c) {
        case 8: return f(std::integral_constant<std::size_t, 8>{});
        case 16: return f(std::integral_constant<std::size_t, 16>{});
        case 32: return f(std::integral_constant<std::size_t, 32>{});
        case 64: return f(std::integral_constant<std::size_t, 64>{});
        default: throw std::invalid_argument("ProDebNet width " + std::to_string(c) + " is not built in (8, 16, 32, 64)");
    }
}

struct ModelBytes {
    std::vector<unsigned char> owned;
    std::span<const unsigned char> bytes;
    std::string source;
};

/// The model file at `path`, or the embedded default when path is empty.
inline ModelBytes model_bytes_from(const std::optional<std::string>& path) {
    ModelBytes m;
    if (path) {
        m.owned = prodeb::prodebnet::read_model_file(*path);
        m.bytes = m.owned;
        m.source = *path;
    } else {
        if (prodeb_default_model_size == 0)
            throw std::runtime_error("this build has no default model (models/prodebnet_default.pdnm was missing); pass --model FILE");
        m.bytes = std::span<const unsigned char>(prodeb_default_model, prodeb_default_model_size);
        m.source = "(built-in default model)";
    }
    return m;
}

/// P = ProDebNet(T, R) with the given model bytes (width read from the header).
inline prodeb::Image run_prodebnet(const ModelBytes& m, const prodeb::Image& target, const prodeb::Image& observed) {
    const std::size_t width = prodeb::prodebnet::model_width(m.bytes, m.source);
    return with_width(width, [&](auto c) {
        prodeb::prodebnet::ProDebNet<decltype(c)::value> net;
        prodeb::prodebnet::load_model(net, m.bytes, m.source);
        return prodeb::prodebnet::compensate(net, target, observed);
    });
}

}  // namespace prodeb_cli
