// Large screens composite (issue 10): messages over 2^31 bytes go in chunks.
// At n ranks, rank 0's partial is a small block and every other rank's
// covers the whole W x H screen with one constant premultiplied pixel, so
// the exchange moves whole-screen messages; the gathered rgba32f image is
// checked pixel by pixel against the over of the constants, and each frame's
// time and each rank's peak memory are printed. The first frame pays for
// first-touching its buffers; later ones reuse them (composite_into).
//   mpiexec -n 2 large_screen 12000 12000 tree 1073741824 3   (2.3 GB messages, 1 GiB chunks, 3 frames)
//   mpiexec -n 2 large_screen 1024 1024 dsh-rf 65536          (the ctest smoke run)
#include <mpi.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include "dsh/mpi/compositor.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  if (argc < 4) {
    if (me == 0) std::fprintf(stderr, "usage: large_screen W H METHOD [MAX_MESSAGE_BYTES [FRAMES]]\n");
    MPI_Finalize();
    return 2;
  }
  const int width = std::atoi(argv[1]), height = std::atoi(argv[2]);
  int failures = 0;
  try {
    dsh::mpi::options o{.method = dsh::find_strategy(argv[3]), .width = width, .height = height};
    if (argc > 4) o.max_message_bytes = std::size_t(std::atoll(argv[4]));
    const int frames = argc > 5 ? std::atoi(argv[5]) : 1;
    const auto constant = [](int q) {
      const float a = 0.25f + 0.5f * float(q % 2);
      return dsh::rgba32f{0.5f * a, 0.25f * a, 0.125f * a, a};
    };
    const dsh::rect block{0, 0, std::min(width, 1000), std::min(height, 1000)};
    dsh::image<dsh::rgba32f> partial(me == 0 ? block : dsh::rect{0, 0, width, height});
    for (dsh::rgba32f& p : partial.pixels()) p = constant(me);
    dsh::mpi::compositor c(MPI_COMM_WORLD, o);
    dsh::mpi::frame f;
    std::string seconds;
    for (int k = 0; k < frames; ++k) {
      MPI_Barrier(MPI_COMM_WORLD);
      const double t0 = MPI_Wtime();
      c.composite_into(partial, me, f);  // rank 0 in front
      seconds += (k ? ", " : "") + std::to_string(MPI_Wtime() - t0).substr(0, 5) + " s";
    }
    if (me == 0) {
      // Front to back: inside the block all n constants, outside it ranks 1..n-1.
      auto expected = [&](int first) {
        double r = 0, a = 0;
        for (int q = n - 1; q >= first; --q) {
          const dsh::rgba32f p = constant(q);
          r = p.r + (1.0 - p.a) * r;
          a = p.a + (1.0 - p.a) * a;
        }
        return std::pair<double, double>{r, a};
      };
      const dsh::image<dsh::rgba32f>& img = f.final_image.as<dsh::rgba32f>();
      double worst = 0;
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
          const auto [r, a] = expected(block.contains(x, y) ? 0 : 1);
          const dsh::rgba32f& p = img.at(x, y);
          worst = std::max({worst, std::fabs(p.r - r), std::fabs(p.a - a)});
        }
      if (!(worst <= 1e-6)) ++failures;
      std::printf("large_screen: %dx%d rgba32f, %s, n = %d, chunks of %zu bytes: %s, worst error %.2g, %s\n", width,
                  height, argv[3], n, o.max_message_bytes, seconds.c_str(), worst, failures ? "FAILED" : "ok");
      std::printf("stats %s\n", f.stats.to_json().c_str());
    }
  } catch (const std::exception& e) {
    std::printf("rank %d: error: %s\n", me, e.what());
    failures = 1;
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("rank %d: peak resident memory %.2f GiB\n", me, double(usage.ru_maxrss) / (1024.0 * 1024.0));
  MPI_Allreduce(MPI_IN_PLACE, &failures, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return failures ? 1 : 0;
}
