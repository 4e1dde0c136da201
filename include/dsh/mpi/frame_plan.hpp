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
#include "dsh/participation.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"

namespace dsh::mpi {

// With a float wire and a gathered result, tiles end at the root where the
// schedule allows (deliver_to_root); a root that plans only its own tiles
// (root_knows_owners, metadata.hpp) reshapes just those, leaving the others'
// owners to the gather.
[[nodiscard]] inline schedule frame_plan(const options& o, const layout& l, const plan_options& po) {
  schedule s = make_plan(o.method, l, po);
  if (o.result.gather && o.deliver_to_root && o.wire == format::rgba32f)
    s = deliver_to(l, std::move(s), o.result.root, true, !root_knows_owners(o, l.size()));
  if (o.method.tiled) sort_tasks_by_tile(s);  // messages list their pieces alike on both ends
  return s;
}

}  // namespace dsh::mpi
