// dsh/unowned.hpp — the pixels a schedule leaves without an owner, and the
// rank that takes each of them.
//
// A planner may leave part of the screen without an owner region: DSH plans
// no owner for a tile nobody draws in. A distributed result still needs every
// pixel of the screen owned by exactly one rank (holding the background
// there), and a rank that plans only the tiles it takes part in
// (dsh/participation.hpp) does not know the other tiles' owners. So the rule
// uses only what the rank that plans a tile knows, and the rects every rank
// knows (the frame records):
//  - the pixels of tile d that no owner region covers go to the lowest rank
//    whose rect overlaps d (it takes part in d, so it planned d and knows its
//    owner regions);
//  - when no rank's rect overlaps d, to rank d mod n (every rank can tell).
// The rule is the same on every rank, so the ranks' regions are disjoint, and
// with the owner regions they cover the screen once.
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

// Scratch for unowned_regions_into, kept between calls for its allocations.
struct unowned_workspace {
  std::vector<int> taker;                    // per tile: the rank taking its unowned pixels
  std::vector<std::pair<int, rect>> covers;  // (tile, owner region clipped to it), for this rank's tiles
  std::vector<rect> in_tile;                 // one tile's covers
  std::vector<int> ys;                       // band edges
  std::vector<std::pair<int, int>> spans;    // one band's covered x spans
  std::vector<rect> open;                    // rects still growing downwards
};

namespace detail {

// Appends area minus the union of `covers` (rects inside area, disjoint) to
// out as disjoint rects: bands between consecutive y edges of the covers,
// each band's uncovered x spans, grown downwards while the next band leaves
// the same span uncovered.
inline void append_uncovered(std::vector<rect>& out, const rect& area, std::span<const rect> covers,
                             unowned_workspace& ws) {
  if (area.empty()) return;
  std::int64_t covered = 0;
  for (const rect& c : covers) covered += c.area();
  if (covered >= area.area()) return;  // disjoint covers inside area: all of it
  if (covers.empty()) {
    out.push_back(area);
    return;
  }
  std::vector<int>& ys = ws.ys;
  ys.clear();
  ys.push_back(area.y0);
  ys.push_back(area.y1);
  for (const rect& c : covers) {
    ys.push_back(c.y0);
    ys.push_back(c.y1);
  }
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  std::vector<rect>& open = ws.open;
  open.clear();
  std::vector<std::pair<int, int>>& spans = ws.spans;
  for (std::size_t b = 0; b + 1 < ys.size(); ++b) {
    const int y0 = ys[b], y1 = ys[b + 1];
    spans.clear();
    for (const rect& c : covers)
      if (c.y0 <= y0 && c.y1 >= y1) spans.emplace_back(c.x0, c.x1);
    std::sort(spans.begin(), spans.end());
    // The band's gaps, left to right; a gap continues an open rect with the
    // same x span that ends at y0, else it starts one.
    std::size_t kept = 0;  // open rects that end at y0 and continue are moved to the front
    auto gap = [&](int x0, int x1) {
      if (x1 <= x0) return;
      for (std::size_t i = kept; i < open.size(); ++i)
        if (open[i].x0 == x0 && open[i].x1 == x1 && open[i].y1 == y0) {
          open[i].y1 = y1;
          std::swap(open[i], open[kept++]);
          return;
        }
      open.push_back(rect{x0, y0, x1, y1});
      std::swap(open.back(), open[kept++]);
    };
    int x = area.x0;
    for (const auto& [s0, s1] : spans) {
      gap(x, s0);
      x = std::max(x, s1);
    }
    gap(x, area.x1);
    // Open rects that did not continue are finished.
    for (std::size_t i = kept; i < open.size(); ++i) out.push_back(open[i]);
    open.resize(kept);
  }
  out.insert(out.end(), open.begin(), open.end());
}

}  // namespace detail

// The rank that takes tile d's unowned pixels (see the header comment), for
// every tile of t, into ws.taker. l: the layout the schedule was planned from
// (its rects, every rank's).
inline void unowned_takers_into(unowned_workspace& ws, const layout& l, const tiling& t) {
  std::vector<int>& taker = ws.taker;
  taker.assign(std::size_t(t.count()), -1);
  for (int q = 0; q < l.size(); ++q) {
    const tile_range r = t.overlapping(l.rects[std::size_t(q)]);
    if (r.empty()) continue;
    for (int j = r.j0; j < r.j1; ++j)
      for (int i = r.i0; i < r.i1; ++i) {
        int& d = taker[std::size_t(t.index(i, j))];
        if (d < 0) d = q;
      }
  }
  const int n = std::max(l.size(), 1);
  for (int d = 0; d < t.count(); ++d)
    if (taker[std::size_t(d)] < 0) taker[std::size_t(d)] = d % n;
}

// The regions of the screen rank `me` owns beyond its owner regions in s, as
// the rule above assigns them, into `out` (cleared first), tile by tile in
// tile order. s: planned from l; it must hold the owner regions of every
// tile that `me` takes part in (the whole screen's plan does, and so does a
// plan of the tiles a rank takes part in).
inline void unowned_regions_into(std::vector<rect>& out, const layout& l, const schedule& s, int me,
                                 unowned_workspace& ws) {
  out.clear();
  const tiling t(s.width, s.height, s.tile_columns, s.tile_rows);
  unowned_takers_into(ws, l, t);
  const std::vector<int>& taker = ws.taker;
  auto& covers = ws.covers;
  covers.clear();
  for (const owner_region& o : s.owners) {
    const tile_range r = t.overlapping(o.region);
    if (r.empty()) continue;
    for (int j = r.j0; j < r.j1; ++j)
      for (int i = r.i0; i < r.i1; ++i) {
        const int d = t.index(i, j);
        if (taker[std::size_t(d)] == me) covers.emplace_back(d, intersect(o.region, t.tile(d)));
      }
  }
  std::sort(covers.begin(), covers.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::size_t c = 0;
  for (int d = 0; d < t.count(); ++d) {
    if (taker[std::size_t(d)] != me) continue;
    while (c < covers.size() && covers[c].first < d) ++c;
    ws.in_tile.clear();
    for (; c < covers.size() && covers[c].first == d; ++c) ws.in_tile.push_back(covers[c].second);
    detail::append_uncovered(out, t.tile(d), ws.in_tile, ws);
  }
}

[[nodiscard]] inline std::vector<rect> unowned_regions(const layout& l, const schedule& s, int me) {
  std::vector<rect> out;
  unowned_workspace ws;
  unowned_regions_into(out, l, s, me, ws);
  return out;
}

}  // namespace dsh
