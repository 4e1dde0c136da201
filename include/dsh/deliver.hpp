// dsh/deliver.hpp — reshape a tiled schedule for a result gathered to one rank.
//
// A schedule ends with each tile owned by some rank; with dsh::mpi::result::gather
// the owners then send their tiles to the root. When a tile's last transfer
// goes *from* the root to the rank that will own it, the gather sends the
// merged pixels straight back. deliver_to(l, s, root) reverses exactly those
// transfers: the would-be owner sends what it holds (its per-tile rect united
// with every rect it received in the tile) and the root composites it, so the
// tile is already home. Per reversed tile the root receives one rect instead
// of sending one and receiving their union.
//
// If the owner holds nothing in the tile (direct send may pick such an
// owner), the transfer is dropped: the root's pixels are already the tile.
//
// A tile the root has no pixels in and no transfer of: if its owner has none
// either (direct send), the root takes the owner's place in the tile's transfers;
// otherwise the tile gets one more transfer, after its last stage (stage 0
// if it has none), from the owner to the root, carrying everything the owner
// holds. So a tile leaves its owner in the exchange,
// batched with that stage's other pieces for the root, instead of in a
// separate gather message.
//
// Only owner regions that are whole tiles of the schedule's tiling are
// touched (all of a tiled method's; a binary tree's one whole-screen owner),
// and only tiles whose last stage has a single transfer into the owner: in a direct-send tile
// with several senders the owner's role cannot move to one of them. The
// result is a valid schedule for the same layout (validate() checks it like
// any other) and composites to the same image, bit for bit: the two partial
// composites meet in the same over() with the same front/back roles. Each
// tile is reshaped from its own tasks and participants alone, so a rank's
// plan of its own tiles (dsh/participation.hpp) is reshaped as the whole
// screen's is there.
#pragma once

#include <algorithm>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

