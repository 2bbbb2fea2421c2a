// SPDX-License-Identifier: MIT
// prodeb — data-parallel training over MPI (optional: include it and link MPI; not in the single
// headers). `mpirun -np N prodeb train ...` uses it when the tool is built with -DPRODEB_WITH_MPI=ON.
//
//  - MpiSession: MPI_Init_thread / MPI_Finalize for a program that may or may not have been
//    started by mpirun (launched_by_mpi() reads the launcher's environment: Open MPI, MPICH/PMI,
//    PMIx); without a launcher nothing is initialised and the run is one process.
//  - MpiGradientExchange: prodebnet::GradientExchange over a communicator. The sum in sample order
//    (prodebnet/gradient_exchange.hpp) runs as a pipelined chain: the flat gradient is cut into
//    chunks; process p receives chunk c of the prefix sum from p − 1 (MPI_Irecv, posted before the
//    backward), adds its samples' chunk c in order, and sends it on to p + 1 (MPI_Isend), chunk by
//    chunk, so the chain costs about one pass over the gradient plus (N − 1) chunk latencies rather
//    than N passes. With overlap (the default) a chunk goes as soon as the last sample's backward
//    has finished its floats and its prefix is there, while the backward goes on with the earlier
//    layers. The last process then broadcasts the total (MPI_Bcast). Only the thread that called MpiSession's constructor
//    calls MPI (MPI_THREAD_FUNNELED): the trainer's worker threads never do.
//  - broadcast_bytes / gather_bytes / max_over_processes: what the tool needs besides (process 0
//    reads the files of a resumed run, gathers an evaluation's samples; a signal on one process
//    stops all of them at the same step).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/prodebnet/gradient_exchange.hpp"

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace mpi {

/// Throws std::runtime_error naming `what` when an MPI call did not succeed.
inline void check(int rc, const char* what) {
    if (rc == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(rc, text, &len);
    throw std::runtime_error(std::string("prodeb: MPI: ") + what + " failed: " + std::string(text, std::size_t(len)));
}

/// Whether an MPI launcher (mpirun, mpiexec, srun) started this process.
inline bool launched_by_mpi() noexcept {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

/// Initialises MPI for the process's lifetime when a launcher started it.
class MpiSession {
public:
    MpiSession() {
        if (!launched_by_mpi()) return;
        int provided = 0;
        check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
        active_ = true;
        if (provided < MPI_THREAD_FUNNELED) {
            MPI_Finalize();
            active_ = false;
            throw std::runtime_error("prodeb: MPI: the library does not support MPI_THREAD_FUNNELED");
        }
        MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
        int r = 0, n = 1;
        MPI_Comm_rank(MPI_COMM_WORLD, &r);
        MPI_Comm_size(MPI_COMM_WORLD, &n);
        rank_ = std::size_t(r);
        size_ = std::size_t(n);
    }
    ~MpiSession() {
        if (active_) MPI_Finalize();
    }
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    bool active() const noexcept { return active_; }
    std::size_t rank() const noexcept { return rank_; }
    std::size_t size() const noexcept { return size_; }
    /// Ends every process of the job (an error on one process would leave the others waiting).
    [[noreturn]] void abort(int code) const {
        if (active_) MPI_Abort(MPI_COMM_WORLD, code);
        std::exit(code);
    }

private:
    bool active_ = false;
    std::size_t rank_ = 0, size_ = 1;
};

/// Sends `bytes` of process `root` to every process of `comm` (resized there).
inline void broadcast_bytes(std::vector<unsigned char>& bytes, int root = 0, MPI_Comm comm = MPI_COMM_WORLD) {
    std::uint64_t n = bytes.size();
    check(MPI_Bcast(&n, 1, MPI_UINT64_T, root, comm), "MPI_Bcast (size)");
    bytes.resize(static_cast<std::size_t>(n));
    for (std::uint64_t done = 0; done < n;) {
        const int part = static_cast<int>(std::min<std::uint64_t>(n - done, INT_MAX));
        check(MPI_Bcast(bytes.data() + done, part, MPI_UNSIGNED_CHAR, root, comm), "MPI_Bcast (bytes)");
        done += std::uint64_t(part);
    }
}

/// Every process's `mine`, in rank order, on process `root` (empty elsewhere). Each part must be
/// under 2 GiB, and so must all of them together.
inline std::vector<std::vector<unsigned char>> gather_bytes(const std::vector<unsigned char>& mine, int root = 0, MPI_Comm comm = MPI_COMM_WORLD) {
    int rank = 0, size = 1;
    check(MPI_Comm_rank(comm, &rank), "MPI_Comm_rank");
    check(MPI_Comm_size(comm, &size), "MPI_Comm_size");
    if (mine.size() > std::size_t(INT_MAX)) throw std::runtime_error("prodeb: MPI: gather_bytes: a part of 2 GiB or more");
    const int n = static_cast<int>(mine.size());
    std::vector<int> counts(rank == root ? std::size_t(size) : 0), offsets(counts.size());
    check(MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm), "MPI_Gather (sizes)");
    std::uint64_t total = 0;
    for (std::size_t p = 0; p < counts.size(); ++p) {
        offsets[p] = static_cast<int>(std::min<std::uint64_t>(total, INT_MAX));
        total += std::uint64_t(counts[p]);
    }
    if (total > std::uint64_t(INT_MAX)) throw std::runtime_error("prodeb: MPI: gather_bytes: 2 GiB or more in all");
    std::vector<unsigned char> all(static_cast<std::size_t>(total));
    check(MPI_Gatherv(mine.data(), n, MPI_UNSIGNED_CHAR, all.data(), counts.data(), offsets.data(), MPI_UNSIGNED_CHAR, root, comm),
          "MPI_Gatherv (bytes)");
    std::vector<std::vector<unsigned char>> parts;
    for (std::size_t p = 0; p < counts.size(); ++p)
        parts.emplace_back(all.begin() + offsets[p], all.begin() + offsets[p] + counts[p]);
    return parts;
}

/// The largest `value` of all processes (e.g. a signal number, 0 for none), on every process.
inline int max_over_processes(int value, MPI_Comm comm = MPI_COMM_WORLD) {
    int out = 0;
    check(MPI_Allreduce(&value, &out, 1, MPI_INT, MPI_MAX, comm), "MPI_Allreduce (max)");
    return out;
}

class MpiGradientExchange final : public prodebnet::GradientExchange {
public:
    /// `chunk_floats`: the pipeline's unit (default 64 Ki floats = 256 KiB); `overlap`: combine
    /// chunks as the last sample's backward finishes them (false: only after it, for measuring).
    explicit MpiGradientExchange(MPI_Comm comm = MPI_COMM_WORLD, std::size_t chunk_floats = std::size_t(1) << 16, bool overlap = true)
        : comm_(comm), chunk_(chunk_floats), overlap_(overlap) {
        if (chunk_ == 0 || chunk_ > std::size_t(INT_MAX)) throw std::invalid_argument("prodeb: MpiGradientExchange: bad chunk size");
        int r = 0, n = 1;
        check(MPI_Comm_rank(comm_, &r), "MPI_Comm_rank");
        check(MPI_Comm_size(comm_, &n), "MPI_Comm_size");
        rank_ = std::size_t(r);
        size_ = std::size_t(n);
    }
    std::size_t rank() const override { return rank_; }
    std::size_t processes() const override { return size_; }

    void sum_in_sample_order(std::span<const float> local, std::size_t n, std::span<float> total) override {
        begin_sum(local, n, total);
        gradient_final(0, n);
        finish_sum();
    }

    /// Posts the receives of every chunk of the predecessor's prefix sum (tag: the chunk).
    void begin_sum(std::span<const float> local, std::size_t n, std::span<float> total) override {
        if (total.size() != n || (n == 0 ? !local.empty() : local.size() % n != 0))
            throw std::invalid_argument("prodeb: MpiGradientExchange: gradient buffers of inconsistent sizes");
        pending_ = {local, n, total};
        samples_ = n == 0 ? 0 : local.size() / n;
        chunk_used_ = std::max(chunk_, (n + max_chunks - 1) / max_chunks);  // tags stay below MPI's guaranteed bound
        const std::size_t chunks = (n + chunk_used_ - 1) / chunk_used_;
        received_.assign(chunks, MPI_REQUEST_NULL);
        sent_.assign(chunks, MPI_REQUEST_NULL);
        missing_.assign(chunks, 0);
        done_.assign(chunks, false);
        for (std::size_t c = 0; c < chunks; ++c) {
            const auto [b, e] = chunk(c);
            if (samples_ > 0) missing_[c] = e - b;  // the last sample's floats not yet final
            if (rank_ > 0)
                check(MPI_Irecv(total.data() + b, int(e - b), MPI_FLOAT, int(rank_) - 1, int(c), comm_, &received_[c]), "MPI_Irecv");
        }
    }
    void gradient_final(std::size_t offset, std::size_t count) override {
        if (pending_.n == 0 || samples_ == 0) return;
        const Timer timer(overlapped_seconds_);
        for (std::size_t c = offset / chunk_used_; c < missing_.size() && c * chunk_used_ < offset + count; ++c) {
            const auto [b, e] = chunk(c);
            missing_[c] -= std::min(e, offset + count) - std::max(b, offset);
        }
        if (overlap_) advance(false);
    }
    void finish_sum() override {
        const Timer timer(waiting_seconds_);
        advance(true);
        if (std::find(done_.begin(), done_.end(), false) != done_.end())
            throw std::logic_error("prodeb: MpiGradientExchange: part of the last sample's gradient was never reported final");
        if (rank_ + 1 < size_) check(MPI_Waitall(int(sent_.size()), sent_.data(), MPI_STATUSES_IGNORE), "MPI_Waitall (send)");
        for (std::size_t c = 0; c < done_.size(); ++c) {  // the total, from the end of the chain
            const auto [b, e] = chunk(c);
            check(MPI_Bcast(pending_.total.data() + b, int(e - b), MPI_FLOAT, int(size_) - 1, comm_), "MPI_Bcast (gradient)");
        }
        pending_ = {};
    }

    /// Seconds this process spent in the exchange after its backward (waiting for the chain and
    /// the broadcast, adding, gathering statistics), and during it (the overlapped part).
    double waiting_seconds() const noexcept { return waiting_seconds_; }
    double overlapped_seconds() const noexcept { return overlapped_seconds_; }

    void gather_statistics(std::span<const double> local, std::span<double> all) override {
        const Timer timer(waiting_seconds_);
        const std::size_t batch = all.size() / prodebnet::sample_statistics;
        std::vector<int> counts(size_), offsets(size_);
        for (std::size_t p = 0; p < size_; ++p) {
            const prodebnet::BatchShare s = prodebnet::batch_share(batch, p, size_);
            counts[p] = int(s.size() * prodebnet::sample_statistics);
            offsets[p] = int(s.begin * prodebnet::sample_statistics);
        }
        if (local.size() != std::size_t(counts[rank_])) throw std::invalid_argument("prodeb: MpiGradientExchange: statistics of another share");
        check(MPI_Allgatherv(local.data(), counts[rank_], MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE, comm_),
              "MPI_Allgatherv (statistics)");
    }

private:
    static constexpr std::size_t max_chunks = 32767;  // MPI_TAG_UB is at least this
    struct Timer {  // adds the seconds of its lifetime to `total`
        double& total;
        double start = MPI_Wtime();
        explicit Timer(double& t) : total(t) {}
        ~Timer() { total += MPI_Wtime() - start; }
    };

    std::pair<std::size_t, std::size_t> chunk(std::size_t c) const {
        return {c * chunk_used_, std::min(pending_.n, (c + 1) * chunk_used_)};
    }
    /// Combines every chunk whose floats are all final and whose prefix has arrived (waiting for
    /// the prefix when `wait`): prefix + this process's samples in order, sent on to the successor.
    void advance(bool wait) {
        for (std::size_t c = 0; c < done_.size(); ++c) {
            if (done_[c] || missing_[c] != 0) continue;
            if (rank_ > 0) {
                int arrived = 1;
                if (wait) check(MPI_Wait(&received_[c], MPI_STATUS_IGNORE), "MPI_Wait (receive)");
                else check(MPI_Test(&received_[c], &arrived, MPI_STATUS_IGNORE), "MPI_Test (receive)");
                if (!arrived) continue;
            }
            const auto [b, e] = chunk(c);
            float* total = pending_.total.data();
            if (rank_ == 0) std::fill(total + b, total + e, 0.0f);
            prodebnet::add_samples_in_order(pending_.local, pending_.n, pending_.total, b, e);
            if (rank_ + 1 < size_) check(MPI_Isend(total + b, int(e - b), MPI_FLOAT, int(rank_) + 1, int(c), comm_, &sent_[c]), "MPI_Isend");
            done_[c] = true;
        }
    }

    MPI_Comm comm_;
    std::size_t chunk_, rank_ = 0, size_ = 1;
    bool overlap_;
    double waiting_seconds_ = 0, overlapped_seconds_ = 0;
    std::size_t samples_ = 0, chunk_used_ = 1;
    std::vector<MPI_Request> received_, sent_;
    std::vector<std::size_t> missing_;
    std::vector<bool> done_;
};

}  // namespace mpi
PRODEB_END_NAMESPACE
