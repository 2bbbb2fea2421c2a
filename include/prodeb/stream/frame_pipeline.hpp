// SPDX-License-Identifier: MIT
// prodeb — a three-stage frame pipeline: read (decode) → compute → write (encode), each stage on its
// own thread, frames in order, so that decoding frame i+1 and encoding frame i−1 overlap the
// computation of frame i (which itself may use the library's thread pool).
//
//     FramePipelineStats s = run_frame_pipeline<In, Out>(read, compute, write, options);
//
// read() returns the next frame or nullopt at the end; compute(In&&, index) → Out; write(Out&&,
// index). Between the stages are bounded queues (`depth` frames each), so the frames in flight stay
// at a few whatever the stream's length (the statistics keep one number per frame). The first
// exception is rethrown to the caller once all threads are joined: an error of compute or write stops
// the other stages at once (frames still queued are dropped); an error of read ends the input, and
// the frames read before it are still computed and written. Every frame written was written whole
// (the writer's own business: prodeb's image writers write to a temporary file and rename).
// read() runs until it returns: a reader blocked on a slow source delays the error's report.
#pragma once

#include "prodeb/config.hpp"

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

namespace stream_detail {
/// A bounded FIFO between two threads; close() ends it (pop returns nullopt once drained).
template <class T>
class BoundedQueue {
public:
    explicit BoundedQueue(std::size_t capacity) : capacity_(capacity) {}
    /// False when the queue was closed (the item is dropped).
    bool push(T item) {
        std::unique_lock lock(m_);
        not_full_.wait(lock, [&] { return closed_ || q_.size() < capacity_; });
        if (closed_) return false;
        q_.push_back(std::move(item));
        not_empty_.notify_one();
        return true;
    }
    std::optional<T> pop() {
        std::unique_lock lock(m_);
        not_empty_.wait(lock, [&] { return closed_ || !q_.empty(); });
        if (q_.empty()) return std::nullopt;
        T item = std::move(q_.front());
        q_.pop_front();
        not_full_.notify_one();
        return item;
    }
    /// No more pushes; pops drain what is there (finish) or nothing (abort).
    void close(bool drop_items = false) {
        std::lock_guard lock(m_);
        closed_ = true;
        if (drop_items) q_.clear();
        not_empty_.notify_all();
        not_full_.notify_all();
    }

private:
    std::mutex m_;
    std::condition_variable not_empty_, not_full_;
    std::deque<T> q_;
    std::size_t capacity_;
    bool closed_ = false;
};
}  // namespace stream_detail

struct FramePipelineOptions {
    std::size_t depth = 2;  ///< frames that may wait between two stages (≥ 1)
    /// Called on the compute thread after each frame: (frames done, seconds since the start).
    std::function<void(std::size_t, double)> progress;
};

struct FramePipelineStats {
    std::size_t frames = 0;           ///< frames read, computed and written
    std::vector<double> compute_ms;   ///< per frame, the compute stage's wall time
    double seconds = 0.0;             ///< wall time from the first read to the last write
};

template <class In, class Out>
FramePipelineStats run_frame_pipeline(const std::function<std::optional<In>()>& read, const std::function<Out(In&&, std::size_t)>& compute,
                                      const std::function<void(Out&&, std::size_t)>& write, const FramePipelineOptions& o = {}) {
    if (o.depth < 1) throw std::invalid_argument("prodeb: frame pipeline: queue depth must be >= 1");
    stream_detail::BoundedQueue<In> inputs(o.depth);
    stream_detail::BoundedQueue<Out> outputs(o.depth);
    std::mutex error_m;
    std::exception_ptr error;
    auto record = [&](std::exception_ptr e) {
        std::lock_guard lock(error_m);
        if (!error) error = e;
    };
    auto fail = [&](std::exception_ptr e) {  // compute or write failed: stop everything now
        record(e);
        inputs.close(true);
        outputs.close(true);
    };
    const auto t0 = std::chrono::steady_clock::now();
    FramePipelineStats stats;
    std::size_t written = 0;
    std::thread reader([&] {
        try {
            while (std::optional<In> f = read())
                if (!inputs.push(std::move(*f))) return;
            inputs.close();
        } catch (...) {
            // A read failed: the frames read before it are still computed and written, then the
            // error is rethrown (a stream cut short keeps every complete frame).
            record(std::current_exception());
            inputs.close();
        }
    });
    std::thread writer([&] {
        try {
            std::size_t i = 0;
            while (std::optional<Out> r = outputs.pop()) write(std::move(*r), i++);
            written = i;
        } catch (...) {
            fail(std::current_exception());
        }
    });
    try {
        std::size_t i = 0;
        while (std::optional<In> f = inputs.pop()) {
            const auto c0 = std::chrono::steady_clock::now();
            Out r = compute(std::move(*f), i);
            stats.compute_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count());
            ++i;
            if (!outputs.push(std::move(r))) break;
            if (o.progress) o.progress(i, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        outputs.close();
    } catch (...) {
        fail(std::current_exception());
    }
    reader.join();
    writer.join();
    if (error) std::rethrow_exception(error);
    stats.frames = written;
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
}

PRODEB_END_NAMESPACE
