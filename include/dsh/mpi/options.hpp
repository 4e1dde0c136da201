// dsh/mpi/options.hpp — what a dsh::mpi::compositor is asked to do.
//
//   dsh::mpi::options o{.method = dsh::method::dsh_rf, .tiles = {8, 8}, .wire = dsh::wire::rgba16f,
//                       .result = dsh::mpi::result::gather(0), .width = 1920, .height = 1080,
//                       .final_format = dsh::format::rgba8};
//
// Every rank must pass the same options (the compositor checks a fingerprint
// of them every frame and names the first option that differs).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "dsh/cost_model.hpp"
#include "dsh/encoding.hpp"
#include "dsh/error.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/pixel.hpp"
#include "dsh/plan.hpp"
#include "dsh/strategy.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

// Where the final image ends up: result::gather(root) or result::distributed().
namespace result {
struct spec {
  bool gather = true;
  int root = 0;
  friend constexpr bool operator==(const spec&, const spec&) = default;
};
[[nodiscard]] constexpr spec gather(int root = 0) noexcept { return {true, root}; }
[[nodiscard]] constexpr spec distributed() noexcept { return {false, 0}; }
}  // namespace result

// Tile grid for tiled methods: .tiles = {8, 8}, or .tiles = dsh::mpi::auto_tiles
// to let the cost model pick D (dsh/cost_model.hpp). A grid larger than the
// screen is clamped to it (at most one tile per pixel row and column).
struct tiles_spec {
  int columns = 8;
  int rows = 8;
  bool automatic = false;
  friend constexpr bool operator==(const tiles_spec&, const tiles_spec&) = default;
};
inline constexpr tiles_spec auto_tiles{1, 1, true};

// The default of options::collective_gather_from. Below this many ranks the
// gather goes point to point; from it on it is one MPI_Gatherv (gather.hpp).
// (Below it, until 2026-12-24, a gathering root without tight rects also
// planned every tile, so that dsh::deliver_to ended every tile at it; no
// longer: roles.hpp, root_plans_every_tile.) Measured under SimGrid
// (gathered rgba32f, total to the root, medians over frames): at n = 64 point
// to point and whole-screen delivery were faster (paper cluster, 512^2:
// binary swap's gather 25 ms against 38, DSH-RF 2x2's 0.1 against 38). At
// n = 256 (dsh-bench-frames --collective-gather-from 1 against 100000, the
// same build, both runs at once; 8 views at 512^2, 2 at 2048^2) point to
// point wins where the owners are few and loses little or some where they
// are many: DSH-RF 2x2 paper 512^2 82.2 -> 65.1 ms, paper 2048^2 837 -> 551,
// modern 512^2 5.21 -> 4.32; DSH-RF 8x8 53.9 -> 55.1, 548 -> 542, 4.00 ->
// 5.41. At n = 1024 (2 views) one MPI_Gatherv wins on the modern cluster
// (best of the two 3.92 ms against 4.74) and loses a little on the paper one
// (65.6 against 61.9), where a receive per owner costs the root a call each.
// Those runs used SimGrid's default smpi/test, which charges 0.1 ms for each
// pending request that a point-to-point gather's MPI_Waitsome tests, and
// MPI_Gatherv nothing; with 1e-7 (the benchmark's setting since) point to point is still
// faster at n = 64 on both clusters (docs/benchmarks.md, "SimGrid's
// MPI_Waitsome"); n = 256 and 1024 are not rechecked. Since 2026-12-25 dsh
// waits with MPI_Waitany under SimGrid (dsh/mpi/chunked.hpp), which no
// smpi/test charges; the default has not been rechecked under it.
inline constexpr int collective_gather_ranks = 512;

