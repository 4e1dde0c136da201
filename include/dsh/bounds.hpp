// dsh/bounds.hpp — tight bounds of the active pixels of a view (the blend
// policy's is_active: alpha > 0 for over_blend).
//
// A renderer calls these on its partial image to fill a layout: the global
// bounding rect, and optionally one tight rect per tile (the DSH paper's
// B_q^d), which lets planners skip the transparent parts of each tile.
#pragma once

#include <algorithm>
#include <climits>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/image.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

// The smallest rect holding every active pixel of v (empty if none).
template <blend_policy Blend = over_blend, class P>
[[nodiscard]] rect active_bounds(image_view<P> v) {
  using Q = std::remove_const_t<P>;
  const rect b = v.bounds();
  int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;
  for (int y = b.y0; y < b.y1; ++y) {
    const auto row = v.row(y);
    int first = -1, last = -1;
    for (int i = 0; i < int(row.size()); ++i)
      if (Blend::template is_active<Q>(row[std::size_t(i)])) {
        first = i;
        break;
      }
    if (first < 0) continue;
    for (int i = int(row.size()) - 1; i >= first; --i)
      if (Blend::template is_active<Q>(row[std::size_t(i)])) {
        last = i;
        break;
      }
    x0 = std::min(x0, b.x0 + first);
    x1 = std::max(x1, b.x0 + last + 1);
    y0 = std::min(y0, y);
    y1 = y + 1;
  }
  return x0 == INT_MAX ? rect{} : rect{x0, y0, x1, y1};
}

// Tight active bounds of v within each tile of t that it touches, as
// (tile, rect) pairs in ascending tile order, non-empty ones only — the form
// layout::tight takes. v's bounds must lie on t's screen.
template <blend_policy Blend = over_blend, class P>
[[nodiscard]] std::vector<tile_rect> active_bounds_per_tile(image_view<P> v, const tiling& t) {
  using Q = std::remove_const_t<P>;
  const rect b = intersect(v.bounds(), t.screen());
  std::vector<tile_rect> out;
  if (b.empty()) return out;
  const tile_range tr = t.overlapping(b);
  const int columns = tr.i1 - tr.i0;
  std::vector<rect> acc(std::size_t(columns) * std::size_t(tr.j1 - tr.j0));
  for (int y = b.y0; y < b.y1; ++y) {
    const int j = t.row_of(y) - tr.j0;
    for (int i = 0; i < columns; ++i) {
      // This row's part of tile column i: only the first and the last active
      // pixel matter, so scan in from both ends.
      const int x0 = std::max(b.x0, t.column_edge(tr.i0 + i)), x1 = std::min(b.x1, t.column_edge(tr.i0 + i + 1));
      const auto seg = v.row(y, x0, x1);
      int first = 0;
      const int count = int(seg.size());
      while (first < count && !Blend::template is_active<Q>(seg[std::size_t(first)])) ++first;
      if (first == count) continue;
      int last = count - 1;
      while (!Blend::template is_active<Q>(seg[std::size_t(last)])) --last;
      rect& r = acc[std::size_t(j * columns + i)];
      const rect hit{x0 + first, y, x0 + last + 1, y + 1};
      r = unite(r, hit);
    }
  }
  for (int j = 0; j < tr.j1 - tr.j0; ++j)
    for (int i = 0; i < columns; ++i) {
      const rect& r = acc[std::size_t(j * columns + i)];
      if (!r.empty()) out.push_back(tile_rect{t.index(tr.i0 + i, tr.j0 + j), r});
    }
  return out;
}

}  // namespace dsh
