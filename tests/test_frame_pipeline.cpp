// SPDX-License-Identifier: MIT
// The frame pipeline (stream/frame_pipeline.hpp): frames in order, the stages really overlap, memory
// bounded by the queue depth, and the first error of any stage stops the others and reaches the caller.
#include <doctest/doctest.h>

#include "prodeb/stream/frame_pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

namespace test_frame_pipeline {  // one namespace per file: the suite is built as a unity build

TEST_CASE("frame pipeline: every frame, in order, with the compute times") {
    std::size_t next = 0;
    std::vector<int> seen;
    const prodeb::FramePipelineStats s = prodeb::run_frame_pipeline<int, int>(
        [&]() -> std::optional<int> {
            if (next == 100) return std::nullopt;
            return static_cast<int>(next++);
        },
        [](int&& f, std::size_t i) {
            CHECK(static_cast<std::size_t>(f) == i);
            if (i % 7 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
            return 2 * f;
        },
        [&](int&& r, std::size_t i) {
            CHECK(r == static_cast<int>(2 * i));
            seen.push_back(r);
        });
    CHECK(s.frames == 100);
    CHECK(s.compute_ms.size() == 100);
    REQUIRE(seen.size() == 100);
    for (std::size_t i = 0; i < seen.size(); ++i) CHECK(seen[i] == static_cast<int>(2 * i));
    // An empty stream.
    const prodeb::FramePipelineStats e = prodeb::run_frame_pipeline<int, int>([]() -> std::optional<int> { return std::nullopt; },
                                                                              [](int&& f, std::size_t) { return f; }, [](int&&, std::size_t) {});
    CHECK(e.frames == 0);
}

TEST_CASE("frame pipeline: reading the next frame and writing the last overlap the computation") {
    std::atomic<std::size_t> read_count{0}, written_count{0};
    const std::size_t n = 6;
    bool overlapped_read = true, overlapped_write = true;
    auto wait_for = [](const std::atomic<std::size_t>& v, std::size_t at_least) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
        while (v.load() < at_least)
            if (std::chrono::steady_clock::now() > deadline) return false;
            else std::this_thread::sleep_for(std::chrono::microseconds(100));
        return true;
    };
    (void)prodeb::run_frame_pipeline<std::size_t, std::size_t>(
        [&]() -> std::optional<std::size_t> {
            if (read_count.load() == n) return std::nullopt;
            return read_count.fetch_add(1);
        },
        [&](std::size_t&& f, std::size_t i) {
            // While frame i is computed, frame i+1 is read, and frame i−1 gets written.
            if (i + 1 < n) overlapped_read = overlapped_read && wait_for(read_count, i + 2);
            if (i >= 1) overlapped_write = overlapped_write && wait_for(written_count, i);
            return f;
        },
        [&](std::size_t&&, std::size_t) { written_count.fetch_add(1); });
    CHECK(overlapped_read);
    CHECK(overlapped_write);
    CHECK(written_count.load() == n);
}

TEST_CASE("frame pipeline: the first error stops every stage and is rethrown") {
    for (int stage = 0; stage < 3; ++stage) {
        CAPTURE(stage);
        std::atomic<std::size_t> reads{0};
        std::vector<std::size_t> written;
        auto run = [&] {
            (void)prodeb::run_frame_pipeline<std::size_t, std::size_t>(
                [&]() -> std::optional<std::size_t> {
                    const std::size_t i = reads.fetch_add(1);
                    if (stage == 0 && i == 5) throw std::runtime_error("read failed");
                    if (i == 1000) return std::nullopt;
                    return i;
                },
                [&](std::size_t&& f, std::size_t) {
                    if (stage == 1 && f == 5) throw std::runtime_error("compute failed");
                    return f;
                },
                [&](std::size_t&& r, std::size_t) {
                    if (stage == 2 && r == 5) throw std::runtime_error("write failed");
                    written.push_back(r);
                });
        };
        CHECK_THROWS_WITH_AS(run(), doctest::Contains("failed"), std::runtime_error);
        CHECK(reads.load() < 1000);  // the reader stopped early
        CHECK(written.size() <= 5);  // nothing after the failing frame
        if (stage == 0) CHECK(written.size() == 5);  // a read error keeps every frame read before it
        for (std::size_t i = 0; i < written.size(); ++i) CHECK(written[i] == i);
    }
    CHECK_THROWS_AS((prodeb::run_frame_pipeline<int, int>([]() -> std::optional<int> { return std::nullopt; }, [](int&& f, std::size_t) { return f; },
                                                        [](int&&, std::size_t) {}, prodeb::FramePipelineOptions{0, {}})),
                    std::invalid_argument);
}

TEST_CASE("frame pipeline: frames in flight are bounded by the queue depth") {
    std::atomic<std::size_t> reads{0}, writes{0};
    std::size_t most_in_flight = 0;
    prodeb::FramePipelineOptions o;
    o.depth = 2;
    std::size_t progress_calls = 0;
    o.progress = [&](std::size_t done, double seconds) {
        ++progress_calls;
        CHECK(done == progress_calls);
        CHECK(seconds >= 0.0);
    };
    (void)prodeb::run_frame_pipeline<int, int>(
        [&]() -> std::optional<int> {
            if (reads.load() == 40) return std::nullopt;
            most_in_flight = std::max(most_in_flight, reads.load() - writes.load());
            reads.fetch_add(1);
            return 0;
        },
        [](int&& f, std::size_t) { return f; },
        [&](int&&, std::size_t) {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));  // a slow writer: the reader must wait
            writes.fetch_add(1);
        },
        o);
    // At most depth frames in each queue, one in compute, one in write, one being read.
    CHECK(most_in_flight <= 2 * o.depth + 2);
    CHECK(progress_calls == 40);
}

}  // namespace test_frame_pipeline