struct options {
  strategy method = dsh::method::dsh_rf;      // a row of dsh::strategies, or your own strategy
  tiles_spec tiles{8, 8};                     // for tiled strategies
  std::vector<int> k{};                       // radix-k factors (empty: default factorization)
  format wire = format::rgba32f;              // pixel format on the wire (compositing is in float,
                                              // except on the native 8-bit path: native_rgba8)
  dsh::encoding encoding = dsh::encoding::active_runs;  // active-pixel runs where smaller than raw
  result::spec result = result::gather(0);
  int width = 0;                              // the screen: REQUIRED (every rank's view lies inside it)
  int height = 0;
  format final_format = format::rgba32f;      // the result's format: rgba8 and rgba16f are rounded
                                              // once, to nearest, from the float composite
  rgba32f background{};                       // premultiplied; composited behind the result once,
                                              // by the rank that holds each final pixel
  // The rgba8 wire with an rgba8 result: composite in rgba8 throughout, with
  // no float pass (integer over rounded to nearest at every step,
  // dsh/detail/over_rgba8.hpp; the background rounded to rgba8 first).
  // rgba8 partials are read as they are; rgba32f and rgba16f partials are
  // rounded to rgba8 once, in the pass that checks them and finds their
  // active bounds (a second pass over the active bounds when they outgrow
  // last frame's), as IceT's ubyte mode reads a float image. Its error is composite_error_bound<rgba8>
  // for rgba8 partials and rgba8_rounded_composite_error_bound for rounded
  // ones (docs/numerics.md). false: a float working buffer, rounding to
  // rgba8 on the wire and once at the end, which is the more accurate path
  // (and the one for every other wire and result).
  bool native_rgba8 = true;
  // Check every frame that the partials are valid premultiplied pixels (no
  // NaN/Inf, no negative channel, alpha <= 1, channels <= alpha): a bad
  // pixel on any rank is the same dsh::error on every rank, naming each
  // failing rank's first bad pixel, before any pixel moves. It reads every
  // pixel of the view once, in the pass that finds its active bounds
  // (dsh/validate_pixels.hpp; AVX2 or SSE2 for rgba32f and rgba8): at most
  // 5 % of a float frame and 4 % of an 8-bit one as measured (real MPI, n =
  // 2, 512^2 and 2048^2: docs/benchmarks.md, "The pixel check inside the
  // frame's reads", where checking inside the frame's later reads instead
  // measured slower). false skips it,
  // for a renderer trusted to write valid pixels (a bad pixel then
  // composites to something undefined: a NaN alpha reads as transparent).
  bool check_pixels = true;
  // The partials hold straight (not premultiplied) colour, as many GL
  // readbacks do: each frame they are premultiplied on read into a buffer
  // the compositor keeps (rgba8: round(c * a / 255)), then checked.
  bool straight_alpha = false;
  // Validate the schedule every frame (the exact validator, dsh/validate.hpp)
  // and check the pixels even with check_pixels off. Off by default (it is
  // the same in every build: no NDEBUG dependence); turn it on while
  // developing a renderer and in CI.
  bool validate = false;
  // Tiled methods: plan with each rank's tight rect in every tile it
  // touches (its active pixels there), sent point to point to the ranks it
  // shares the tile with, instead of its one bounding rect (from the
  // records). Tight rects leave ranks out of tiles where they have no pixels
  // and shrink raw pieces; they cost a message per peer and a per-tile
  // bounds scan every frame. Off by default: with active-runs encoding the
  // wire already carries only active pixels, and on the benchmark's CT
  // (SimGrid, 64 and 1024 ranks, both clusters) the metadata cost more than
  // tight rects saved (docs/design.md, step 3). Turn on for sparse scenes
  // with raw encoding, where a rank's rect is mostly empty in many tiles.
  bool tight_tiles = false;
  // With result::gather and the rgba32f wire, reshape the schedule with
  // dsh::deliver_to in the tiles the root takes part in: a tile's last
  // transfer out of the root is reversed, so the tile needs no gather message;
  // same image. The other tiles come in the gather (frame_plan.hpp).
  // Narrower wires keep the planner's schedule (a reversed transfer would
  // quantize pixels the owner received once more; the gather is lossless).
  // false: never reshape.
  bool deliver_to_root = true;
  // Work on a duplicate of the communicator (own tags and error handler).
  // false: use it directly (dsh then uses the tags of dsh/mpi/tags.hpp, 5001,
  // 6001, 6002 and 7000..22999, on it); for simulators where MPI_Comm_dup is expensive.
  bool duplicate_communicator = true;
  int auto_interval = 8;  // tiles = auto: re-estimate every this many frames (not measured)
  // A message larger than this goes as several MPI messages of at most this
  // many bytes (dsh/mpi/chunked.hpp), so screens of any size composite;
  // smaller ones go as one. 1024 .. 2^31 - 1 (MPI counts are ints).
  std::size_t max_message_bytes = default_max_message_bytes;
  // result::gather: from this many ranks on the owners' regions reach the
  // root in one MPI_Gatherv (when no message can exceed max_message_bytes),
  // and a root without tight rects plans only its own tiles; below it they
  // go point to point, placed as they arrive, and such a root plans every
  // tile of a fixed grid of at most n tiles (collective_gather_ranks above
  // says what was measured). 1: always collective; a value above the
  // communicator's size: never. >= 1.
  int collective_gather_from = collective_gather_ranks;
  // tiles = auto: pick the tiling with this model instead of measuring one on
  // the communicator (dsh/mpi/calibration.hpp) and fitting it to measured
  // frame times (dsh/tile_search.hpp), so that identical runs pick identical
  // tilings. Unset: measured once per compositor, then fitted frame by frame.
  std::optional<dsh::cost_model> cost_model{};
};

