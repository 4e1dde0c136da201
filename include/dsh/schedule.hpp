// dsh/schedule.hpp — a compositing schedule as plain data.
//
// Planners return a schedule; validate() checks it; the in-process and MPI
// engines run it; dsh-plan prints and draws it. Semantics (what engines do
// and validate() checks):
//  * Stages run in increasing order. In a stage, every task's source pixels
//    are read as they were at the start of the stage; then every receiver
//    composites what it received into its buffer.
//  * A task sends rank src's pixels in `region` to rank dst. If src_in_front,
//    dst = over(received, dst), else dst = over(dst, received).
//  * A rank that receives several pieces covering the same pixels in one stage
//    (radix-k, direct send) applies them in the canonical order: pieces from
//    the front by decreasing visibility position of src (nearest first), then
//    pieces from the back by increasing position. The result never depends on
//    the order tasks are listed in or messages arrive in.
//  * Sending does not clear the sender's pixels; a rank that has sent pixels
//    must not contribute them again (validate() catches double use).
//  * At the end, owner entry (region, owner) says rank `owner` holds the final
//    composite of `region`; owner regions do not overlap.
//  * ordered = false: the schedule is for a commutative operator (the z-buffer,
//    dsh/zbuffer.hpp), so a rank may combine any contributions it does not
//    hold yet, whatever their visibility positions and src_in_front say;
//    every contribution must still reach its owner exactly once.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "dsh/rect.hpp"

namespace dsh {

struct task {
  int tile = 0;       // tile (region) the task belongs to; 0 for untiled methods
  int stage = 0;
  int src = 0;        // rank that sends
  int dst = 0;        // rank that receives and composites
  rect region{};      // the pixels sent
  bool src_in_front = false;  // src's pixels go in front of dst's
  friend constexpr bool operator==(const task&, const task&) = default;
};

struct owner_region {
  rect region{};
  int owner = 0;
  friend constexpr bool operator==(const owner_region&, const owner_region&) = default;
};

struct schedule {
  std::string method{};   // name of the strategy that planned it (informational:
                          // engines read only the data below, never the method)
  std::string parameters{};  // its parameters as planned, e.g. "k=8,8" (informational)
  int ranks = 0;          // n
  int width = 0;          // screen
  int height = 0;
  int tile_columns = 1;   // the tiling task.tile refers to: tx x ty tiles
  int tile_rows = 1;      // (1 x 1: the whole screen is tile 0)
  bool ordered = true;    // false: for a commutative operator (no visibility order)
  std::vector<task> tasks{};
  std::vector<owner_region> owners{};

  // 1 + the largest stage index (0 without tasks).
  [[nodiscard]] int stage_count() const noexcept {
    int s = 0;
    for (const task& t : tasks) s = std::max(s, t.stage + 1);
    return s;
  }
  friend bool operator==(const schedule&, const schedule&) = default;
};

}  // namespace dsh
