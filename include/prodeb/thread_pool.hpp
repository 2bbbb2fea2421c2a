// SPDX-License-Identifier: MIT
// prodeb — a small thread pool with a settable thread count (default: all cores).
//
// parallel_for splits [0, n) into contiguous chunks, one per thread. Kernels make every output
// element's value independent of the split, so results are identical for any thread count.
// Several application threads may call parallel_for at once (one loaded model serving many
// threads): one job at a time runs on the pool, a call that finds it busy runs its loop on
// its own thread instead of waiting.
// PRODEB_NO_THREADS (for targets without threads, or to keep them out of an embedded build): the
// same interface without <thread> or <mutex>; every loop runs on the calling thread.
#pragma once

#include "prodeb/config.hpp"

#if defined(PRODEB_NO_THREADS)
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>

PRODEB_BEGIN_NAMESPACE

class ThreadPool {
public:
    explicit ThreadPool(std::size_t threads = 0) { set_threads(threads); }
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;
    /// 0 and 1 mean the calling thread; more is an error in this build.
    void set_threads(std::size_t threads) {
        if (threads > 1)
            throw std::invalid_argument("prodeb: " + std::to_string(threads) + " threads asked of a build without threads (PRODEB_NO_THREADS)");
    }
    std::size_t threads() const noexcept { return 1; }
    template <class F>
    void parallel_for(std::size_t n, F&& body) {
        if (n != 0) body(std::size_t(0), n);
    }
};

#else
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

PRODEB_BEGIN_NAMESPACE

namespace detail {
/// One round of a spin-wait: a hint to the core and, in a pool with more threads than cores (where
/// the thread a spinner waits for may not be running), every 64th round the rest of the time slice.
inline void spin_pause(std::size_t round, bool oversubscribed) noexcept {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
    if (oversubscribed && round % 64 == 63) std::this_thread::yield();
}
}  // namespace detail

class ThreadPool {
public:
    explicit ThreadPool(std::size_t threads = 0) { set_threads(threads); }
    ~ThreadPool() { stop(); }
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    /// Spin-wait rounds (detail::spin_pause) before a worker, or a caller waiting for its workers, sleeps:
    /// a network's layers call parallel_for back to back, and waking a sleeping thread (a futex, in a
    /// virtual machine an inter-processor interrupt) took 50–60 µs here, as long as a small layer.
    static constexpr std::size_t spin_rounds = 1u << 14;

    /// 0 means std::thread::hardware_concurrency().
    void set_threads(std::size_t threads) {
        if (threads == 0) threads = std::max<std::size_t>(1, std::thread::hardware_concurrency());
        if (threads > 1024) throw std::invalid_argument("prodeb: thread count " + std::to_string(threads) + " is absurd (max 1024)");
        if (threads == threads_ && (threads == 1 || !workers_.empty())) return;
        stop();
        threads_ = threads;
        oversubscribed_ = threads > std::max<std::size_t>(1, std::thread::hardware_concurrency());
        stopping_.store(false);
        // Workers start from the current generation so they do not mistake an old job for a new one.
        const std::size_t g = generation_.load();
        for (std::size_t i = 1; i < threads_; ++i) workers_.emplace_back([this, i, g] { worker(i, g); });
    }
    std::size_t threads() const noexcept { return threads_; }

    /// Calls body(begin, end) on disjoint chunks covering [0, n); blocks until all are done.
    /// Nested calls from inside a body run serially on the calling thread.
    template <class F>
    void parallel_for(std::size_t n, F&& body) {
        if (n == 0) return;
        const std::size_t parts = std::min(threads_, n);
        if (parts <= 1 || inside_pool()) { body(std::size_t(0), n); return; }
        std::unique_lock<std::mutex> busy(busy_m_, std::try_to_lock);
        if (!busy.owns_lock()) { body(std::size_t(0), n); return; }
        std::function<void(std::size_t, std::size_t)> fn = body;
        // Every worker takes part in every job (those past `parts` with nothing to do), so none can
        // still be reading this job's fields when the next one writes them.
        job_ = &fn;
        n_ = n;
        parts_ = parts;
        error_ = nullptr;
        pending_.store(workers_.size());
        {
            std::lock_guard<std::mutex> g(m_);  // a worker about to sleep sees the new generation or the notify
            generation_.fetch_add(1, std::memory_order_release);
        }
        cv_.notify_all();
        run_part(0);
        for (std::size_t r = 0; r < spin_rounds && pending_.load(std::memory_order_acquire) != 0; ++r) detail::spin_pause(r, oversubscribed_);
        if (pending_.load(std::memory_order_acquire) != 0) {
            std::unique_lock<std::mutex> lk(m_);
            done_cv_.wait(lk, [this] { return pending_.load(std::memory_order_acquire) == 0; });
        }
        job_ = nullptr;
        if (error_) std::rethrow_exception(error_);
    }

private:
    static bool& inside_pool() { thread_local bool inside = false; return inside; }
    void run_part(std::size_t part) {
        if (part >= parts_) return;
        const std::size_t b = n_ * part / parts_, e = n_ * (part + 1) / parts_;
        bool& inside = inside_pool();
        const bool was = inside;
        inside = true;
        try {
            (*job_)(b, e);
        } catch (...) {
            std::lock_guard<std::mutex> g(err_m_);
            if (!error_) error_ = std::current_exception();
        }
        inside = was;
    }
    void worker(std::size_t index, std::size_t seen) {
        for (;;) {
            const auto fresh = [&] { return stopping_.load(std::memory_order_acquire) || generation_.load(std::memory_order_acquire) != seen; };
            for (std::size_t r = 0; r < spin_rounds && !fresh(); ++r) detail::spin_pause(r, oversubscribed_);
            if (!fresh()) {
                std::unique_lock<std::mutex> lk(m_);
                cv_.wait(lk, fresh);
            }
            if (stopping_.load(std::memory_order_acquire)) return;
            seen = generation_.load(std::memory_order_acquire);
            run_part(index);
            if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
                std::lock_guard<std::mutex> g(m_);  // the caller checks pending_ under m_ before it sleeps
                done_cv_.notify_one();
            }
        }
    }
    void stop() {
        {
            std::lock_guard<std::mutex> g(m_);
            stopping_.store(true, std::memory_order_release);
        }
        cv_.notify_all();
        for (auto& t : workers_) t.join();
        workers_.clear();
    }

    std::vector<std::thread> workers_;
    std::size_t threads_ = 0;
    bool oversubscribed_ = false;  // more threads than cores: spinners yield now and then
    std::mutex m_, err_m_, busy_m_;
    std::condition_variable cv_, done_cv_;
    // Written by the calling thread before generation_ moves on (release), read by workers after
    // they see it move (acquire).
    std::function<void(std::size_t, std::size_t)>* job_ = nullptr;
    std::size_t n_ = 0, parts_ = 0;
    std::atomic<std::size_t> pending_{0}, generation_{0};
    std::atomic<bool> stopping_{false};
    std::exception_ptr error_;
};

#endif  // PRODEB_NO_THREADS

/// The pool all prodeb kernels use.
inline ThreadPool& default_pool() {
    static ThreadPool pool(0);
    return pool;
}
/// Sets the number of threads prodeb uses (0 = all cores).
inline void set_num_threads(std::size_t n) { default_pool().set_threads(n); }
inline std::size_t num_threads() { return default_pool().threads(); }

/// parallel_for on the default pool.
template <class F>
void parallel_for(std::size_t n, F&& body) { default_pool().parallel_for(n, std::forward<F>(body)); }

PRODEB_END_NAMESPACE
