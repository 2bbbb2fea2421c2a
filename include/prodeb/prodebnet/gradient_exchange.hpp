// SPDX-License-Identifier: MIT
// prodeb — data-parallel training's contract: how a step's batch is shared among processes and
// how their gradients are combined (an implementation over MPI: interop/mpi.hpp).
//
// The combined gradient is the single process's, bit for bit, for any number of processes: the
// gradient g_i of sample i is added in sample order to a total that starts at zero,
// ((0 + g_0) + g_1) + ... + g_{B-1}. Floating-point addition is not associative, so no other
// grouping gives those bits; in particular a tree or ring allreduce does not. A process therefore
// holds a contiguous share of the batch and keeps its samples' gradients one by one, and the
// processes form a chain: process p receives the sum of the samples before its share, adds its
// own in order and passes the sum on; the last process's total goes to all of them. Every process
// then takes the same optimiser step on the same numbers, so their weights stay identical without
// ever being sent.
#pragma once

#include "prodeb/config.hpp"

#include <algorithm>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>

PRODEB_BEGIN_NAMESPACE
namespace prodebnet {

/// Samples [begin, end) of a step's batch.
struct BatchShare {
    std::size_t begin = 0, end = 0;
    std::size_t size() const noexcept { return end - begin; }
};

/// Process `rank` of `processes` gets a contiguous share; the first (batch mod processes) get one
/// sample more. With more processes than samples the last ones get none (and only pass sums on).
inline BatchShare batch_share(std::size_t batch, std::size_t rank, std::size_t processes) {
    if (processes == 0 || rank >= processes)
        throw std::invalid_argument("prodeb: batch_share: rank " + std::to_string(rank) + " of " + std::to_string(processes) + " processes");
    const std::size_t base = batch / processes, extra = batch % processes;
    const std::size_t begin = rank * base + std::min(rank, extra);
    return {begin, begin + base + (rank < extra ? 1 : 0)};
}

/// Doubles of per-sample statistics a step combines (its loss terms: total, projection SSIM, and
/// the GAN run's adversarial and discriminator losses).
inline constexpr std::size_t sample_statistics = 4;

/// total[b, e) += each of `local`'s samples (n floats each) in sample order: the additions of the
/// single process, which every exchange makes on its share (onto zero, or onto the prefix sum).
inline void add_samples_in_order(std::span<const float> local, std::size_t n, std::span<float> total, std::size_t b, std::size_t e) {
    for (std::size_t s = 0; n != 0 && s < local.size() / n; ++s) {
        const float* g = local.data() + s * n;
        for (std::size_t j = b; j < e; ++j) total[j] += g[j];
    }
}

/// What a Trainer needs from the processes of a data-parallel run. Every process calls the same
/// members in the same order (they are collective).
class GradientExchange {
public:
    virtual ~GradientExchange() = default;
    virtual std::size_t rank() const = 0;
    virtual std::size_t processes() const = 0;
    BatchShare share(std::size_t batch) const { return batch_share(batch, rank(), processes()); }
    /// `local` holds the gradients of this process's share of the batch, `n` floats per sample, in
    /// sample order; writes the whole batch's sum in sample order (the file comment) to `total`
    /// (n floats) on every process.
    virtual void sum_in_sample_order(std::span<const float> local, std::size_t n, std::span<float> total) = 0;
    /// The same sum, fed while this process's last sample's backward runs, so that it can overlap
    /// the backward: begin_sum before that backward (the other samples' gradients are in `local`
    /// already), gradient_final(offset, count) as floats [offset, offset + count) of the last
    /// sample's gradient are final in `local` (each float reported once), finish_sum after it,
    /// which leaves the sum in `total`. By default everything happens in finish_sum.
    virtual void begin_sum(std::span<const float> local, std::size_t n, std::span<float> total) { pending_ = {local, n, total}; }
    virtual void gradient_final(std::size_t /*offset*/, std::size_t /*count*/) {}
    virtual void finish_sum() { sum_in_sample_order(pending_.local, pending_.n, pending_.total); }
    /// `local`: sample_statistics doubles per sample of this process's share; writes the whole
    /// batch's, in sample order, to `all` on every process.
    virtual void gather_statistics(std::span<const double> local, std::span<double> all) = 0;

protected:
    struct PendingSum {
        std::span<const float> local;
        std::size_t n = 0;
        std::span<float> total;
    } pending_;
};

/// The exchange of a run of one process (Trainer::train_step without an exchange): the whole batch is
/// its share, the sum is ((0 + g_0) + g_1) + ... over its own samples, the statistics are its own.
class SingleProcess final : public GradientExchange {
public:
    std::size_t rank() const override { return 0; }
    std::size_t processes() const override { return 1; }
    void sum_in_sample_order(std::span<const float> local, std::size_t n, std::span<float> total) override {
        std::fill(total.begin(), total.end(), 0.0f);
        add_samples_in_order(local, n, total, 0, n);
    }
    void gather_statistics(std::span<const double> local, std::span<double> all) override { std::copy(local.begin(), local.end(), all.begin()); }
};

}  // namespace prodebnet
PRODEB_END_NAMESPACE
