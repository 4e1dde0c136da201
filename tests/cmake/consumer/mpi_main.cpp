// Built against the installed package's dsh::mpi: the MPI headers compile in
// a user's program, and it runs under mpiexec. Each rank takes every size-th
// tile of a screen; the tiles' areas, summed over ranks, are the screen's.
#include <mpi.h>

#include <cstdint>
#include <cstdio>

#include <dsh/mpi/compositor.hpp>
#include <dsh/mpi/exchange.hpp>
#include <dsh/tiling.hpp>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const dsh::tiling tiles(64, 48, 4, 3);
  long long mine = 0, total = 0;
  for (int d = rank; d < tiles.count(); d += size) mine += dsh::intersect(tiles.tile(d), tiles.screen()).area();
  MPI_Allreduce(&mine, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  const bool ok = total == tiles.screen().area();
  if (rank == 0) std::printf("consumer-mpi %s: %d ranks, %lld of %lld pixels\n", ok ? "ok" : "FAILED", size, total,
                             (long long)tiles.screen().area());
  MPI_Finalize();
  return ok ? 0 : 1;
}
