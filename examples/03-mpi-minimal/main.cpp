// The smallest complete sort-last program: every rank renders a partial
// image (a translucent square of its own colour, rank 0 in front) into its
// own frame buffer, as a renderer would: rows padded to a pitch wider than
// the screen, and only the square, its bounding rect, handed to dsh (a view
// of the buffer, no copy; dsh reads nothing outside it). One call composites
// them over a white background into an 8-bit image (rounded once, to
// nearest); rank 0 writes composite.ppm and prints the statistics.
// Run: mpiexec -n 4 build/bin/dsh-mpi-minimal
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "dsh/mpi/compositor.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  try {
    const int width = 256, height = 256;
    // This rank's frame buffer, premultiplied RGBA floats, rows padded to
    // 320 pixels (5 KiB: a GPU surface's or an aligned allocation's pitch);
    // dsh::rgba32f is four floats, so a float buffer of 4 per pixel is the same.
    const std::ptrdiff_t pitch = 320;
    std::vector<dsh::rgba32f> framebuffer(std::size_t(pitch) * height);
    const int x0 = 20 + 160 * rank / size, y0 = 30 + 120 * rank / size;
    const float alpha = 0.6f, red = float(rank % 3 == 0), green = float(rank % 3 == 1), blue = float(rank % 3 == 2);
    for (int y = y0; y < y0 + 100; ++y)
      for (int x = x0; x < x0 + 100; ++x)
        framebuffer[std::size_t(y * pitch + x)] = {alpha * red, alpha * green, alpha * blue, alpha};
    // Only what this rank drew: its bounding rect {x0, y0, x1, y1} on the
    // screen, from the buffer's pixel at (x0, y0), a pitch between rows.
    const dsh::rect drawn{x0, y0, x0 + 100, y0 + 100};
    const dsh::image_view<const dsh::rgba32f> partial(&framebuffer[std::size_t(y0 * pitch + x0)], drawn, pitch);

    dsh::mpi::compositor compositor(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {8, 8},
                                                     .wire = dsh::wire::rgba16f, .result = dsh::mpi::result::gather(0),
                                                     .width = width, .height = height,
                                                     .final_format = dsh::format::rgba8, .background = {1, 1, 1, 1}});
    const int visibility_position = rank;  // rank 0 is in front
    const dsh::mpi::frame frame = compositor.composite(partial, visibility_position);

    if (rank == 0) {
      std::FILE* f = std::fopen("composite.ppm", "wb");
      std::fprintf(f, "P6 %d %d 255\n", width, height);
      for (const dsh::rgba8& p : frame.final_image.as<dsh::rgba8>().pixels())  // opaque: the background is
        for (std::uint8_t c : {p.r, p.g, p.b}) std::fputc(c, f);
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
