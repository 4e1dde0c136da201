// Hostile input to the MPI layer (issue 10): large messages, failures inside
// the exchange, allocation failures and reproducible automatic tiles. Every
// failure must be the same dsh::error on every rank, never a hang (ctest puts
// a timeout on each case). One case per run:
//   chunks      messages above options.max_message_bytes go in chunks: every
//               method x wire x encoding bit for bit as the in-process
//               engine, and the chunk protocol alone at its edge sizes
//   pieces      a piece over 2^32 - 1 bytes (its size field) is the same
//               error everywhere before any buffer is allocated (n = 2)
//   mismatch    a rank whose schedule differs (public exchange and gather; a
//               compositor whose planner reads rank-dependent state): its
//               messages fail to parse on the receiver, and every rank
//               reports that receiver's error
//   cost-model  tiles = auto with a given cost model: no calibration, the
//               estimates are the model's, identical runs agree
//   alloc W H METHOD WIRE STEP   run with rank 1 under `ulimit -v`: it cannot
//               allocate STEP ("working buffer", "gather buffers") of a WxH
//               frame gathered to it; every rank reports that
#include <mpi.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "common.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/mpi/compositor.hpp"

using dsh_mpi_test::checker;
using dsh_mpi_test::same_error_everywhere;
using dsh_mpi_test::scene;

namespace {

template <class Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const dsh::error& e) {
    return e.what();
  }
  return "(no error)";
}

// The largest message of s in the wire format, raw (what a receiver allocates).
std::int64_t largest_message(const dsh::layout& l, const dsh::schedule& s, std::size_t wire_bytes) {
  std::int64_t largest = 0;
  for (const auto& st : dsh::detail::plan_execution(s, l.order).stages)
    for (const auto& mp : st.messages) {
      std::int64_t pixels = 0;
      for (int t : mp.tasks) pixels += s.tasks[std::size_t(t)].region.area();
      largest = std::max(largest, dsh::raw_message_bytes(std::int64_t(mp.tasks.size()), pixels, std::int64_t(wire_bytes)));
    }
  return largest;
}

template <class W>
dsh::image<dsh::rgba32f> in_process(const dsh::layout& l, const dsh::schedule& s, const scene& sc, dsh::encoding e) {
  const auto v = dsh_mpi_test::views(sc);
  return dsh::serial::composite<dsh::rgba32f, W, dsh::rgba32f>(l, s, std::span<const dsh::image_view<const dsh::rgba32f>>(v),
                                                               dsh::engine_options{.encoding = e});
}

