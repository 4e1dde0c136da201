// Frames that must not depend on MPI buffering: this test's build sends with
// MPI_Issend (DSH_MPI_SYNCHRONOUS_SENDS, dsh/mpi/chunked.hpp), so that every
// send completes only once its receive is posted, as MPI allows of any send
// and as large sends behave anyway. Every method (DSH at up to 32x32 tiles),
// float and rgba8 wires, gathered and distributed, on one compositor per
// configuration, large overlapping partials of another layout each frame,
// and each rank sleeping a random 0-2 ms before each frame so that the
// ranks reach their stages in varying orders. Before the executor posted
// every receive ahead of blocking on its own sends, this hung at n = 6 in
// every run (and the benchmark at real n = 4, without MPI_Issend): a rank
// blocked on a send whose receiver waited, through a third rank, for a
// receive the blocked rank had not posted. ctest's timeout fails a hang.
// Every gathered image must also be within rounding of a long-double
// front-to-back composite of the partials (a reference that is not the
// executor).
// usage: test_no_deadlock [frames per configuration [width height]]
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common.hpp"
#include "dsh/mpi/compositor.hpp"

using dsh_mpi_test::checker;
using dsh_mpi_test::scene;

namespace {

// Max abs difference (colour or alpha) from the long-double front-to-back
// composite of s's partials over background, in s's visibility order.
double worst_difference(const scene& s, const dsh::image<dsh::rgba32f>& result) {
  std::vector<int> by_position(s.order.size());
  for (std::size_t q = 0; q < s.order.size(); ++q) by_position[std::size_t(s.order[q])] = int(q);
  double worst = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      long double c[4] = {0, 0, 0, 0};
      for (auto it = by_position.rbegin(); it != by_position.rend(); ++it) {
        const dsh::rgba32f p = s.frames[std::size_t(*it)].at(x, y);
        const long double t = 1.0L - p.a;
        c[0] = p.r + t * c[0], c[1] = p.g + t * c[1], c[2] = p.b + t * c[2], c[3] = p.a + t * c[3];
      }
      const dsh::rgba32f r = result.at(x, y);
      const float got[4] = {r.r, r.g, r.b, r.a};
      for (int k = 0; k < 4; ++k) worst = std::max(worst, double(std::fabs(got[k] - c[k])));
    }
  return worst;
}

// n partials on a w x h screen, each filling the screen less random margins
// (up to a third of it on each side), in a random visibility order.
scene overlapping_scene(unsigned seed, int n, int w, int h) {
  std::mt19937 g(seed);
  auto upto = [&](int k) { return int(g() % unsigned(k + 1)); };
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  scene s;
  s.width = w, s.height = h;
  s.order.resize(std::size_t(n));
  for (int q = 0; q < n; ++q) s.order[std::size_t(q)] = q;
  std::shuffle(s.order.begin(), s.order.end(), g);
  for (int q = 0; q < n; ++q) {
    dsh::image<dsh::rgba32f> f(w, h);
    const int x0 = upto(w / 3), y0 = upto(h / 3), x1 = w - upto(w / 3), y1 = h - upto(h / 3);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const float a = 0.05f + 0.9f * u(g);
        f.at(x, y) = {a * u(g), a * u(g), a * u(g), a};
      }
    s.frames.push_back(std::move(f));
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const MPI_Comm world = MPI_COMM_WORLD;
  int me = 0, n = 1;
  MPI_Comm_rank(world, &me);
  MPI_Comm_size(world, &n);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 6;
  const int root = n - 1;
  checker check{me, 0};
  std::mt19937 sleepy(977u + unsigned(me));
  long long composited = 0;
  try {
    struct config {
      const dsh::strategy* m;
      int tiles;
    };
    const config configs[] = {{&dsh::method::dsh_rf, 16}, {&dsh::method::dsh_rf, 32}, {&dsh::method::dsh_sf, 16},
                              {&dsh::method::dsh_rf, 2},  {&dsh::method::dsh_rf, 8},  {&dsh::method::dsh_sf, 2},
                              {&dsh::method::bswap, 1},   {&dsh::method::radixk, 1},  {&dsh::method::direct, 4},
                              {&dsh::method::tree, 1}};
    for (const config& cf : configs)
      for (const dsh::format wire : {dsh::format::rgba32f, dsh::format::rgba8})
        for (const bool gather : {true, false}) {
          const int w = argc > 2 ? std::atoi(argv[2]) : 192, h = argc > 3 ? std::atoi(argv[3]) : 160;
          const dsh::mpi::options o{.method = *cf.m, .tiles = {cf.tiles, cf.tiles}, .wire = wire,
                                    .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                    .width = w, .height = h};
          dsh::mpi::compositor c(world, o);
          dsh::mpi::frame f;
          for (int k = 0; k < frames; ++k) {
            // Large overlapping partials, another layout each frame: each rank's
            // rect the screen less random margins of up to a third of it, as
            // the blocks of a volume project.
            const scene s = overlapping_scene(4000u + unsigned(k) * 31u + unsigned(cf.tiles), n, w, h);
            std::this_thread::sleep_for(std::chrono::microseconds(sleepy() % 2000));
            c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], f);
            ++composited;
            if (gather && me == root) {
              const double worst = worst_difference(s, f.final_image.as<dsh::rgba32f>());
              const double allowed = wire == dsh::format::rgba8 ? 2.0 * n / 255.0 : 1e-5;
              check(worst <= allowed, std::string(cf.m->name) + " " + std::to_string(cf.tiles) + "x" +
                                          std::to_string(cf.tiles) + (wire == dsh::format::rgba8 ? " rgba8" : " rgba32f") +
                                          " frame " + std::to_string(k) + ": off the front-to-back composite by " +
                                          std::to_string(worst));
            }
          }
        }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: unexpected exception: %s\n", me, e.what());
    MPI_Abort(world, 3);
  }
  const int failures = check.total(world);
  if (me == 0)
    std::printf("test_no_deadlock: %d ranks, %lld frames, %s\n", n, composited, failures ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return failures ? 1 : 0;
}