// add_transfers = false leaves tiles the root has no pixels in to the gather
// (for a lossy wire: an added transfer would quantize those pixels once more,
// the gather sends them in float). root_tiles_only = true touches only the
// tiles the root takes part in (its rect overlaps them, or a transfer of
// them involves it) and leaves every other tile to the gather: needed by a
// root that plans only its own tiles (dsh/participation.hpp), which cannot
// know the transfers of tiles it is not in, and used by frame_plan for every
// root, a validating one too (ending every tile at the root made it
// composite the whole screen). Whether a tile is the root's follows from the
// tile's own inputs, so every rank that plans it decides alike.
[[nodiscard]] inline schedule deliver_to(const layout& l, schedule s, int root, bool add_transfers = true,
                                         bool root_tiles_only = false) {
  if (root < 0 || root >= s.ranks)
    throw error(-1, "root", std::to_string(root), "outside 0.." + std::to_string(s.ranks - 1));
  const tiling t(l.width, l.height, s.tile_columns, s.tile_rows);
  // Tight rects measured on another tiling than the schedule's say nothing
  // per tile of it: then each rank's rect within the tile is what it holds.
  const bool tight_fits = !l.has_tight() || (l.tight_columns == t.columns() && l.tight_rows == t.rows());
  layout untight;
  if (!tight_fits) {
    untight = l;
    untight.tight.clear();
  }
  const int D = t.count();
  // Only the tiles s owns (a rank's plan of its own tiles holds just those):
  // the work follows the schedule, not the screen.
  std::vector<int> owned_tiles;
  for (const owner_region& o : s.owners)
    if (!o.region.empty() && t.screen().contains(o.region)) owned_tiles.push_back(t.tile_of(o.region.x0, o.region.y0));
  std::sort(owned_tiles.begin(), owned_tiles.end());
  owned_tiles.erase(std::unique(owned_tiles.begin(), owned_tiles.end()), owned_tiles.end());
  const tile_participants p = participants(tight_fits ? l : untight, t, &owned_tiles);

  // Tasks by tile (planners list them tile by tile, but do not rely on it).
  std::vector<std::vector<std::size_t>> by_tile(static_cast<std::size_t>(D));
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    const int d = s.tasks[i].tile;
    if (d < 0 || d >= D)
      throw schedule_error(-1, "tasks[" + std::to_string(i) + "].tile", std::to_string(d),
                           "outside 0.." + std::to_string(D - 1));
    by_tile[std::size_t(d)].push_back(i);
  }
  std::vector<char> drop(s.tasks.size(), 0);
  std::vector<task> added;
  for (owner_region& o : s.owners) {
    if (o.owner == root || o.region.empty() || !t.screen().contains(o.region)) continue;
    const int d = t.tile_of(o.region.x0, o.region.y0);
    if (t.tile(d) != o.region) continue;  // not a whole tile: leave it alone
    const std::vector<std::size_t>& mine = by_tile[std::size_t(d)];
    bool root_here = false;
    rect own{};
    for (int j = p.offsets[std::size_t(d)]; j < p.offsets[std::size_t(d) + 1]; ++j) {
      root_here = root_here || p.ranks[std::size_t(j)] == root;
      if (p.ranks[std::size_t(j)] == o.owner) own = p.bounds[std::size_t(j)];
    }
    // A root without pixels can still take part (a binary tree passes
    // pixels through ranks that have none): then it is handled as one that has.
    for (std::size_t i : mine) root_here = root_here || s.tasks[i].src == root || s.tasks[i].dst == root;
    if (!root_here && root_tiles_only) continue;
    if (!root_here && own.empty()) {
      // Neither has pixels here (a direct-send owner): the root takes the
      // owner's place in every transfer of the tile.
      for (std::size_t i : mine) {
        if (s.tasks[i].src == o.owner) s.tasks[i].src = root;
        if (s.tasks[i].dst == o.owner) s.tasks[i].dst = root;
      }
      o.owner = root;
      continue;
    }
    if (!root_here) {
      if (!add_transfers) continue;
      // The root has nothing here: the owner sends what it holds at the end
      // as one more transfer (the gather's message, now inside the schedule).
      rect held = own;
      int after = 0;
      for (std::size_t i : mine) {
        after = std::max(after, s.tasks[i].stage + 1);
        if (s.tasks[i].dst == o.owner) held = unite(held, s.tasks[i].region);
      }
      if (!held.empty()) added.push_back(task{d, after, o.owner, root, held, true});
      o.owner = root;
      continue;
    }
    if (mine.empty()) continue;
    int last = 0;
    for (std::size_t i : mine) last = std::max(last, s.tasks[i].stage);
    std::size_t into_owner = s.tasks.size();
    int count = 0;
    for (std::size_t i : mine)
      if (s.tasks[i].stage == last && s.tasks[i].dst == o.owner) {
        into_owner = i;
        ++count;
      }
    if (count != 1 || s.tasks[into_owner].src != root) continue;
    // What the owner holds when the last stage starts.
    rect held{};
    for (int j = p.offsets[std::size_t(d)]; j < p.offsets[std::size_t(d) + 1]; ++j)
      if (p.ranks[std::size_t(j)] == o.owner) held = p.bounds[std::size_t(j)];
    for (std::size_t i : mine)
      if (s.tasks[i].stage < last && s.tasks[i].dst == o.owner) held = unite(held, s.tasks[i].region);
    task& k = s.tasks[into_owner];
    if (held.empty())
      drop[into_owner] = 1;  // the owner adds nothing (direct send picks owners without pixels too)
    else
      k = task{k.tile, k.stage, o.owner, root, held, !k.src_in_front};
    o.owner = root;
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < s.tasks.size(); ++i)
    if (!drop[i]) s.tasks[kept++] = s.tasks[i];
  s.tasks.resize(kept);
  s.tasks.insert(s.tasks.end(), added.begin(), added.end());
  return s;
}

}  // namespace dsh