int chunks(MPI_Comm comm, int me, int n, checker& check) {
  // The protocol alone: sizes around the limit, receive buffers exact and larger.
  MPI_Comm pair;
  MPI_Comm_dup(comm, &pair);
  const std::size_t limit = dsh::mpi::min_max_message_bytes;
  for (const std::size_t bytes : {std::size_t(0), std::size_t(1), limit - 1, limit, limit + 1, 2 * limit, 3 * limit + 7, std::size_t(20000)})
    for (const std::size_t extra : {std::size_t(0), limit + 5}) {
      const int to = (me + 1) % n, from = (me + n - 1) % n;
      std::vector<std::byte> out(bytes), in(bytes + extra + 1);
      for (std::size_t i = 0; i < bytes; ++i) out[i] = std::byte((i * 7 + std::size_t(me)) & 0xff);
      dsh::mpi::chunked_receives receives(pair, 77, limit);
      dsh::mpi::chunked_sends sends(pair, 77, limit);
      receives.post(in.data(), bytes + extra, from);
      sends.post(out.data(), bytes, to);
      std::size_t got = ~std::size_t(0);
      while (receives.wait_some([&](std::size_t, std::size_t b) { got = b; })) {
      }
      sends.wait();
      bool same = got == bytes;
      for (std::size_t i = 0; same && i < bytes; ++i) same = in[i] == std::byte((i * 7 + std::size_t(from)) & 0xff);
      check(same, "chunk protocol: " + std::to_string(bytes) + " bytes into " + std::to_string(bytes + extra));
    }
  MPI_Comm_free(&pair);

  // The compositor, every method, wire and encoding, gathered and distributed.
  const int root = n - 1;
  std::int64_t largest = 0;
  for (const std::size_t chunk : {limit, 4 * limit})
    for (unsigned seed = 0; seed < 2; ++seed) {
      scene s = dsh_mpi_test::make_scene(3000u + 10u * unsigned(n) + seed, n, 64, false, -1, 64, 48);
      if (seed == 1)  // every rank covers the screen (every fifth pixel transparent): large messages
        for (std::size_t q = 0; q < s.frames.size(); ++q)
          for (std::size_t i = 0; i < s.frames[q].pixels().size(); ++i) {
            const float a = i % 5 == q % 5 ? 0.0f : 0.05f * float((i + q) % 19);
            s.frames[q].pixels()[i] = {0.3f * a, 0.5f * a, 0.2f * a, a};
          }
      for (const dsh::strategy& m : dsh::strategies)
        for (const dsh::format wire : {dsh::format::rgba32f, dsh::format::rgba16f, dsh::format::rgba8})
          for (const bool runs : {false, true}) {
            const std::string what = std::string(m.name) + " " + std::string(dsh::to_string(wire)) +
                                     (runs ? " runs" : " raw") + " chunks of " + std::to_string(chunk);
            dsh::mpi::options o{.method = m, .tiles = {3, 2}, .wire = wire,
                                .encoding = runs ? dsh::encoding::active_runs : dsh::encoding::raw,
                                .result = dsh::mpi::result::gather(root), .width = s.width, .height = s.height,
                                .validate = true};
            o.max_message_bytes = chunk;
            dsh::mpi::compositor c(comm, o);
            const dsh::mpi::frame f = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            const dsh::image<dsh::rgba32f> want = dsh::visit_format(
                wire, [&]<class W>() { return in_process<W>(c.last_layout(), c.last_schedule(), s, o.encoding); });
            if (me == root) check(f.final_image.as<dsh::rgba32f>() == want, what + ": differs from the in-process engine");
            // The root planning its own tiles: owners' messages name their
            // regions, in chunks too (point to point: a chunk limit this small
            // rules out the collective gather).
            o.validate = false;
            dsh::mpi::compositor own(comm, o);
            const dsh::mpi::frame h = own.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            o.validate = true;
            if (me == root) check(h.final_image.as<dsh::rgba32f>() == want, what + ": root planning its own tiles differs");
            largest = std::max(largest, largest_message(c.last_layout(), c.last_schedule(), dsh::bytes_per_pixel(wire)));
            o.result = dsh::mpi::result::distributed();
            dsh::mpi::compositor d(comm, o);
            const dsh::mpi::frame g = d.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            const dsh::image<dsh::rgba32f> planned = dsh::visit_format(
                wire, [&]<class W>() { return in_process<W>(d.last_layout(), d.last_schedule(), s, o.encoding); });
            for (const dsh::any_image& piece : g.owned) {
              dsh::image<dsh::rgba32f> expected(piece.bounds());
              dsh::copy_pixels(planned.const_view(), expected.view());
              check(piece.as<dsh::rgba32f>() == expected, what + ": distributed piece differs");
            }
          }
    }
  if (n >= 2) check(largest >= std::int64_t(3 * 4 * limit), "some message spans several chunks (largest " + std::to_string(largest) + " bytes)");

  // The option itself: checked, and part of the fingerprint.
  const scene s = dsh_mpi_test::make_scene(5u, n, 16);
  const auto& mine = s.frames[std::size_t(me)];
  int failures = 0;
  auto expect = [&](const char* label, dsh::mpi::options o, const std::vector<std::string>& words) {
    dsh::mpi::compositor c(comm, o);
    const std::string msg = error_of([&] { (void)c.composite(mine.const_view(), s.order[std::size_t(me)]); });
    if (!same_error_everywhere(msg, words, comm, label)) ++failures;
  };
  dsh::mpi::options tiny{.width = s.width, .height = s.height};
  tiny.max_message_bytes = 100;
  expect("chunk limit too small", tiny, {"options.max_message_bytes = 100", "must be 1024.."});
  if (n >= 2) {
    dsh::mpi::options differs{.width = s.width, .height = s.height};
    if (me == n - 1) differs.max_message_bytes = 4096;
    expect("chunk limit differs", differs,
           {"rank " + std::to_string(n - 1), "options.max_message_bytes = 4096", "differs from rank 0's 1073741824"});
  }
  // The gather's switch to one MPI_Gatherv: checked, and agreed on.
  dsh::mpi::options never{.width = s.width, .height = s.height};
  never.collective_gather_from = 0;
  expect("collective gather threshold below 1", never, {"options.collective_gather_from = 0", "must be >= 1"});
  if (n >= 2) {
    dsh::mpi::options differs{.width = s.width, .height = s.height};
    if (me == n - 1) differs.collective_gather_from = 1;
    expect("collective gather threshold differs", differs,
           {"rank " + std::to_string(n - 1), "options.collective_gather_from = 1", "differs from rank 0's 512"});
  }
  return failures;
}

