// SPDX-License-Identifier: MIT
// prodeb — nn::Context: the per-thread memory of a forward or backward pass.
//
// Layers hold parameters only; every feature map a pass needs beyond its input and output
// comes from a Context. A Context is a pool of 64-byte aligned buffers: `acquire` hands out
// a free buffer of at least the requested size (the smallest that fits, so equal-sized maps
// reuse each other), and the handle gives it back when it goes out of scope. Composites hold
// a handle exactly as long as the feature map is alive, so after the first call at a given
// size the pool holds the largest set of maps alive at the same time (liveness falls out of
// scopes) and later calls allocate nothing.
//
// Halos are zeroed when a buffer first serves a map of a given shape, not on every borrow:
// kernels keep halos zero (tensor.hpp's invariant), so a buffer that last served a map of the
// same channel count and extent still has them (a per-row pass over every map of every call
// was a few percent of inference). A raw `acquire` forgets the shape: its user may write anywhere.
//
// Fresh buffers are not zeroed (only halos are, above): a one-shot call touches each page once.
//
// One Context per thread: a Context is not safe for concurrent use, a layer or network is
// (its const forward only reads parameters). Contexts are cheap to create; an empty one owns
// no memory.
#pragma once

#include "prodeb/aligned_buffer.hpp"
#include "prodeb/config.hpp"
#include "prodeb/nn/precision.hpp"
#include "prodeb/tensor.hpp"

#include <cstddef>
#include <cstring>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace nn {

class Int8Plan;      // nn/int8_calibration.hpp
class Int8Recorder;  // nn/int8_calibration.hpp

/// Zeroes the halo (border rows and pad columns) of every plane of v.
template <std::size_t C, class T>
void zero_halo(const TensorView<C, T>& v) {
    using L = Layout<T>;
    const std::size_t s = v.stride(), h = v.height(), w = v.width();
    for (std::size_t c = 0; c < C; ++c) {
        T* p = v.plane(c);
        std::memset(p, 0, s * sizeof(T));
        std::memset(p + (h + 1) * s, 0, s * sizeof(T));
        for (std::size_t y = 1; y <= h; ++y) {
            std::memset(p + y * s, 0, L::pad * sizeof(T));
            std::memset(p + y * s + L::pad + w, 0, (s - L::pad - w) * sizeof(T));
        }
    }
}

/// Elements of a C-channel map of extent e in the halo layout, rounded to whole cache lines.
template <std::size_t C, class T>
constexpr std::size_t map_elements(Extent e) {
    const std::size_t n = C * Layout<T>::plane_stride(e);
    const std::size_t per_line = alignment / sizeof(T);
    return (n + per_line - 1) / per_line * per_line;
}

template <class T>
class Context {
    /// The map shape whose halo a buffer holds as zeros (c == 0: none known).
    struct Shape {
        std::size_t c = 0, h = 0, w = 0;
        bool operator==(const Shape&) const = default;
    };
    struct Slot {
        AlignedBuffer<T> buf;
        bool in_use = false;
        Shape zero_halo_of;
    };

public:
    /// A buffer borrowed from the pool; returned when the handle is destroyed or reset.
    class Lease {
    public:
        Lease() = default;
        Lease(const Lease&) = delete;
        Lease& operator=(const Lease&) = delete;
        Lease(Lease&& o) noexcept : slot_(std::exchange(o.slot_, nullptr)) {}
        Lease& operator=(Lease&& o) noexcept {
            if (this != &o) { reset(); slot_ = std::exchange(o.slot_, nullptr); }
            return *this;
        }
        ~Lease() { reset(); }
        void reset() noexcept {
            if (slot_) slot_->in_use = false;
            slot_ = nullptr;
        }
        T* data() const noexcept { return slot_ ? slot_->buf.data() : nullptr; }
        std::size_t size() const noexcept { return slot_ ? slot_->buf.size() : 0; }

    private:
        friend class Context;
        explicit Lease(Slot* s) : slot_(s) {}
        Slot* slot_ = nullptr;
    };

    /// A C-channel feature map of extent e whose halo is zero (the interior is whatever the
    /// buffer held before: kernels overwrite it).
    template <std::size_t C>
    struct Map {
        Lease lease;
        TensorView<C, T> view;
    };

    Context() = default;
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;
    Context(Context&&) noexcept = default;
    Context& operator=(Context&&) noexcept = default;

    /// Borrows a buffer of at least n elements (contents unspecified).
    Lease acquire(std::size_t n) {
        Slot* s = take(n);
        s->zero_halo_of = Shape{};
        return Lease(s);
    }

    /// Borrows a C-channel map of extent e with a zero halo.
    template <std::size_t C>
    Map<C> map(Extent e) {
        Slot* s = take(map_elements<C, T>(e));
        Map<C> m{Lease(s), TensorView<C, T>(s->buf.data(), e)};
        const Shape shape{C, e.h, e.w};
        if (!(s->zero_halo_of == shape)) {
            zero_halo(m.view);
            s->zero_halo_of = shape;
        }
        return m;
    }
    /// The arithmetic of this context's inference passes (nn/precision.hpp); training passes are fp32.
    Precision precision = Precision::fp32;
    /// Rows of the input per band of a network's inference that runs in bands (nn/bands.hpp); 0,
    /// or at least the input's height: the whole image at once.
    std::size_t band_rows = 0;
    /// The int8 path's per-call memory (quantised input, folded weights), reused by every layer.
    kernels::Int8Scratch int8_scratch;
    /// Calibrated int8 layers (nn/int8_calibration.hpp): a layer the plan holds runs with its fixed
    /// scales and weights packed once; one it does not hold measures its input per call. Not owned.
    const Int8Plan* int8_plan = nullptr;
    /// When set, every int8-capable layer of an fp32 forward adds its input's statistics to it. Not owned.
    Int8Recorder* int8_recorder = nullptr;
    /// When set, counts the calibrated int8 layer calls whose input lay beyond the calibrated range
    /// (nn::int8_clamp_tolerance) and measured their own scales (benchmarks, tests). Not owned.
    std::size_t* int8_saturation_fallbacks = nullptr;

    /// Called by a layer's backward as soon as one of its parameter gradients (given by its first
    /// element) is final for this pass, while the backward goes on: data-parallel training starts
    /// combining it with other processes' then (Trainer, gradient_exchange.hpp). Empty: nothing.
    std::function<void(const T* gradient)> on_gradient_ready;
    void gradient_ready(const T* gradient) const {
        if (on_gradient_ready) on_gradient_ready(gradient);
    }

    /// Elements held by the pool (free or in use).
    std::size_t held_elements() const {
        std::size_t n = 0;
        for (const auto& s : slots_) n += s->buf.size();
        return n;
    }

private:
    /// The smallest free buffer that fits; otherwise a new one (a too-small free buffer is kept:
    /// a later request of its size reuses it, so the pool is stable from the first call).
    Slot* take(std::size_t n) {
        Slot* best = nullptr;
        for (auto& s : slots_)
            if (!s->in_use && s->buf.size() >= n && (!best || s->buf.size() < best->buf.size())) best = s.get();
        if (!best) {
            slots_.push_back(std::make_unique<Slot>());
            // Not zeroed: maps get their halo zeroed below and kernels overwrite interiors, so a
            // memset here would only touch every page twice (a one-shot call paid for it).
            slots_.back()->buf = AlignedBuffer<T>(n, uninitialised);
            best = slots_.back().get();
        }
        best->in_use = true;
        return best;
    }

    std::vector<std::unique_ptr<Slot>> slots_;
};

}  // namespace nn
PRODEB_END_NAMESPACE
