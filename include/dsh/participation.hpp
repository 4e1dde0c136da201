// dsh/participation.hpp — which tiles a rank takes part in, and whose tight
// per-tile rects it needs to plan them, decided from the layout's rects alone.
//
// For a strategy whose tiles are independent (strategy::plans_tile_subsets),
// rank q takes part in tile d when its rect overlaps d, or when the strategy
// fixes q as d's owner (direct send). Tile d's plan depends only on the tight
// rects of the ranks whose rects overlap d, so rank q plans exactly its
// tiles from its own tight rects and, from every other rank r, r's tight
// rects in shared_tiles(r -> q): the tiles r's rect overlaps that q takes part
// in. Every rank knows every rect (the frame records), so both ends of each
// message compute its size alike: no probe, no second round.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

namespace detail {
inline tile_range range_intersection(const tile_range& a, const tile_range& b) noexcept {
  return {std::max(a.i0, b.i0), std::min(a.i1, b.i1), std::max(a.j0, b.j0), std::min(a.j1, b.j1)};
}
inline bool in_range(const tile_range& r, const tiling& t, int d) noexcept {
  const int i = d % t.columns(), j = d / t.columns();
  return !r.empty() && i >= r.i0 && i < r.i1 && j >= r.j0 && j < r.j1;
}
inline std::int64_t range_size(const tile_range& r) noexcept {
  return r.empty() ? 0 : std::int64_t(r.i1 - r.i0) * std::int64_t(r.j1 - r.j0);
}
// Appends r's tile indices in ascending order.
inline void append_range(std::vector<int>& out, const tile_range& r, const tiling& t) {
  if (r.empty()) return;
  for (int j = r.j0; j < r.j1; ++j)
    for (int i = r.i0; i < r.i1; ++i) out.push_back(t.index(i, j));
}
// Merges the ascending `extra` into the ascending `into` (the two are disjoint).
inline void merge_sorted(std::vector<int>& into, const std::vector<int>& extra) {
  if (extra.empty()) return;
  const std::size_t middle = into.size();
  into.insert(into.end(), extra.begin(), extra.end());
  std::inplace_merge(into.begin(), into.begin() + std::ptrdiff_t(middle), into.end());
}
}  // namespace detail

// The tiles rank q takes part in under s (ascending): those its rect
// overlaps and those s fixes it as owner of.
[[nodiscard]] inline std::vector<int> tiles_taking_part(const strategy& s, const layout& l, const tiling& t, int q) {
  const tile_range mine = t.overlapping(l.rects[std::size_t(q)]);
  std::vector<int> out;
  detail::append_range(out, mine, t);
  if (s.fixed_owner != nullptr) {
    std::vector<int> owned;
    for (int d = 0; d < t.count(); ++d)
      if (s.fixed_owner(d, l.size()) == q && !detail::in_range(mine, t, d)) owned.push_back(d);
    detail::merge_sorted(out, owned);
  }
  return out;
}

// Rank me's part of sharing tight rects: send[q] = the tiles of me's rect
// that q takes part in (me sends q its tight rect in each, empty where it
// has no pixels), receive[q] = the tiles of q's rect that me takes part in;
// both ascending, empty for q = me. Work: O(n + the tiles listed), plus one
// pass over the tiles when s fixes owners.
struct tile_sharing {
  std::vector<int> mine;                   // tiles_taking_part(s, l, t, me)
  std::vector<std::vector<int>> send;      // per peer
  std::vector<std::vector<int>> receive;   // per peer
};

[[nodiscard]] inline tile_sharing share_tiles(const strategy& s, const layout& l, const tiling& t, int me) {
  const int n = l.size();
  tile_sharing out;
  out.send.resize(std::size_t(n));
  out.receive.resize(std::size_t(n));
  const tile_range my_range = t.overlapping(l.rects[std::size_t(me)]);
  std::vector<tile_range> ranges(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) ranges[std::size_t(q)] = t.overlapping(l.rects[std::size_t(q)]);
  for (int q = 0; q < n; ++q) {
    if (q == me) continue;
    const tile_range both = detail::range_intersection(my_range, ranges[std::size_t(q)]);
    detail::append_range(out.send[std::size_t(q)], both, t);
    detail::append_range(out.receive[std::size_t(q)], both, t);
  }
  detail::append_range(out.mine, my_range, t);
  if (s.fixed_owner != nullptr) {
    // Tiles of mine whose fixed owner's rect does not reach them: sent to the owner too.
    std::vector<std::vector<int>> extra_send(static_cast<std::size_t>(n)), extra_receive(static_cast<std::size_t>(n));
    for (const int d : out.mine) {
      const int o = s.fixed_owner(d, n);
      if (o != me && !detail::in_range(ranges[std::size_t(o)], t, d)) extra_send[std::size_t(o)].push_back(d);
    }
    // Tiles I own outside my rect: everyone whose rect reaches them sends me theirs.
    std::vector<int> owned;
    for (int d = 0; d < t.count(); ++d)
      if (s.fixed_owner(d, n) == me && !detail::in_range(my_range, t, d)) owned.push_back(d);
    for (const int d : owned)
      for (int q = 0; q < n; ++q)
        if (q != me && detail::in_range(ranges[std::size_t(q)], t, d)) extra_receive[std::size_t(q)].push_back(d);
    for (int q = 0; q < n; ++q) {
      detail::merge_sorted(out.send[std::size_t(q)], extra_send[std::size_t(q)]);
      detail::merge_sorted(out.receive[std::size_t(q)], extra_receive[std::size_t(q)]);
    }
    detail::merge_sorted(out.mine, owned);
  }
  return out;
}

// The most tiles any rank lists in its share_tiles (sends or receives, per
// peer), the same on every rank: a bound on every rank's metadata buffers
// that every rank computes alike (for allocations under agreement).
[[nodiscard]] inline std::int64_t most_tiles_taking_part(const strategy& s, const layout& l, const tiling& t) {
  const int n = l.size();
  std::vector<std::int64_t> count(static_cast<std::size_t>(n), 0);
  for (int q = 0; q < n; ++q) count[std::size_t(q)] = detail::range_size(t.overlapping(l.rects[std::size_t(q)]));
  if (s.fixed_owner != nullptr)
    for (int d = 0; d < t.count(); ++d) ++count[std::size_t(s.fixed_owner(d, n))];
  std::int64_t most = 0;
  for (const std::int64_t c : count) most = std::max(most, c);
  return most;
}

// Tasks in tile order, each tile's in the order its planner listed them
// (stable): the canonical order of a tiled schedule. A rank's plan of its
// own tiles is then a subsequence of the whole screen's, so every message
// (the tasks of one src, dst and stage, in list order: detail::plan_execution)
// carries the same pieces in the same order on sender and receiver.
inline void sort_tasks_by_tile(schedule& s) {
  std::stable_sort(s.tasks.begin(), s.tasks.end(), [](const task& a, const task& b) { return a.tile < b.tile; });
}

}  // namespace dsh