int pieces(MPI_Comm comm, int me, int n) {
  if (n < 2) return 0;
  // 16400^2 pixels: one region is 4.3e9 bytes in rgba32f. The views are
  // untouched anonymous memory (zero pages), 4 bytes a pixel.
  const int side = 16400;
  const std::size_t bytes = std::size_t(side) * std::size_t(side) * sizeof(dsh::rgba8);
  void* memory = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (memory == MAP_FAILED) {
    std::fprintf(stderr, "rank %d: mmap failed\n", me);
    return 1;
  }
  const dsh::image_view<dsh::rgba8> view(static_cast<dsh::rgba8*>(memory), dsh::rect{0, 0, side, side});
  view.at(0, 0) = {10, 10, 10, 128};
  view.at(side - 1, side - 1) = {10, 10, 10, 128};
  dsh::layout l;
  l.width = l.height = side;
  for (int q = 0; q < n; ++q) l.rects.push_back(view.bounds()), l.order.push_back(q);
  const int owner = dsh::make_plan(dsh::method::tree, l).owners.at(0).owner;
  int failures = 0;
  auto expect = [&](const char* label, const dsh::mpi::options& o, const std::vector<std::string>& words) {
    dsh::mpi::compositor c(comm, o);
    const std::string msg = error_of([&] { (void)c.composite(view, me); });
    if (!same_error_everywhere(msg, words, comm, label)) ++failures;
  };
  const std::string whole = "[0,0," + std::to_string(side) + "," + std::to_string(side) + "]";
  expect("task region over 2^32 bytes", {.method = dsh::method::tree, .width = side, .height = side},
         {"task region " + whole, "4303360000 bytes", "larger than one piece can carry"});
  expect("gathered region over 2^32 bytes",
         {.method = dsh::method::tree, .wire = dsh::format::rgba16f, .result = dsh::mpi::result::gather((owner + 1) % n),
          .width = side, .height = side},
         {"rank " + std::to_string(owner), "owner region " + whole, "4303360000 bytes"});
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  if (usage.ru_maxrss > 512 * 1024) {
    std::fprintf(stderr, "rank %d: peak RSS %ld KiB: something was allocated before the error\n", me, usage.ru_maxrss);
    ++failures;
  }
  munmap(memory, bytes);
  return failures;
}

// A user's planner that reads state differing between ranks (a bug the
// options' fingerprint cannot see): on rank skew_rank its first send of more
// than one row loses a row, so that rank's message is shorter than its
// receiver expects.
const dsh::strategy* skew_base = nullptr;
int skew_rank = -1;
dsh::schedule skewed_plan(const dsh::layout& l, const dsh::plan_options& po) {
  dsh::schedule s = skew_base->plan(l, po);
  int me = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  if (me == skew_rank)
    for (dsh::task& t : s.tasks)
      if (t.src == me && t.region.height() > 1) {
        --t.region.y1;
        break;
      }
  return s;
}