// Whether the options put a frame on the native 8-bit path
// (options.native_rgba8 with the rgba8 wire and an rgba8 result), whatever
// its partials' format.
[[nodiscard]] constexpr bool native_rgba8_path(const options& o) noexcept {
  return o.native_rgba8 && o.wire == format::rgba8 && o.final_format == format::rgba8;
}

// Whether a frame whose partials are in format `in` composites in rgba8 as
// they are: rgba8 partials on the native 8-bit path.
[[nodiscard]] constexpr bool composites_in_rgba8(const options& o, format in) noexcept {
  return in == format::rgba8 && native_rgba8_path(o);
}

// Whether a frame rounds its partials, in format `in`, to rgba8 before
// anything else and then composites in rgba8: rgba32f or rgba16f partials
// on the native 8-bit path.
[[nodiscard]] constexpr bool rounds_partials_to_rgba8(const options& o, format in) noexcept {
  return (in == format::rgba32f || in == format::rgba16f) && native_rgba8_path(o);
}

// A planner's error about one of its plan_options (dsh/strategy.hpp), named
// as the compositor option it comes from: "tiles" -> "options.tiles".
[[nodiscard]] inline error as_options_error(const error& e) {
  for (const char* field : {"tiles", "k", "method"})
    if (e.field() == field) return error(e.rank(), "options." + e.field(), e.value(), e.problem());
  return e;
}

// The problems with options that make compositing impossible, as the error
// every rank will report (nullopt: fine). The options are the same on every
// rank (the frame records compare them), so the error names no rank.
[[nodiscard]] inline std::optional<error> check_options(const options& o, int ranks) {
  if (o.method.plan == nullptr) return error(-1, "options.method", std::string(o.method.name), "strategy has no planner");
  if (o.width < 1 || o.height < 1)
    return error(-1, "options.width x height", std::to_string(o.width) + "x" + std::to_string(o.height),
                 "the screen size is required (every rank's view must lie inside it)");
  if (o.method.tiled && !o.tiles.automatic) {
    try {
      (void)tiling(o.width, o.height, std::min(o.tiles.columns, o.width), std::min(o.tiles.rows, o.height));
    } catch (const error& e) {
      return as_options_error(e);
    }
  }
  if (o.result.gather && (o.result.root < 0 || o.result.root >= ranks))
    return error(-1, "options.result.root", std::to_string(o.result.root), "outside 0.." + std::to_string(ranks - 1));
  if (o.auto_interval < 1) return error(-1, "options.auto_interval", std::to_string(o.auto_interval), "must be >= 1");
  if (o.collective_gather_from < 1)
    return error(-1, "options.collective_gather_from", std::to_string(o.collective_gather_from), "must be >= 1");
  if (o.max_message_bytes < min_max_message_bytes || o.max_message_bytes > max_max_message_bytes)
    return error(-1, "options.max_message_bytes", std::to_string(o.max_message_bytes),
                 "must be " + std::to_string(min_max_message_bytes) + ".." + std::to_string(max_max_message_bytes));
  if (const auto& m = o.cost_model) {
    for (const double v : {m->latency, m->seconds_per_byte, m->seconds_per_pixel, m->seconds_per_piece})
      if (!std::isfinite(v) || v < 0)
        return error(-1, "options.cost_model", dsh::detail::to_text(v), "every parameter must be finite and >= 0");
  }
  return std::nullopt;
}

}  // namespace dsh::mpi
