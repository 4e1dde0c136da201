// Bad input on one rank: every rank throws the same dsh::error, naming the
// offending rank and value, and nobody hangs (ctest puts a 30 s timeout on
// this). Afterwards the compositor still works.
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "dsh/mpi/compositor.hpp"

using dsh_mpi_test::same_error_everywhere;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const int bad = n - 1;  // the offending rank
  const std::string bad_text = "rank " + std::to_string(bad);
  int failures = 0;
  const dsh_mpi_test::scene s = dsh_mpi_test::make_scene(42u, n, 32);
  dsh::mpi::compositor c(MPI_COMM_WORLD,
                         {.method = dsh::method::dsh_rf, .tiles = {2, 2}, .width = s.width, .height = s.height, .validate = true});

  auto attempt = [&](const char* label, const dsh::image<dsh::rgba32f>& mine, int position,
                     const std::vector<std::string>& words, dsh::mpi::compositor& comp) {
    std::string msg = "(no error)";
    try {
      (void)comp.composite(mine.const_view(), position);
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (!same_error_everywhere(msg, words, MPI_COMM_WORLD, label)) ++failures;
  };
  // Frame numbers: `given` < 0 passes none. ok: no error expected.
  auto attempt_numbered = [&](const char* label, std::int64_t given, const std::vector<std::string>& words,
                              bool ok = false) {
    std::string msg = "(no error)";
    try {
      (void)c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)],
                        given < 0 ? std::optional<std::int64_t>() : std::optional<std::int64_t>(given));
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (ok ? !same_error_everywhere(msg, {"(no error)"}, MPI_COMM_WORLD, label)
           : !same_error_everywhere(msg, words, MPI_COMM_WORLD, label))
      ++failures;
  };
  // An option every rank got wrong is nobody's fault in particular: the
  // message names no rank (issue 24).
  auto everyones = [&](const char* label, const std::vector<std::string>& words, dsh::mpi::compositor& comp) {
    std::string msg = "(no error)";
    try {
      (void)comp.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (!same_error_everywhere(msg, words, MPI_COMM_WORLD, label)) ++failures;
    if (msg.find("rank ") != std::string::npos) {
      std::fprintf(stderr, "%s: the error names a rank: \"%s\"\n", label, msg.c_str());
      ++failures;
    }
  };
  const dsh::image<dsh::rgba32f>& good = s.frames[std::size_t(me)];
  const int position = s.order[std::size_t(me)];

  if (n >= 2) {
    dsh::image<dsh::rgba32f> bigger(s.width + 1, s.height);
    attempt("view larger than the screen", me == bad ? bigger : good, position,
            {bad_text, "view bounds = [0,0," + std::to_string(s.width + 1), "outside the"}, c);
    const int duplicate = s.order[0];
    attempt("duplicate position", good, me == bad ? duplicate : position,
            {bad_text, "visibility_position = " + std::to_string(duplicate), "same visibility position as rank 0's"}, c);
  }
  attempt("position out of range", good, me == bad ? n : position, {bad_text, "visibility_position = " + std::to_string(n)}, c);
  dsh::image<dsh::rgba32f> poisoned = good;
  poisoned.at(s.width / 2, s.height / 2) = {std::numeric_limits<float>::quiet_NaN(), 0, 0, 0.5f};
  attempt("NaN pixel", me == bad ? poisoned : good, position, {bad_text, "not a finite number"}, c);
  poisoned.at(s.width / 2, s.height / 2) = {0.5f, 0, 0, 1.5f};
  attempt("alpha > 1", me == bad ? poisoned : good, position, {bad_text, ".a = 1.5", "alpha > 1"}, c);
  {
    dsh::mpi::compositor fixed(MPI_COMM_WORLD, {.method = dsh::method::bswap, .width = s.width, .height = s.height, .validate = true});
    dsh::image<dsh::rgba32f> outside(dsh::rect{s.width - 1, 0, s.width + 2, 1});
    attempt("view outside the screen", me == bad ? outside : good, position, {bad_text, "outside the"}, fixed);
  }
  {
    dsh::mpi::compositor zero(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {0, 4}, .width = s.width, .height = s.height});
    everyones("zero tiles", {"options.tiles = 0x4", "at least one tile"}, zero);
    dsh::mpi::compositor many(MPI_COMM_WORLD, {.method = dsh::method::dsh_sf, .tiles = {2048, 1024}, .width = 4096,
                                               .height = 4096});
    everyones("too many tiles", {"options.tiles = 2048x1024", "2^20"}, many);
    // Radix-k factors whose product is not n: found by the planner, named as the option.
    dsh::mpi::compositor k(MPI_COMM_WORLD, {.method = dsh::method::radixk, .k = {n + 1}, .width = s.width,
                                            .height = s.height});
    everyones("radix-k factors", {"options.k = " + std::to_string(n + 1), "product of the radix-k factors"}, k);
  }
  // Frames out of step (issue 24): with frame numbers, a rank that skipped
  // a frame is the same error on every rank, frame after frame, and nobody
  // hangs; a rank that gives no number where the others do, too.
  if (n >= 2) {
    attempt_numbered("a rank a frame ahead", me == bad ? 6 : 5, {bad_text, "frame_number = 6", "differs from 5"});
    attempt_numbered("a rank without a frame number", me == bad ? -1 : 5, {bad_text, "frame_number = none"});
    for (std::int64_t step = 0; step < 4; ++step) {  // the bad rank skips step 1: every later call is one ahead
      const std::int64_t mine = me == bad && step >= 1 ? step + 1 : step;
      if (step == 0)
        attempt_numbered("skipped frame, step 0", mine, {}, true);
      else
        attempt_numbered(("skipped frame, step " + std::to_string(step)).c_str(), mine,
                         {bad_text, "frame_number = " + std::to_string(step + 1), "skipped or repeated a frame"});
    }
    // Construction options that decide collectives: agreed before anything waits.
    std::string msg = "(no error)";
    try {
      dsh::mpi::compositor dup(MPI_COMM_WORLD, {.width = s.width, .height = s.height, .duplicate_communicator = me != bad});
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (!same_error_everywhere(msg, {bad_text, "options.duplicate_communicator = false", "differs from rank 0's true"},
                               MPI_COMM_WORLD, "duplicate_communicator differs"))
      ++failures;
  }
  // The result read where it is not: the message says where it is.
  {
    dsh::mpi::compositor gathered(MPI_COMM_WORLD, {.result = dsh::mpi::result::gather(n - 1), .width = s.width,
                                                   .height = s.height, .final_format = dsh::format::rgba8});
    const dsh::mpi::frame f = gathered.composite(good.const_view(), position);
    std::string msg = "(no error)";
    try {
      (void)f.final_image.as<dsh::rgba8>();
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    const bool want_error = me != n - 1;
    const std::string where = "gathered on rank " + std::to_string(n - 1);
    if (want_error ? msg.find(where) == std::string::npos : msg != "(no error)") {
      std::fprintf(stderr, "rank %d: reading the gathered result: \"%s\"\n", me, msg.c_str());
      ++failures;
    }
    dsh::mpi::compositor distributed(MPI_COMM_WORLD, {.result = dsh::mpi::result::distributed(), .width = s.width,
                                                      .height = s.height});
    const dsh::mpi::frame g = distributed.composite(good.const_view(), position);
    msg = "(no error)";
    try {
      (void)g.final_image.as<dsh::rgba32f>();
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (msg.find("the result is distributed") == std::string::npos) {
      std::fprintf(stderr, "rank %d: reading a distributed result's final image: \"%s\"\n", me, msg.c_str());
      ++failures;
    }
  }
  // Options that differ between ranks: one message naming the option and both values.
  if (n >= 2) {
    dsh::mpi::compositor differs(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {2, 2},
                                                  .wire = me == bad ? dsh::format::rgba16f : dsh::format::rgba32f,
                                                  .width = s.width, .height = s.height});
    attempt("wire differs", good, position, {bad_text, "options.wire = rgba16f", "differs from rank 0's rgba32f"}, differs);
    dsh::mpi::compositor tiles(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {me == bad ? 3 : 2, 2},
                                                .width = s.width, .height = s.height});
    attempt("tiles differ", good, position, {bad_text, "options.tiles = 3x2", "differs from rank 0's 2x2"}, tiles);
    dsh::mpi::compositor method(MPI_COMM_WORLD, {.method = me == bad ? dsh::method::tree : dsh::method::dsh_rf,
                                                 .width = s.width, .height = s.height});
    attempt("method differs", good, position, {bad_text, "options.method = tree", "differs from rank 0's dsh-rf"}, method);
    dsh::mpi::compositor root(MPI_COMM_WORLD, {.result = dsh::mpi::result::gather(me == bad ? 0 : n - 1),
                                               .width = s.width, .height = s.height});
    attempt("root differs", good, position, {bad_text, "options.result = gather(0)"}, root);
  }
  {
    dsh::mpi::compositor no_screen(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf});
    everyones("screen size missing", {"options.width x height = 0x0", "the screen size is required"}, no_screen);
    dsh::mpi::compositor far_root(MPI_COMM_WORLD, {.result = dsh::mpi::result::gather(n), .width = s.width, .height = s.height});
    everyones("root outside the communicator", {"options.result.root = " + std::to_string(n)}, far_root);
  }
  // The compositor is still usable and right after all that.
  const auto f = c.composite(good.const_view(), position);
  if (me == 0) {
    const auto v = dsh_mpi_test::views(s);
    const auto want = dsh::serial::composite<dsh::rgba32f, dsh::rgba32f, dsh::rgba32f>(
        c.last_layout(), c.last_schedule(), std::span<const dsh::image_view<const dsh::rgba32f>>(v),
        dsh::engine_options{.encoding = dsh::encoding::active_runs});
    if (!(f.final_image.as<dsh::rgba32f>() == want)) {
      std::fprintf(stderr, "compositing after errors differs from the in-process engine\n");
      ++failures;
    }
  }
  MPI_Bcast(&failures, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (me == 0) std::printf("test_errors: %d ranks, %s\n", n, failures ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return failures ? 1 : 0;
}
