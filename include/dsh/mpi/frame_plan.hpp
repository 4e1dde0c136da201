// dsh/mpi/frame_plan.hpp — the schedule a compositor runs for its options
// and a layout: the strategy's plan (of the tiles in po.only_tiles, or all),
// reshaped for a gathering root (dsh/deliver.hpp), its tasks in tile order.
// Pure: the compositor plans with it on each rank, and a test plans the whole
// screen with it to check the union of the ranks' plans.
#pragma once

#include <utility>

#include "dsh/deliver.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/roles.hpp"
#include "dsh/participation.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"

namespace dsh::mpi {

// With a float wire and a gathered result, the tiles the root takes part in
// end at it where the schedule allows (deliver_to_root); the other tiles'
// owners send them in the gather. Every rank reshapes the tiles it plans
// alike, whether it plans its own or, a validating root, every tile.
// (Routing every tile through the root inside the exchange made the root
// composite the whole screen: at n = 64, DSH-RF 8x8, 512x512 CT, it took
// 0.72-0.89 ms against 0.47-0.56 for the root's tiles only on the modern
// cluster, 13.1-13.7 against 9.6-10.6 ms on the paper one; docs/design.md.)
[[nodiscard]] inline schedule frame_plan(const options& o, const layout& l, const plan_options& po) {
  schedule s = make_plan(o.method, l, po);
  if (delivers_to_root(o))  // dsh/mpi/roles.hpp
    s = deliver_to(l, std::move(s), o.result.root, true, /*root_tiles_only=*/true);
  if (o.method.tiled) sort_tasks_by_tile(s);  // messages list their pieces alike on both ends
  return s;
}

}  // namespace dsh::mpi
