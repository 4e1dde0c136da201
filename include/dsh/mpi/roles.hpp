// dsh/mpi/roles.hpp — what one rank does in a frame, decided in one place
// from the options, its rank and its partials' format:
// which tiles it plans, whether the gathering root knows every gather
// message's size or learns them first, whether the root's tiles end at it
// inside the exchange, which buffer it composites in and whether that buffer
// becomes the result. (Whether the gather is one collective follows from the
// screen, the final format, the chunk limit and the rank count alone, on
// every rank alike: gather_collectively, gather.hpp.) The compositor,
// its buffers (frame_buffers.hpp), its plan (frame_plan.hpp) and its metadata
// (metadata.hpp) read these and decide none of them themselves. No MPI call:
// a function of values, the same for the same inputs on every rank.
#pragma once

#include "dsh/mpi/options.hpp"
#include "dsh/pixel.hpp"

namespace dsh::mpi {

// Whether ranks plan only the tiles they take part in under o: a tiled
// strategy that plans subsets, unless every rank is to validate the whole
// schedule (with a gathered result only the root does).
[[nodiscard]] inline bool plans_own_tiles(const options& o) noexcept {
  return o.method.tiled && o.method.plans_tile_subsets && (o.result.gather || !o.validate);
}

// Whether, under o, a gathering root plans every tile while
// the other ranks plan their own: only to validate the whole schedule.
// Otherwise the root plans its own tiles like any rank, and learns the other
// owners' regions from their gather messages (gather.hpp), so no rank's
// metadata or planning grows with the whole screen. (Until 2026-12-24 a root
// without tight rects, below options::collective_gather_from and with a
// fixed grid of at most n tiles, planned every tile too, so that deliver_to
// could end every tile at it inside the exchange; measured on the engine of
// that day, that cost more than the gather it saved: docs/design.md, step 3.)
[[nodiscard]] inline bool root_plans_every_tile(const options& o) noexcept {
  return plans_own_tiles(o) && o.result.gather && o.validate;
}

// Whether, under o, a gathering root's plan holds every owner region (it
// plans the whole screen), so that it knows every gather message's size.
[[nodiscard]] inline bool root_knows_owners(const options& o) noexcept {
  return !plans_own_tiles(o) || root_plans_every_tile(o);
}

// Whether, under o, the tiles the root takes part in end at it inside the
// exchange (frame_plan: deliver_to with root_tiles_only). Only on the float
// wire: on a lossy one an added transfer would quantize those pixels once
// more, and the gather sends them in the final format anyway.
[[nodiscard]] inline bool delivers_to_root(const options& o) noexcept {
  return o.result.gather && o.deliver_to_root && o.wire == format::rgba32f;
}

// One rank's roles in a frame (roles_of).
struct frame_roles {
  bool gathered = false;              // the result goes to options.result.root
  bool root = false;                  // this rank is that root
  bool plans_only_own_tiles = false;  // it plans only the tiles it takes part in (dsh/participation.hpp)
  bool plans_every_tile = false;      // it is the gathering root and plans every tile, to validate them
  bool learns_gather_sizes = false;   // every rank first sends the root its gather message's size (one MPI_Gather)
  bool delivers_to_root = false;      // the root's tiles end at it inside the exchange (frame_plan)
  bool rounds_partials = false;       // its float partials are rounded to rgba8 before anything else
  bool composites_in_rgba8 = false;   // its working buffer is rgba8 (the native 8-bit path)
  bool result_is_buffer = false;      // the root's working buffer becomes the final image (same format)

  friend bool operator==(const frame_roles&, const frame_roles&) = default;
};

// The roles of rank `rank` of `ranks` in a frame under o whose partials are
// in format `input`. The fields that concern the frame as a whole (gathered,
// learns_gather_sizes, delivers_to_root) are the same on every rank, so
// collectives decided by them are entered by every rank alike.
[[nodiscard]] inline frame_roles roles_of(const options& o, int rank, format input) noexcept {
  frame_roles r;
  r.gathered = o.result.gather;
  r.root = r.gathered && rank == o.result.root;
  r.plans_every_tile = r.root && root_plans_every_tile(o);
  r.plans_only_own_tiles = plans_own_tiles(o) && !r.plans_every_tile;
  r.learns_gather_sizes = r.gathered && !root_knows_owners(o);
  r.delivers_to_root = delivers_to_root(o);
  r.rounds_partials = rounds_partials_to_rgba8(o, input);
  r.composites_in_rgba8 = r.rounds_partials || composites_in_rgba8(o, input);
  r.result_is_buffer = r.root && o.final_format == (r.composites_in_rgba8 ? format::rgba8 : format::rgba32f);
  return r;
}

}  // namespace dsh::mpi
