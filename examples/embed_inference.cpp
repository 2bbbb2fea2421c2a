// SPDX-License-Identifier: MIT
// Embedding prodeb's inference in an application: the inference single header only
// (single_include/prodeb/prodeb_inference.hpp: no trainer, optimiser, evaluation or file
// codecs), a model of any width loaded from memory, one model shared by two threads.
//
// The model bytes are linked into the program (here: the shipped default model, embedded at
// build time by scripts/embed_model.py); an application can equally map or download them.
// The width is read from the file: no switch over widths is needed.
// The network code is compiled once, in model_instances.cpp; this file is compiled with
// -DPRODEB_MODEL_INSTANCES_ELSEWHERE and takes a few seconds (docs/embedded.md, "Compile time";
// without the define it compiles the network itself, as a program of one file would).
// Also built as example_embed_inference_minimal, the embedded configuration of docs/embedded.md:
// -DPRODEB_NO_THREADS (no threads at all) and -DPRODEB_MODEL_WIDTH=16 (only the shipped width).
#include <prodeb/prodeb_inference.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <span>
#include <stdexcept>
#if !defined(PRODEB_NO_THREADS)
#include <thread>
#endif

extern const unsigned char prodeb_default_model[];
extern const std::size_t prodeb_default_model_size;

namespace {
/// A stand-in for the camera: the target seen through a 5x5 box blur and 0.8 attenuation.
prodeb::Image observe(const prodeb::Image& t) {
    prodeb::Image r(t.extent());
    const long h = long(t.height()), w = long(t.width());
    for (long y = 0; y < h; ++y)
        for (long x = 0; x < w; ++x) {
            float s = 0;
            int n = 0;
            for (long dy = -2; dy <= 2; ++dy)
                for (long dx = -2; dx <= 2; ++dx)
                    if (y + dy >= 0 && y + dy < h && x + dx >= 0 && x + dx < w) {
                        s += t(std::size_t(y + dy), std::size_t(x + dx));
                        ++n;
                    }
            r(std::size_t(y), std::size_t(x)) = 0.8f * s / float(n);
        }
    return r;
}
}  // namespace

int main() {
    using namespace prodeb;
    if (prodeb_default_model_size == 0) {
        std::printf("this build has no shipped model (models/prodebnet_default.pdnm was missing)\n");
        return 0;
    }
    // Checks the file and its test vector, packs the weights once; immutable from here on.
    const prodebnet::Model model = prodebnet::Model::load(std::span(prodeb_default_model, prodeb_default_model_size), "embedded");
    std::printf("model: ProDebNet width %zu, %zu bytes (test vector checked on load); widths in this build: %s\n", model.width(),
                prodeb_default_model_size, prodebnet::supported_widths_text().c_str());

    const std::size_t h = 200, w = 300;
    Image target(h, w);
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) target(y, x) = 0.5f + 0.4f * float(std::sin(0.15 * double(x)) * std::cos(0.11 * double(y)));
    const Image observed = observe(target);

    // One context per thread: it keeps the feature maps, so repeated calls allocate nothing.
    prodebnet::Model::Context ctx;
    Image p = model.compensate(target, observed, ctx);  // first call at this size allocates
    const auto t0 = std::chrono::steady_clock::now();
    p = model.compensate(target, observed, ctx);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    float lo = 1, hi = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        lo = std::min(lo, p[i]);
        hi = std::max(hi, p[i]);
    }
    std::printf("compensated %zux%zu in %.1f ms: P in [%.3f, %.3f]\n", w, h, ms, lo, hi);

    // The fastest precision this CPU has (int8 inner convolutions with AVX-512 VNNI, else fp32).
    const nn::Precision fastest = nn::resolve(nn::PrecisionRequest::automatic);
    const Image p8 = model.compensate(target, observed, ctx, fastest);
    float diff = 0;
    for (std::size_t i = 0; i < p.size(); ++i) diff = std::max(diff, std::abs(p8[i] - p[i]));
    std::printf("in %s: max |P - P_fp32| = %.4f\n", nn::to_string(fastest), diff);
    if (!(diff <= 0.1f)) return 1;

#if defined(PRODEB_NO_THREADS)
    // Without threads every loop runs on this thread, asking for more is an error, and a second
    // call gives the same P.
    bool refused = false;
    try {
        set_num_threads(2);
    } catch (const std::invalid_argument&) {
        refused = true;
    }
    // and a model width the build does not have is refused by name
    bool width_refused = false;
    try {
        prodebnet::with_width(model.width() == 8 ? 16 : 8, [](auto) {});
    } catch (const std::invalid_argument&) {
        width_refused = prodebnet::supported_widths.size() == 1;
    }
    const Image p2 = model.compensate(target, observed, ctx);
    bool same = refused && width_refused && num_threads() == 1;
    for (std::size_t i = 0; i < p.size(); ++i) same = same && p[i] == p2[i];
    std::printf("no threads: %s\n", same ? "more threads and other widths refused, identical results" : "UNEXPECTED thread count, widths or results");
    return same ? 0 : 1;
#else
    // The same model from a second thread at the same time gives the same P.
    Image q;
    std::thread other([&] {
        prodebnet::Model::Context own;
        q = model.compensate(target, observed, own);
    });
    const Image p2 = model.compensate(target, observed, ctx);
    other.join();
    bool same = true;
    for (std::size_t i = 0; i < p.size(); ++i) same = same && p[i] == q[i] && p[i] == p2[i];
    std::printf("two threads on one model: %s\n", same ? "identical results" : "DIFFERENT results");
    return same ? 0 : 1;
#endif
}
