// Bad input on one rank: every rank throws the same dsh::error, naming the
// offending rank and value, and nobody hangs (ctest puts a 30 s timeout on
// this). Afterwards the compositor still works.
#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "dsh/mpi/compositor.hpp"
#include "dsh/premultiply.hpp"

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
  // Bad pixels without .validate (issue 24): checked by default, in the
  // bounds pass, for float and 8-bit partials; every failing rank's first
  // bad pixel is in the one message; check_pixels = false skips the check.
  {
    dsh::mpi::compositor plain(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {2, 2}, .width = s.width,
                                                .height = s.height});
    const int x = s.width / 2, y = s.height / 2;
    poisoned = good;
    poisoned.at(x, y) = {std::numeric_limits<float>::quiet_NaN(), 0, 0, 0.5f};
    attempt("NaN pixel, validate off", me == bad ? poisoned : good, position,
            {bad_text, "pixel (" + std::to_string(x) + "," + std::to_string(y) + ").r", "not a finite number"}, plain);
    poisoned.at(x, y) = {0.75f, 0, 0, 0.5f};
    attempt("colour > alpha, validate off", me == bad ? poisoned : good, position,
            {bad_text, "premultiplied channel > alpha"}, plain);
    poisoned.at(x, y) = {0.25f, 0, 0, 0.0f};  // inactive (alpha 0) but not premultiplied
    attempt("colour with zero alpha", me == bad ? poisoned : good, position, {bad_text, "> alpha 0"}, plain);
    if (n >= 3) {  // two ranks with bad pixels: both named, the lowest first
      dsh::image<dsh::rgba32f> other = good;
      other.at(0, 0) = {0, 0, 0, 2.0f};
      attempt("two ranks with bad pixels", me == bad ? poisoned : me == 1 ? other : good, position,
              {"rank 1: pixel (0,0).a = 2: alpha > 1; also " + bad_text + ": pixel (" + std::to_string(x) + "," +
               std::to_string(y) + ").r"},
              plain);
    }
    dsh::image<dsh::rgba8> good8(good.bounds()), poisoned8(good.bounds());
    dsh::copy_pixels(good.const_view(), good8.view());
    poisoned8 = good8;
    poisoned8.at(x, y) = {200, 0, 0, 100};
    dsh::mpi::compositor eight(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {2, 2}, .wire = dsh::format::rgba8,
                                                .width = s.width, .height = s.height,
                                                .final_format = dsh::format::rgba8});
    std::string msg = "(no error)";
    try {
      (void)eight.composite((me == bad ? poisoned8 : good8).const_view(), position);
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (!same_error_everywhere(msg, {bad_text, ".r = 200: premultiplied channel > alpha 100"}, MPI_COMM_WORLD,
                               "rgba8 colour > alpha"))
      ++failures;
    dsh::mpi::compositor unchecked(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {2, 2}, .width = s.width,
                                                    .height = s.height, .check_pixels = false});
    msg = "(no error)";
    try {
      (void)unchecked.composite((me == bad ? poisoned : good).const_view(), position);
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (!same_error_everywhere(msg, {"(no error)"}, MPI_COMM_WORLD, "check_pixels = false")) ++failures;
  }
  // Straight alpha, premultiplied on read: the same image as premultiplied input.
  for (const bool eight : {false, true}) {
    const dsh::rect b = good.bounds();
    dsh::image<dsh::rgba32f> straight(b), premultiplied(b);
    dsh::image<dsh::rgba8> straight8(b), premultiplied8(b);
    for (int y = b.y0; y < b.y1; ++y)
      for (int x = b.x0; x < b.x1; ++x) {
        const dsh::rgba32f& p = good.at(x, y);
        straight.at(x, y) = p.a > 0 ? dsh::rgba32f{std::min(1.0f, p.r / p.a), std::min(1.0f, p.g / p.a),
                                                   std::min(1.0f, p.b / p.a), p.a}
                                    : dsh::rgba32f{0.5f, 0.25f, 1.0f, 0.0f};  // colour under zero alpha: fine when straight
        premultiplied.at(x, y) = dsh::premultiplied(straight.at(x, y));
        straight8.at(x, y) = dsh::convert<dsh::rgba8>(straight.at(x, y));
        premultiplied8.at(x, y) = dsh::premultiplied(straight8.at(x, y));
      }
    dsh::mpi::options o{.method = dsh::method::dsh_sf, .tiles = {3, 2}, .wire = eight ? dsh::format::rgba8 : dsh::format::rgba32f,
                        .width = s.width, .height = s.height, .final_format = eight ? dsh::format::rgba8 : dsh::format::rgba32f};
    dsh::mpi::compositor as_given(MPI_COMM_WORLD, o);
    o.straight_alpha = true;
    dsh::mpi::compositor from_straight(MPI_COMM_WORLD, o);
    dsh::mpi::frame want, got;
    for (int frame_no = 0; frame_no < 2; ++frame_no) {  // the second frame reuses the buffer
      if (eight) {
        want = as_given.composite(premultiplied8.const_view(), position);
        got = from_straight.composite(straight8.const_view(), position);
      } else {
        want = as_given.composite(premultiplied.const_view(), position);
        got = from_straight.composite(straight.const_view(), position);
      }
      if (me == 0 && !(want.final_image == got.final_image)) {
        std::fprintf(stderr, "straight alpha (%s), frame %d: differs from premultiplied input\n", eight ? "rgba8" : "rgba32f",
                     frame_no);
        ++failures;
      }
    }
  }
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
  // Reconfigured between frames (issue 24): a rank that gives another screen
  // size is the same error on every rank at the next frame, and the
  // compositor works again once the ranks agree.
  if (n >= 2) {
    dsh::mpi::compositor r(MPI_COMM_WORLD, {.width = s.width, .height = s.height});
    r.reconfigure({.width = me == bad ? s.width + 3 : s.width, .height = s.height});
    attempt("reconfigured differently", good, position, {bad_text, "options.width = " + std::to_string(s.width + 3)}, r);
    r.reconfigure({.width = s.width, .height = s.height, .duplicate_communicator = false});
    everyones("duplicate_communicator changed", {"options.duplicate_communicator", "cannot change"}, r);
    r.reconfigure({.width = s.width, .height = s.height});
    attempt("reconfigured alike", good, position, {"(no error)"}, r);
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
