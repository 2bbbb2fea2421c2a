// SPDX-License-Identifier: MIT
// Data-parallel training (prodebnet/gradient_exchange.hpp, Trainer::train_step with an exchange):
// N processes, simulated here by N threads passing sums along an in-memory chain, end with the
// one-process run's weights bit for bit. The MPI exchange itself is tested by the CLI under
// mpirun (tools/, ctest -R mpi, -DPRODEB_WITH_MPI=ON).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "prodeb/prodebnet/trainer.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

namespace test_data_parallel {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::prodebnet;

namespace {

struct ToySource {  // smooth patterns, varied blur: a pure function of the index
    TrainingSample sample(std::uint64_t index) const {
        const std::size_t n = 16;
        TrainingSample s{Image(n, n), Image(), Image(n, n), Image(n, n), {}};
        for (std::size_t y = 0; y < n; ++y)
            for (std::size_t x = 0; x < n; ++x) {
                s.target(y, x) = static_cast<float>(0.5 + 0.4 * std::sin(0.7 * double(x) + 0.41 * double(index)) * std::cos(0.5 * double(y)));
                s.sigma(y, x) = static_cast<float>(0.4 + 0.3 * double((x + y + index) % 6));
                s.atten(y, x) = 0.85f;
            }
        s.observed = ForwardModel(s.sigma, s.atten).apply(s.target);
        return s;
    }
};

TrainOptions options(std::size_t batch, double gan = 0.0) {
    TrainOptions o;
    o.batch = batch;
    o.seed = 11;
    o.gan_weight = gan;
    o.adam.schedule = nn::cosine_schedule(8, 2);
    return o;
}

/// N simulated processes in one program: process p waits for the prefix sum from p − 1, adds its
/// samples in order and hands the sum to p + 1; the last one's total is read by all.
class ThreadChain {
public:
    explicit ThreadChain(std::size_t n) : n_(n), handoff_(n), handoff_step_(n, 0) {
        for (std::size_t r = 0; r < n; ++r) members_.emplace_back(*this, r);
    }
    GradientExchange& member(std::size_t r) { return members_[r]; }

private:
    struct Member final : GradientExchange {
        ThreadChain& c;
        std::size_t r;
        std::uint64_t sums = 0, gathers = 0;
        Member(ThreadChain& chain, std::size_t rank) : c(chain), r(rank) {}
        std::size_t rank() const override { return r; }
        std::size_t processes() const override { return c.n_; }
        void sum_in_sample_order(std::span<const float> local, std::size_t n, std::span<float> total) override {
            const std::uint64_t step = ++sums;
            std::unique_lock<std::mutex> lk(c.m_);
            if (r > 0) {
                c.cv_.wait(lk, [&] { return c.handoff_step_[r] == step; });
                std::copy(c.handoff_[r].begin(), c.handoff_[r].end(), total.begin());
            } else {
                std::fill(total.begin(), total.end(), 0.0f);
            }
            lk.unlock();
            add_samples_in_order(local, n, total, 0, n);
            lk.lock();
            if (r + 1 < c.n_) {
                c.handoff_[r + 1].assign(total.begin(), total.end());
                c.handoff_step_[r + 1] = step;
            } else {
                c.result_.assign(total.begin(), total.end());
                c.result_step_ = step;
            }
            c.cv_.notify_all();
            c.cv_.wait(lk, [&] { return c.result_step_ == step; });
            std::copy(c.result_.begin(), c.result_.end(), total.begin());
        }
        void gather_statistics(std::span<const double> local, std::span<double> all) override {
            const std::uint64_t step = ++gathers;
            std::unique_lock<std::mutex> lk(c.m_);
            std::vector<double>& buffer = c.stats_[step % 2];  // a process two gathers ahead waited for everyone's last sum
            buffer.resize(all.size());
            const BatchShare s = batch_share(all.size() / sample_statistics, r, c.n_);
            std::copy(local.begin(), local.end(), buffer.begin() + std::ptrdiff_t(s.begin * sample_statistics));
            if (++c.arrived_[step % 2] == c.n_) {
                c.arrived_[step % 2] = 0;
                c.stats_step_ = step;
                c.cv_.notify_all();
            }
            c.cv_.wait(lk, [&] { return c.stats_step_ >= step; });
            std::copy(buffer.begin(), buffer.end(), all.begin());
        }
    };
    std::size_t n_;
    std::mutex m_;
    std::condition_variable cv_;
    std::vector<std::vector<float>> handoff_;
    std::vector<std::uint64_t> handoff_step_;
    std::vector<float> result_;
    std::uint64_t result_step_ = 0, stats_step_ = 0;
    std::vector<double> stats_[2];
    std::size_t arrived_[2] = {0, 0};
    std::deque<Member> members_;  // (stable addresses)
};

/// `steps` data-parallel steps of N processes from `start` (a checkpoint, or none); returns every
/// process's final checkpoint and the losses process 0 saw.
std::pair<std::vector<std::vector<unsigned char>>, std::vector<double>> run_processes(std::size_t n, const TrainOptions& o, int steps,
                                                                                    const std::vector<unsigned char>& start = {}) {
    ThreadChain chain(n);
    std::vector<std::vector<unsigned char>> ends(n);
    std::vector<double> losses;
    std::vector<std::thread> processes;
    for (std::size_t r = 0; r < n; ++r)
        processes.emplace_back([&, r] {
            Trainer<4> t(o);
            if (!start.empty()) t.load_checkpoint(start, "memory");
            for (int s = 0; s < steps; ++s) {
                const double loss = t.train_step(ToySource{}, chain.member(r)).loss;
                if (r == 0) losses.push_back(loss);
            }
            ends[r] = t.checkpoint_bytes();
        });
    for (auto& p : processes) p.join();
    return {ends, losses};
}

}  // namespace

TEST_CASE("batch shares: contiguous, in rank order, the first (batch mod N) one larger, empty past the batch") {
    CHECK(batch_share(5, 0, 3).begin == 0);
    CHECK(batch_share(5, 0, 3).end == 2);
    CHECK(batch_share(5, 1, 3).begin == 2);
    CHECK(batch_share(5, 1, 3).end == 4);
    CHECK(batch_share(5, 2, 3).begin == 4);
    CHECK(batch_share(5, 2, 3).end == 5);
    CHECK(batch_share(2, 3, 4).size() == 0);
    for (std::size_t n = 1; n <= 9; ++n) {
        std::size_t next = 0;
        for (std::size_t r = 0; r < n; ++r) {
            const BatchShare s = batch_share(7, r, n);
            CHECK(s.begin == next);
            next = s.end;
        }
        CHECK(next == 7);
    }
    CHECK_THROWS_AS(batch_share(4, 2, 2), std::invalid_argument);
}

TEST_CASE("the one-process exchange: the whole batch is its share, the sum is the additions in sample order from zero") {
    SingleProcess one;
    CHECK(one.rank() == 0);
    CHECK(one.processes() == 1);
    CHECK(one.share(6).begin == 0);
    CHECK(one.share(6).end == 6);
    // Three samples of two floats. In float, 1e8 + 4 rounds back to 1e8 (the spacing there is 8, a
    // tie goes to the even 1e8), so the order of the additions shows: ((0 + 1e8) + 4) + 4 = 1e8,
    // against 1e8 + (4 + 4) = 1e8 + 8 for another grouping.
    const std::vector<float> local = {1e8f, 0.5f, 4.0f, 0.25f, 4.0f, 0.125f};
    std::vector<float> total(2, 42.0f);  // overwritten, not added to
    one.sum_in_sample_order(local, 2, total);
    volatile float four = 4.0f;  // (kept out of constant folding)
    CHECK(total[0] == 1e8f);
    CHECK(total[0] != 1e8f + (four + four));
    CHECK(total[1] == 0.875f);
    std::vector<float> sum(2);
    one.begin_sum(local, 2, sum);  // the overlapped form gives the same
    one.gradient_final(0, 2);
    one.finish_sum();
    CHECK(sum == total);
    const std::vector<double> stats = {1, 2, 3, 4, 5, 6, 7, 8};
    std::vector<double> all(8);
    one.gather_statistics(stats, all);
    CHECK(all == stats);
}

TEST_CASE("data-parallel training (thread in the name: also under TSan): N processes end with the one-process weights bit for bit") {
    set_num_threads(1);
    const TrainOptions o = options(5);  // 5 samples: unequal shares for N = 2, 3, and empty ones for N = 7
    Trainer<4> single(o);
    std::vector<double> single_losses;
    for (int s = 0; s < 3; ++s) single_losses.push_back(single.train_step(ToySource{}).loss);
    const auto reference = single.checkpoint_bytes();
    for (std::size_t n : {1u, 2u, 3u, 7u}) {
        CAPTURE(n);
        const auto [ends, losses] = run_processes(n, o, 3);
        for (const auto& e : ends) CHECK(e == reference);  // weights and Adam state, every process
        CHECK(losses == single_losses);
    }
    // Checkpointed by a 2-process run after one step, resumed by 3 processes: the same end.
    const auto after_one = run_processes(2, o, 1).first[0];
    for (const auto& e : run_processes(3, o, 2, after_one).first) CHECK(e == reference);
    // Threads inside each process (the step's lanes) change nothing either.
    set_num_threads(2);
    for (const auto& e : run_processes(2, o, 3).first) CHECK(e == reference);
    set_num_threads(0);
}

TEST_CASE("data-parallel GAN training (thread in the name): the discriminator's gradients are summed in sample order too") {
    set_num_threads(1);
    const TrainOptions o = options(4, 0.1);
    Trainer<4> single(o);
    for (int s = 0; s < 2; ++s) single.train_step(ToySource{});
    const auto reference = single.checkpoint_bytes();
    for (std::size_t n : {2u, 3u})
        for (const auto& e : run_processes(n, o, 2).first) CHECK(e == reference);
    set_num_threads(0);
}

}  // namespace test_data_parallel
