// SPDX-License-Identifier: MIT
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <thread>
#include <vector>

namespace test_tensor {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

TEST_CASE("an extent prints as WxH, width first") {
    CHECK(to_string(Extent{480, 640}) == "640x480");  // {h, w}
    CHECK(to_string(Image(2, 3).extent()) == "3x2");
}

TEST_CASE("tensor storage is 64-byte aligned with a zero halo") {
    for (Extent e : {Extent{4, 4}, Extent{5, 7}, Extent{64, 48}, Extent{1, 1}}) {
        Tensor<3> t(e);
        t.fill(1.0f);
        auto v = t.view();
        for (std::size_t c = 0; c < 3; ++c) {
            CHECK(reinterpret_cast<std::uintptr_t>(v.row(c, 0)) % 64 == 0);
            for (std::ptrdiff_t y = -1; y <= static_cast<std::ptrdiff_t>(e.h); ++y)
                for (std::ptrdiff_t x = -1; x <= static_cast<std::ptrdiff_t>(e.w); ++x) {
                    const bool inside = y >= 0 && x >= 0 && y < static_cast<std::ptrdiff_t>(e.h) && x < static_cast<std::ptrdiff_t>(e.w);
                    CHECK(v.row(c, y)[x] == (inside ? 1.0f : 0.0f));
                }
        }
    }
    Tensor<2, double> d(3, 3);
    CHECK(reinterpret_cast<std::uintptr_t>(d.view().row(1, 0)) % 64 == 0);
}

TEST_CASE("channel views concatenate without copy when adjacent") {
    Tensor<5> t(6, 9);
    auto a = t.view().channels_view<0, 2>();
    auto b = t.view().channels_view<2, 3>();
    auto ab = concat_views(a, b);
    REQUIRE(ab.has_value());
    CHECK(ab->planes() == t.view().planes());
    Tensor<2> other(6, 9);
    CHECK_FALSE(concat_views(other.view(), b).has_value());
}

TEST_CASE("check_finite names the bad value") {
    Tensor<2> t(4, 4);
    CHECK_NOTHROW(check_finite(t.view(), "x"));
    t(1, 2, 3) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH_AS(check_finite(t.view(), "input"), "prodeb: input contains NaN at channel 1, row 2, column 3", std::domain_error);
    t(1, 2, 3) = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(check_finite(t.view(), "input"), std::domain_error);
}

TEST_CASE("memory accounting tracks allocations") {
    const std::size_t before = memory::current_bytes();
    {
        Tensor<4> t(32, 32);
        CHECK(memory::current_bytes() >= before + 4 * 32 * 32 * sizeof(float));
    }
    CHECK(memory::current_bytes() == before);
}

TEST_CASE("thread pool covers the range exactly once for any thread count") {
    for (std::size_t threads : {1, 2, 3, 7}) {
        ThreadPool pool(threads);
        std::vector<int> hits(1000, 0);
        pool.parallel_for(hits.size(), [&](std::size_t b, std::size_t e) { for (std::size_t i = b; i < e; ++i) ++hits[i]; });
        for (int h : hits) CHECK(h == 1);
        CHECK_THROWS_AS(pool.parallel_for(10, [](std::size_t, std::size_t) { throw std::runtime_error("boom"); }), std::runtime_error);
    }
}

TEST_CASE("thread pool: thousands of back-to-back jobs, jobs smaller than the pool, failures and sleeping workers") {
    for (std::size_t threads : {2, 3, 5}) {
        CAPTURE(threads);
        ThreadPool pool(threads);
        std::vector<int> hits(64, 0);
        bool exact = true;
        for (std::size_t job = 0; job < 3000; ++job) {
            const std::size_t n = 1 + job % hits.size();  // from 1 (one part) to 64: some workers idle
            std::fill(hits.begin(), hits.end(), 0);
            pool.parallel_for(n, [&](std::size_t b, std::size_t e) { for (std::size_t i = b; i < e; ++i) ++hits[i]; });
            for (std::size_t i = 0; i < hits.size(); ++i) exact = exact && hits[i] == (i < n ? 1 : 0);
            if (job % 500 == 7)  // a failing job, then the pool goes on
                CHECK_THROWS_AS(pool.parallel_for(n + 1, [](std::size_t b, std::size_t) { if (b == 0) throw std::runtime_error("boom"); }),
                                std::runtime_error);
            if (job % 1000 == 999) std::this_thread::sleep_for(std::chrono::milliseconds(20));  // workers go to sleep; the next job wakes them
        }
        CHECK(exact);
        pool.set_threads(threads + 1);  // restarted workers start from the current job
        std::fill(hits.begin(), hits.end(), 0);
        pool.parallel_for(hits.size(), [&](std::size_t b, std::size_t e) { for (std::size_t i = b; i < e; ++i) ++hits[i]; });
        for (int h : hits) CHECK(h == 1);
    }
}
}  // namespace test_tensor
