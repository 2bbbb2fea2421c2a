// Embedding prodeb in an application: the single header only, the model loaded from memory.
//
// The model bytes are linked into the program (here: the shipped default model, embedded at
// build time by scripts/embed_model.py); an application can equally map or download them.
// Without a shipped model the example serialises a freshly initialised network to memory,
// so the load-from-memory path runs either way.
#include <prodeb/prodeb.hpp>  // single_include/prodeb/prodeb.hpp: nothing else is needed

#include <chrono>
#include <cmath>
#include <cstdio>
#include <span>
#include <vector>

extern const unsigned char prodeb_default_model[];
extern const std::size_t prodeb_default_model_size;

int main() {
    using namespace prodeb;
    std::vector<unsigned char> fallback;
    std::span<const unsigned char> bytes(prodeb_default_model, prodeb_default_model_size);
    if (bytes.empty()) {
        prodebnet::ProDebNet<8> fresh;
        nn::he_initialise(fresh, 1);
        fallback = prodebnet::model_bytes(fresh);
        bytes = fallback;
        std::printf("no shipped model in this build: using a freshly initialised C=8 network\n");
    }
    const std::size_t width = prodebnet::model_width(bytes, "embedded");
    std::printf("model: ProDebNet width %zu, %zu bytes (test vector checked on load)\n", width, bytes.size());

    // A synthetic target T and its observed projection R = F(T): a tilted screen.
    const std::size_t h = 200, w = 300;
    Image target(h, w), depth(h, w);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) {
            target(y, x) = 0.5f + 0.4f * float(std::sin(0.15 * double(x)) * std::cos(0.11 * double(y)));
            depth(y, x) = 255.0f * float(x) / float(w - 1);
        }
    const ForwardModel F = forward_model_from_depth(depth, median(depth));
    const Image observed = F.apply(target);

    auto run = [&](auto net) {
        prodebnet::load_model(net, bytes, "embedded");
        const auto t0 = std::chrono::steady_clock::now();
        const Image p = prodebnet::compensate(net, target, observed);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        Image scaled(target.extent());
        for (std::size_t i = 0; i < scaled.size(); ++i) scaled[i] = target[i] / (1.15f * 1.15f);
        std::printf("compensated %zux%zu in %.1f ms: SSIM(F(P), T') = %.4f, uncompensated %.4f\n", w, h, ms, ssim(F.apply(p), scaled),
                    ssim(F.apply(scaled), scaled));
        return 0;
    };
    switch (width) {
        case 8: return run(prodebnet::ProDebNet<8>{});
        case 16: return run(prodebnet::ProDebNet<16>{});
        case 32: return run(prodebnet::ProDebNet<32>{});
        case 64: return run(prodebnet::ProDebNet<64>{});
        default: std::printf("unsupported width %zu\n", width); return 1;
    }
}