int mismatch(MPI_Comm comm, int me, int n) {
  if (n < 2) return 0;
  const int bad = n - 1;
  int failures = 0;
  // Dense full-screen partials, so every rank sends.
  scene s = dsh_mpi_test::make_scene(11u, n, 64, false, -1, 64, 48);
  for (auto& f : s.frames)
    for (dsh::rgba32f& p : f.pixels()) p = {0.1f, 0.2f, 0.3f, 0.5f};
  const auto& mine = s.frames[std::size_t(me)];
  dsh::layout l;
  l.width = s.width;
  l.height = s.height;
  for (int q = 0; q < n; ++q) l.rects.push_back(mine.bounds()), l.order.push_back(s.order[std::size_t(q)]);
  const std::string sender = "rank " + std::to_string(bad);

  // The public exchange: rank `bad` runs a schedule whose first send lost a row.
  {
    dsh::schedule sched = dsh::make_plan(dsh::method::direct, l, {2, 2, {}});
    if (me == bad)
      for (dsh::task& t : sched.tasks)
        if (t.src == bad && t.region.height() > 1) {
          --t.region.y1;
          break;
        }
    dsh::image<dsh::rgba32f> buffer(dsh::buffer_hulls(l, sched)[std::size_t(me)]);
    dsh::copy_pixels(mine.const_view(), buffer.view());
    const std::string msg = error_of([&] {
      (void)dsh::mpi::exchange<dsh::rgba32f, dsh::rgba32f>(comm, l, sched, buffer, {dsh::encoding::raw, 7000, 1024});
    });
    if (!same_error_everywhere(msg, {sender, "raw piece size differs from its region"}, comm, "exchange, schedules differ"))
      ++failures;
  }
  // The public gather: rank `bad` sends its owned regions as rgba8 where the root expects rgba32f.
  {
    const dsh::schedule sched = dsh::make_plan(dsh::method::direct, l, {n, 1, {}});
    dsh::image<dsh::rgba32f> buffer(me == 0 ? l.screen() : dsh::buffer_hulls(l, sched)[std::size_t(me)]);
    dsh::any_image out;
    dsh::mpi::gather_workspace ws;
    const std::string msg = error_of([&] {
      if (me == bad) {
        dsh::mpi::gather<dsh::rgba8>(comm, l, sched, buffer, 0, dsh::encoding::raw, {}, out, ws, 6001, 1024);
      } else {
        dsh::mpi::gather<dsh::rgba32f>(comm, l, sched, buffer, 0, dsh::encoding::raw, {}, out, ws, 6001, 1024);
      }
    });
    if (!same_error_everywhere(msg, {sender, "raw piece size differs from its region"}, comm, "gather, formats differ"))
      ++failures;
  }
  // The compositor, with a planner that differs on rank `bad`: the failure
  // surfaces inside the exchange on the receiver, which keeps the schedule
  // going; the frame statistics tell every rank.
  for (const dsh::strategy& m : dsh::strategies) {
    dsh::mpi::options o{.method = m, .tiles = {3, 2}, .wire = dsh::format::rgba16f, .encoding = dsh::encoding::raw,
                        .width = s.width, .height = s.height};
    o.max_message_bytes = 1024;
    dsh::mpi::compositor plain(comm, o);
    (void)plain.composite(mine.const_view(), s.order[std::size_t(me)]);
    bool sends = false;
    for (const dsh::task& t : plain.last_schedule().tasks) sends = sends || (t.src == bad && t.region.height() > 1);
    if (!sends) continue;  // this method never has rank `bad` send
    skew_base = &m;
    skew_rank = bad;
    o.method = dsh::strategy{m.name, "rank-dependent", m.tiled, m.parameters, &skewed_plan};
    dsh::mpi::compositor skewed(comm, o);
    const std::string label = "compositor, planner differs: " + std::string(m.name);
    const std::string msg = error_of([&] { (void)skewed.composite(mine.const_view(), s.order[std::size_t(me)]); });
    if (!same_error_everywhere(msg, {sender, "raw piece size differs from its region"}, comm, label.c_str())) ++failures;
    // Nothing is left in flight: the next frame is right.
    skew_rank = -1;
    const dsh::mpi::frame again = skewed.composite(mine.const_view(), s.order[std::size_t(me)]);
    const dsh::mpi::frame reference = plain.composite(mine.const_view(), s.order[std::size_t(me)]);
    if (me == 0 && !(again.final_image == reference.final_image)) {
      std::fprintf(stderr, "%s: the frame after the failure differs\n", label.c_str());
      ++failures;
    }
  }
  return failures;
}

