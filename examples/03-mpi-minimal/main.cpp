// The smallest complete sort-last program: every rank makes a partial image
// (a translucent square of its own colour, rank 0 in front) and one call
// composites them; rank 0 writes composite.ppm and prints the statistics.
// Run: mpiexec -n 4 build/bin/dsh-mpi-minimal
#include <mpi.h>

#include <cstdio>

#include "dsh/mpi/compositor.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  try {
    const int width = 256, height = 256;
    // This rank's partial image, premultiplied RGBA: a square offset by rank.
    dsh::image<dsh::rgba32f> partial(width, height);
    const int x0 = 20 + 160 * rank / size, y0 = 30 + 120 * rank / size;
    const float alpha = 0.6f, red = float(rank % 3 == 0), green = float(rank % 3 == 1), blue = float(rank % 3 == 2);
    for (int y = y0; y < y0 + 100; ++y)
      for (int x = x0; x < x0 + 100; ++x) partial.at(x, y) = {alpha * red, alpha * green, alpha * blue, alpha};

    dsh::mpi::compositor compositor(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {8, 8},
                                                     .wire = dsh::wire::rgba16f, .result = dsh::result::gather(0)});
    const int visibility_position = rank;  // rank 0 is in front
    const dsh::mpi::frame frame = compositor.composite(partial, visibility_position);

    if (rank == 0) {
      std::FILE* f = std::fopen("composite.ppm", "wb");
      std::fprintf(f, "P6 %d %d 255\n", width, height);
      for (const dsh::rgba32f& p : frame.final_image.pixels()) {  // over a white background
        const float c[3] = {p.r + (1 - p.a), p.g + (1 - p.a), p.b + (1 - p.a)};
        for (float v : c) std::fputc(int(v * 255.0f + 0.5f), f);
      }
      std::fclose(f);
      std::printf("wrote composite.ppm; %s\n", frame.stats.to_json().c_str());
    }
  } catch (const dsh::error& e) {  // the same error on every rank, no hang
    std::fprintf(stderr, "rank %d: %s\n", rank, e.what());
    MPI_Finalize();
    return 1;
  }
  MPI_Finalize();
  return 0;
}
