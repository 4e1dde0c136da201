// The example compositor (binary_swap.hpp) under dsh::testing's MPI property:
// on random layouts with one rank per process and random premultiplied
// partials, rank 0's image must equal the serial front-to-back composite
// within composite_error_bound. Run under mpiexec at any n:
//
//   mpiexec -n 4 ./property-bswap                  # exit 0: the property held
//   mpiexec -n 4 ./property-bswap-planted          # exit 1, with the shrunk counterexample
//   mpiexec -n 4 ./property-bswap --write-schedule DIR
//        # also runs the compositor once on a fixed layout and writes the schedule it ran
//        # (DIR/layout.json, DIR/schedule.json) for dsh-check
//
// RC_PARAMS="max_success=200" runs more cases; rapidcheck prints a seed to rerun a failure.
#include <mpi.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <dsh/json.hpp>
#include <dsh/testing/mpi.hpp>

#include "binary_swap.hpp"

namespace {

// dsh's types in, the example's plain buffers through, dsh's types out.
dsh::image<dsh::rgba32f> run_binary_swap(MPI_Comm comm, const dsh::layout& l, const dsh::image<dsh::rgba32f>& mine,
                                         std::vector<example::receive_record>* log = nullptr, example::box* owned = nullptr) {
  example::framebuffer f{l.width, l.height, std::vector<float>(4 * std::size_t(l.width) * std::size_t(l.height), 0.0f)};
  const dsh::rect r = mine.bounds();
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) {
      const dsh::rgba32f p = mine.const_view().at(x, y);
      const float v[4] = {p.r, p.g, p.b, p.a};
      std::memcpy(f.at(x, y), v, sizeof v);
    }
  example::framebuffer out = example::composite(comm, l.order, std::move(f), log, owned);
  dsh::image<dsh::rgba32f> result(l.width, l.height);
  for (int y = 0; y < l.height; ++y)
    for (int x = 0; x < l.width; ++x) {
      const float* p = out.at(x, y);
      result.view().at(x, y) = dsh::rgba32f{p[0], p[1], p[2], p[3]};
    }
  return result;
}

// One run on a fixed layout (every rank overlapping its neighbours), its
// receives gathered into the schedule it ran, written with the layout.
void write_schedule(MPI_Comm comm, const std::string& dir) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  dsh::layout l;
  l.width = 24 + 8 * n;
  l.height = 16;
  for (int q = 0; q < n; ++q) {
    l.rects.push_back({4 * q, 2, 4 * q + 24, 14});
    l.order.push_back(q);  // front to back by rank
  }
  dsh::image<dsh::rgba32f> mine(l.rects[std::size_t(me)]);
  for (auto& p : mine.pixels()) p = {0.1f * float(me + 1) / float(n), 0.2f, 0.05f, 0.5f};
  std::vector<example::receive_record> log;
  example::box owned;
  (void)run_binary_swap(comm, l, mine, &log, &owned);
  // Every rank's receives and final region, to rank 0: 9 ints per receive.
  std::vector<int> mine_rows;
  for (const auto& r : log)
    mine_rows.insert(mine_rows.end(), {r.stage, r.src, r.dst, r.region.x0, r.region.y0, r.region.x1, r.region.y1, r.src_in_front ? 1 : 0, 0});
  mine_rows.insert(mine_rows.end(), {-1, me, me, owned.x0, owned.y0, owned.x1, owned.y1, 0, 1});  // the owner row
  int count = int(mine_rows.size());
  std::vector<int> counts(static_cast<std::size_t>(n)), offsets(static_cast<std::size_t>(n));
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  int total = 0;
  for (int q = 0; q < n; ++q) offsets[std::size_t(q)] = total, total += counts[std::size_t(q)];
  std::vector<int> rows(static_cast<std::size_t>(std::max(total, 1)));
  MPI_Gatherv(mine_rows.data(), count, MPI_INT, rows.data(), counts.data(), offsets.data(), MPI_INT, 0, comm);
  if (me != 0) return;
  dsh::schedule s;
  s.method = "example binary swap";
  s.ranks = n;
  s.width = l.width;
  s.height = l.height;
  for (int i = 0; i + 9 <= total; i += 9) {
    const int* r = rows.data() + i;
    const dsh::rect region{r[3], r[4], r[5], r[6]};
    if (r[8] == 1) {
      if (!region.empty()) s.owners.push_back({region, r[1]});
    } else {
      s.tasks.push_back({0, r[0], r[1], r[2], region, r[7] == 1});
    }
  }
  std::ofstream(dir + "/layout.json") << dsh::to_json(l).dump(1) << "\n";
  std::ofstream(dir + "/schedule.json") << dsh::to_json(s).dump(1) << "\n";
  std::printf("wrote %s/layout.json and %s/schedule.json (%zu tasks)\n", dir.c_str(), dir.c_str(), s.tasks.size());
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  if (argc == 3 && std::string(argv[1]) == "--write-schedule") write_schedule(MPI_COMM_WORLD, argv[2]);
  const bool ok = dsh::testing::check_mpi_compositor<dsh::rgba32f>(
      MPI_COMM_WORLD, "binary swap equals the front-to-back composite",
      [](MPI_Comm comm, const dsh::layout& l, const dsh::image<dsh::rgba32f>& mine) { return run_binary_swap(comm, l, mine); },
      {.max_ranks = 8, .max_side = 24, .tolerance = {}, .hard_cases = true, .deep_stacks = false, .max_deep_ranks = 0});
  MPI_Finalize();
  return ok ? 0 : 1;
}
