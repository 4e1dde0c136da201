// examples/bench/smpi_waitsome.cpp — why dsh/mpi/chunked.hpp waits with
// MPI_Waitany under SimGrid: a gather to rank 0 (one MPI_Irecv per other
// rank, every other rank one MPI_Isend), repeated, completed by one of
//   waitsome  MPI_Waitsome in a loop until every receive is done (as dsh does
//             with real MPI),
//   waitany   MPI_Waitany in a loop,
//   waitall   one MPI_Waitall.
// It prints, per block of repetitions, the host seconds the block took
// (std::chrono, real time) and the simulated seconds of one repetition
// (MPI_Wtime at rank 0, median of the block). Under SimGrid 3.32 the
// waitsome blocks take longer and longer host time and the others do not:
// SimGrid's MPI_Waitsome tests every other pending request after its wait,
// and each test stays in the rank's list of activities until the rank exits.
// Not built by CMake; from the repository root, for SimGrid:
//   smpicxx -O2 examples/bench/smpi_waitsome.cpp -o /tmp/smpi_waitsome
//   smpirun -np 32 -platform examples/bench/platforms/modern-100g.xml
//     -hostfile examples/bench/platforms/hosts-modern.txt --cfg=smpi/host-speed:1Gf
//     --cfg=smpi/simulate-computation:yes --cfg=smpi/test:1e-7 --log=root.thres:critical
//     /tmp/smpi_waitsome waitsome 4 600 100000
// (one command line; smpi/test:0 leaks the same way).
// usage: smpi_waitsome waitsome|waitany|waitall BLOCKS REPETITIONS BYTES
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  if (argc != 5) {
    if (me == 0) std::fprintf(stderr, "usage: smpi_waitsome waitsome|waitany|waitall BLOCKS REPETITIONS BYTES\n");
    MPI_Finalize();
    return 2;
  }
  const char* how = argv[1];
  const int blocks = std::atoi(argv[2]), repetitions = std::atoi(argv[3]), bytes = std::atoi(argv[4]);
  const int senders = me == 0 ? n - 1 : 0;
  std::vector<char> message(std::size_t(bytes), 1), all(std::size_t(bytes) * std::size_t(std::max(senders, 1)));
  std::vector<MPI_Request> receives(static_cast<std::size_t>(senders));
  std::vector<int> indices(static_cast<std::size_t>(senders) + 1);
  for (int b = 0; b < blocks; ++b) {
    const auto host0 = std::chrono::steady_clock::now();
    std::vector<double> simulated;
    for (int r = 0; r < repetitions; ++r) {
      MPI_Barrier(MPI_COMM_WORLD);
      const double t0 = MPI_Wtime();
      if (me == 0) {
        for (int q = 1; q < n; ++q)
          MPI_Irecv(all.data() + std::size_t(q - 1) * std::size_t(bytes), bytes, MPI_BYTE, q, 5, MPI_COMM_WORLD,
                    &receives[std::size_t(q - 1)]);
        if (std::strcmp(how, "waitall") == 0) {
          MPI_Waitall(senders, receives.data(), MPI_STATUSES_IGNORE);
        } else {
          for (int left = senders; left > 0;) {
            int done = 0;
            if (std::strcmp(how, "waitany") == 0) {
              MPI_Waitany(senders, receives.data(), &indices[0], MPI_STATUS_IGNORE);
              done = 1;
            } else {
              MPI_Waitsome(senders, receives.data(), &done, indices.data(), MPI_STATUSES_IGNORE);
            }
            left -= done;
          }
        }
      } else {
        MPI_Request send = MPI_REQUEST_NULL;
        MPI_Isend(message.data(), bytes, MPI_BYTE, 0, 5, MPI_COMM_WORLD, &send);
        MPI_Wait(&send, MPI_STATUS_IGNORE);
      }
      simulated.push_back(MPI_Wtime() - t0);
    }
    const double host = std::chrono::duration<double>(std::chrono::steady_clock::now() - host0).count();
    std::nth_element(simulated.begin(), simulated.begin() + std::ptrdiff_t(simulated.size() / 2), simulated.end());
    if (me == 0)
      std::printf("%s block %d: %.2f s of host time, %.1f us simulated per gather (median)\n", how, b, host,
                  1e6 * simulated[simulated.size() / 2]);
  }
  MPI_Finalize();
  return 0;
}
