// examples/bench/smpi_call_cost.cpp — what a message costs when each one is
// an MPI call of its own, against one collective that moves the same bytes.
// The numbers behind two choices in dsh/mpi (docs/design.md, steps 3 and 7):
//  * gather: rank 0 posts one MPI_Irecv per rank (and MPI_Waitall), against
//    one MPI_Gatherv of the same messages;
//  * tight rects: every rank exchanges a small message with its `peers`
//    nearest ranks by MPI_Isend/MPI_Irecv, against one MPI_Alltoallv with
//    zero counts for the others.
// Times are the most any rank took (max over ranks), per repetition.
// Not built by CMake: it is for SimGrid (or any MPI), from the repository root:
//   smpicxx -O2 examples/bench/smpi_call_cost.cpp -o /tmp/smpi_call_cost
//   smpirun -np 1024 -platform examples/bench/platforms/paper-myrinet2000.xml
//     -hostfile examples/bench/platforms/hosts-paper.txt --cfg=smpi/host-speed:1Gf
//     --cfg=smpi/simulate-computation:yes --cfg=smpi/coll-selector:mpich --cfg=smpi/test:1e-7
//     --log=root.thres:critical /tmp/smpi_call_cost 4096 0 64
// (one command line; the bench's own SimGrid runs use these flags, docs/benchmarks/runs.md)
// usage: smpi_call_cost GATHER_BYTES PEERS PEER_BYTES   (PEERS = 0: the gather only)
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {
double max_over_ranks(double seconds) {
  double most = 0;
  MPI_Allreduce(&seconds, &most, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return most;
}
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const int gather_bytes = argc > 1 ? std::atoi(argv[1]) : 4096;
  const int peers = argc > 2 ? std::atoi(argv[2]) : 32;
  const int peer_bytes = argc > 3 ? std::atoi(argv[3]) : 64;
  const std::size_t gathered = me == 0 ? std::size_t(gather_bytes) * std::size_t(n) : 0;
  std::vector<char> out(std::size_t(gather_bytes), 1);
  std::vector<char> in(gathered);
  const std::size_t ranks = static_cast<std::size_t>(n);
  std::vector<int> counts(ranks, gather_bytes), displs(ranks);
  for (int q = 0; q < n; ++q) displs[std::size_t(q)] = q * gather_bytes;
  // The band of peers: up to peers / 2 on each side (fewer when n is small).
  std::vector<int> sc(ranks, 0), sd(ranks, 0);
  for (int k = 1; k <= peers / 2 && 2 * k < n; ++k) {
    sc[std::size_t((me + k) % n)] = peer_bytes;
    sc[std::size_t((me - k + n) % n)] = peer_bytes;
  }
  int total = 0;
  for (int q = 0; q < n; ++q) {
    sd[std::size_t(q)] = total;
    total += sc[std::size_t(q)];
  }
  std::vector<char> pout(std::size_t(total) + 1, 2), pin(std::size_t(total) + 1);
  for (int rep = 0; rep < 3; ++rep) {
    MPI_Barrier(MPI_COMM_WORLD);
    double t0 = MPI_Wtime();
    if (me == 0) {
      std::vector<MPI_Request> r(std::size_t(n > 1 ? n - 1 : 0));
      for (int q = 1; q < n; ++q)
        MPI_Irecv(in.data() + std::size_t(q) * std::size_t(gather_bytes), gather_bytes, MPI_BYTE, q, 1, MPI_COMM_WORLD,
                  &r[std::size_t(q - 1)]);
      MPI_Waitall(int(r.size()), r.data(), MPI_STATUSES_IGNORE);
    } else {
      MPI_Send(out.data(), gather_bytes, MPI_BYTE, 0, 1, MPI_COMM_WORLD);
    }
    const double p2p_gather = max_over_ranks(MPI_Wtime() - t0);
    MPI_Barrier(MPI_COMM_WORLD);
    t0 = MPI_Wtime();
    MPI_Gatherv(out.data(), gather_bytes, MPI_BYTE, in.data(), counts.data(), displs.data(), MPI_BYTE, 0, MPI_COMM_WORLD);
    const double gatherv = max_over_ranks(MPI_Wtime() - t0);
    if (peers == 0) {  // the gather only (SimGrid simulates MPI_Alltoallv with a message to every rank: slow to run)
      if (me == 0)
        std::printf("n = %d: gather of %d B: a receive per rank %.3f ms, one MPI_Gatherv %.3f ms\n", n, gather_bytes,
                    1e3 * p2p_gather, 1e3 * gatherv);
      continue;
    }
    MPI_Barrier(MPI_COMM_WORLD);
    t0 = MPI_Wtime();
    std::vector<MPI_Request> r;
    for (int q = 0; q < n; ++q)
      if (sc[std::size_t(q)] != 0) {
        r.emplace_back();
        MPI_Irecv(pin.data() + sd[std::size_t(q)], sc[std::size_t(q)], MPI_BYTE, q, 2, MPI_COMM_WORLD, &r.back());
      }
    for (int q = 0; q < n; ++q)
      if (sc[std::size_t(q)] != 0) {
        r.emplace_back();
        MPI_Isend(pout.data() + sd[std::size_t(q)], sc[std::size_t(q)], MPI_BYTE, q, 2, MPI_COMM_WORLD, &r.back());
      }
    MPI_Waitall(int(r.size()), r.data(), MPI_STATUSES_IGNORE);
    const double p2p_peers = max_over_ranks(MPI_Wtime() - t0);
    MPI_Barrier(MPI_COMM_WORLD);
    t0 = MPI_Wtime();
    MPI_Alltoallv(pout.data(), sc.data(), sd.data(), MPI_BYTE, pin.data(), sc.data(), sd.data(), MPI_BYTE, MPI_COMM_WORLD);
    const double alltoallv = max_over_ranks(MPI_Wtime() - t0);
    if (me == 0)
      std::printf("n = %d: gather of %d B: a receive per rank %.3f ms, one MPI_Gatherv %.3f ms; "
                  "%d peers x %d B: point to point %.3f ms, one MPI_Alltoallv %.3f ms\n",
                  n, gather_bytes, 1e3 * p2p_gather, 1e3 * gatherv, peers, peer_bytes, 1e3 * p2p_peers, 1e3 * alltoallv);
  }
  MPI_Finalize();
  return 0;
}
