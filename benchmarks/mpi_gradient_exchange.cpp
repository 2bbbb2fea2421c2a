// SPDX-License-Identifier: MIT
// mpirun -np N build-mpi/benchmarks/bench_gradient_exchange [FLOATS...] (a -DPRODEB_WITH_MPI=ON
// build): the wall time of one data-parallel gradient sum (interop/mpi.hpp's MpiGradientExchange:
// the chain in sample order, then the broadcast) of FLOATS floats, one sample per process and no
// compute, so the exchange alone; by default ProDebNet's training gradients at C = 16, 32 and 64.
// Median of 21 sums after 3 warm-up ones, each timed from a barrier to the slowest process's end.
#include <prodeb/interop/mpi.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

int main(int argc, char** argv) {
    prodeb::mpi::MpiSession session;
    if (!session.active()) {
        std::fprintf(stderr, "bench_gradient_exchange: run it under mpirun, e.g. mpirun -np 2 %s\n", argv[0]);
        return 2;
    }
    std::vector<std::size_t> sizes;
    for (int i = 1; i < argc; ++i) sizes.push_back(std::strtoull(argv[i], nullptr, 10));
    if (sizes.empty()) sizes = {350274, 1397890, 5585154};  // C = 16, 32, 64 (Trainer's gradient floats)
    const int rank = int(session.rank()), n = int(session.size());
    {
        prodeb::mpi::MpiGradientExchange exchange;
        if (rank == 0) std::printf("%d processes; floats | MiB | median ms | effective GB/s (one pass)\n", n);
        for (const std::size_t floats : sizes) {
            std::vector<float> local(floats, 1.0f + float(rank)), total(floats);
            std::vector<double> times;
            for (int k = 0; k < 24; ++k) {
                MPI_Barrier(MPI_COMM_WORLD);
                const double t0 = MPI_Wtime();
                exchange.sum_in_sample_order(local, floats, total);
                double t = MPI_Wtime() - t0, slowest = 0;
                MPI_Allreduce(&t, &slowest, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
                if (k >= 3) times.push_back(slowest);
            }
            const float expected = float(n) * float(n + 1) / 2.0f;  // 1 + 2 + ... + n
            if (total.front() != expected || total.back() != expected) {
                std::fprintf(stderr, "bench_gradient_exchange: wrong sum %g, expected %g\n", double(total.front()), double(expected));
                return 1;
            }
            std::nth_element(times.begin(), times.begin() + long(times.size() / 2), times.end());
            const double ms = 1000.0 * times[times.size() / 2], mib = double(floats) * 4.0 / 1048576.0;
            if (rank == 0) std::printf("%zu | %.2f | %.3f | %.2f\n", floats, mib, ms, double(floats) * 4.0 / (ms * 1e6));
        }
    }
    return 0;
}
