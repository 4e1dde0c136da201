// Bad input on one rank: every rank throws the same dsh::error, naming the
// offending rank and value, and nobody hangs (ctest puts a 30 s timeout on
// this). Afterwards the compositor still works.
#include <mpi.h>

#include <cstdio>
#include <limits>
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
    attempt("zero tiles", good, position, {"tiles = 0x4"}, zero);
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
    attempt("screen size missing", good, position, {"options.width x height = 0x0", "the screen size is required"}, no_screen);
    dsh::mpi::compositor far_root(MPI_COMM_WORLD, {.result = dsh::mpi::result::gather(n), .width = s.width, .height = s.height});
    attempt("root outside the communicator", good, position, {"options.result.root = " + std::to_string(n)}, far_root);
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
