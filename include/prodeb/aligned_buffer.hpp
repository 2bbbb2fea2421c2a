// SPDX-License-Identifier: MIT
// prodeb — 64-byte aligned, zero-initialised heap storage with allocation accounting.
//
// All tensor and image data lives in an AlignedBuffer. The process-wide counters let
// benchmarks report the peak memory of a training forward against an inference forward.
#pragma once

#include "prodeb/config.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE

inline constexpr std::size_t alignment = 64;

namespace memory {
namespace detail {
inline std::atomic<std::size_t>& current_counter() { static std::atomic<std::size_t> c{0}; return c; }
inline std::atomic<std::size_t>& peak_counter() { static std::atomic<std::size_t> p{0}; return p; }
inline void on_allocate(std::size_t bytes) {
    const std::size_t now = current_counter().fetch_add(bytes) + bytes;
    std::size_t peak = peak_counter().load();
    while (now > peak && !peak_counter().compare_exchange_weak(peak, now)) {
    }
}
inline void on_free(std::size_t bytes) { current_counter().fetch_sub(bytes); }
}  // namespace detail

/// Bytes currently held by prodeb buffers in this process.
inline std::size_t current_bytes() { return detail::current_counter().load(); }
/// Highest value of current_bytes() since the last reset_peak().
inline std::size_t peak_bytes() { return detail::peak_counter().load(); }
/// Restarts peak tracking from the current level.
inline void reset_peak() { detail::peak_counter().store(detail::current_counter().load()); }
}  // namespace memory

/// Tag: allocate without zeroing (for pools whose users overwrite what they read).
struct Uninitialised {};
inline constexpr Uninitialised uninitialised{};

/// Owning, 64-byte aligned array of trivially copyable T, zero-initialised unless asked not to
/// be (copies are deep).
template <class T>
class AlignedBuffer {
public:
    AlignedBuffer() = default;
    explicit AlignedBuffer(std::size_t count) { allocate(count, true); }
    /// Contents unspecified: fresh pages are not touched until used (no memset pass).
    AlignedBuffer(std::size_t count, Uninitialised) { allocate(count, false); }
    AlignedBuffer(const AlignedBuffer& o) : AlignedBuffer(o.size_, uninitialised) {
        if (size_) std::memcpy(data_, o.data_, size_ * sizeof(T));
    }
    AlignedBuffer& operator=(const AlignedBuffer& o) {
        if (this != &o) { AlignedBuffer tmp(o); swap(tmp); }
        return *this;
    }
    AlignedBuffer(AlignedBuffer&& o) noexcept { swap(o); }
    AlignedBuffer& operator=(AlignedBuffer&& o) noexcept { AlignedBuffer tmp(std::move(o)); swap(tmp); return *this; }
    ~AlignedBuffer() { release(); }

    void swap(AlignedBuffer& o) noexcept {
        std::swap(data_, o.data_);
        std::swap(size_, o.size_);
    }
    /// Makes the buffer hold at least `count` elements; contents are zero afterwards.
    void reserve_zeroed(std::size_t count) {
        if (count > size_) { AlignedBuffer tmp(count); swap(tmp); }
        else if (size_) std::memset(data_, 0, size_ * sizeof(T));
    }
    /// Makes the buffer hold at least `count` elements without clearing what it holds (for
    /// buffers that are fully overwritten, e.g. packed weights).
    void reserve(std::size_t count) {
        if (count > size_) { AlignedBuffer tmp(count, uninitialised); swap(tmp); }
    }
    T* data() noexcept { return data_; }
    const T* data() const noexcept { return data_; }
    std::size_t size() const noexcept { return size_; }

private:
    void allocate(std::size_t count, bool zero) {
        if (count == 0) return;
        if (count > (std::numeric_limits<std::size_t>::max() - alignment) / sizeof(T))
            throw std::length_error("prodeb: buffer of " + std::to_string(count) + " elements is too large");
        const std::size_t bytes = (count * sizeof(T) + alignment - 1) / alignment * alignment;
        void* p = std::aligned_alloc(alignment, bytes);
        if (!p) throw std::bad_alloc();
        if (zero) std::memset(p, 0, bytes);
        data_ = static_cast<T*>(p);
        size_ = count;
        memory::detail::on_allocate(bytes);
    }
    void release() noexcept {
        if (data_) {
            memory::detail::on_free((size_ * sizeof(T) + alignment - 1) / alignment * alignment);
            std::free(data_);
        }
        data_ = nullptr;
        size_ = 0;
    }
    T* data_ = nullptr;
    std::size_t size_ = 0;
};

PRODEB_END_NAMESPACE