int cost_model(MPI_Comm comm, int me, int n, checker& check) {
  const int root = n - 1;
  const scene s = dsh_mpi_test::make_scene(9u, n, 96, false, -1, 96, 80);
  const dsh::cost_model model{2e-6, 1e-10, 2e-9, 1e-7};
  for (const bool tight : {false, true}) {
    dsh::mpi::options o{.method = dsh::method::dsh_rf, .tiles = dsh::mpi::auto_tiles,
                        .result = dsh::mpi::result::gather(root), .width = s.width, .height = s.height,
                        .tight_tiles = tight};
    o.cost_model = model;
    dsh::mpi::compositor a(comm, o), b(comm, o);
    const auto fa = a.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    const auto fb = b.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    const std::string what = tight ? "tight tiles: " : "rects: ";
    check(fa.stats.tile_columns == fb.stats.tile_columns && fa.stats.tile_rows == fb.stats.tile_rows,
          what + "two runs chose different tilings");
    if (me == root) check(fa.final_image == fb.final_image, what + "two runs gave different images");
    if (!tight) {  // the layout planned is the one estimated on: the estimates are the model's
      const auto want = dsh::estimate_tilings(o.method, a.last_layout(), model, dsh::bytes_per_pixel(o.wire), 32, o.k);
      bool same = want.size() == a.last_tile_estimates().size();
      for (std::size_t i = 0; same && i < want.size(); ++i)
        same = want[i].columns == a.last_tile_estimates()[i].columns && want[i].seconds == a.last_tile_estimates()[i].seconds;
      check(same, "the estimates are not the given model's");
      const auto best = dsh::best_tiles(want);
      check(fa.stats.tile_columns == best.columns && fa.stats.tile_rows == best.rows, "the tiling is not the model's best");
    }
    if (me == root) std::printf("cost model: %schose %dx%d\n", what.c_str(), fa.stats.tile_columns, fa.stats.tile_rows);
  }
  int failures = 0;
  auto expect = [&](const char* label, const dsh::mpi::options& o, const std::vector<std::string>& words) {
    dsh::mpi::compositor c(comm, o);
    const std::string msg = error_of([&] { (void)c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]); });
    if (!same_error_everywhere(msg, words, comm, label)) ++failures;
  };
  dsh::mpi::options bad{.method = dsh::method::dsh_rf, .tiles = dsh::mpi::auto_tiles, .width = s.width, .height = s.height};
  bad.cost_model = dsh::cost_model{1e-6, -1, 0, 0};
  expect("negative cost model", bad, {"options.cost_model = -1", "finite and >= 0"});
  if (n >= 2) {
    dsh::mpi::options differs{.method = dsh::method::dsh_rf, .tiles = dsh::mpi::auto_tiles, .width = s.width, .height = s.height};
    if (me == n - 1) differs.cost_model = model;
    expect("cost model differs", differs, {"rank " + std::to_string(n - 1), "options.cost_model = ", "differs from rank 0's measured"});
  }
  return failures;
}

long vm_kib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmSize:", 0) == 0) return std::atol(line.c_str() + 7);
  return -1;
}

int alloc(MPI_Comm comm, int me, int n, char** argv) {
  const int width = std::atoi(argv[2]), height = std::atoi(argv[3]);
  const std::string step = argv[6];
  const int root = 1;
  if (n < 3) return 0;
  std::printf("rank %d: %ld KiB of address space in use before compositing\n", me, vm_kib());
  // Small partials: only the frame's own buffers are large.
  dsh::image<dsh::rgba32f> mine(dsh::rect{64 * me, 0, 64 * me + 64, 64});
  for (dsh::rgba32f& p : mine.pixels()) p = {0.2f, 0.1f, 0.0f, 0.4f};
  dsh::mpi::options o{.method = dsh::find_strategy(argv[4], "method"), .tiles = {3, 1},
                      .wire = dsh::parse_format(argv[5], "wire"), .result = dsh::mpi::result::gather(root),
                      .width = width, .height = height};
  dsh::mpi::compositor c(comm, o);
  const std::string msg = error_of([&] { (void)c.composite(mine.const_view(), me); });
  return same_error_everywhere(msg, {"rank " + std::to_string(root), step, "out of memory"}, comm, "allocation fails on one rank") ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const std::string what = argc > 1 ? argv[1] : "";
  checker check{me, 0};
  int failures = 0;
  try {
    if (what == "chunks") {
      failures = chunks(MPI_COMM_WORLD, me, n, check);
    } else if (what == "pieces") {
      failures = pieces(MPI_COMM_WORLD, me, n);
    } else if (what == "mismatch") {
      failures = mismatch(MPI_COMM_WORLD, me, n);
    } else if (what == "cost-model") {
      failures = cost_model(MPI_COMM_WORLD, me, n, check);
    } else if (what == "alloc" && argc == 7) {
      failures = alloc(MPI_COMM_WORLD, me, n, argv);
    } else {
      if (me == 0) std::fprintf(stderr, "usage: test_hostile chunks|pieces|mismatch|cost-model|alloc W H METHOD WIRE STEP\n");
      failures = 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: unexpected exception: %s\n", me, e.what());
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  int total = 0;
  const int mine = failures + check.failures;
  MPI_Allreduce(&mine, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (me == 0) std::printf("test_hostile %s: %d ranks, %s\n", what.c_str(), n, total ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return total ? 1 : 0;
}
