// dsh/layout.hpp — the planners' input: who has pixels where, and in which order.
//
// A layout is the screen size and, for each of n ranks, its visibility
// position (a permutation of 0..n-1; 0 = front-most) and the bounding rect of
// its non-transparent pixels (possibly empty). Optionally it carries tighter
// per-tile rects measured from the real images (active_bounds_per_tile):
// then rank q has pixels in tile d only inside tight[q]'s entry for d.
// Without them, rank q's rect in tile d is rects[q] ∩ tile(d).
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/rect.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

struct layout {
  int width = 0;
  int height = 0;
  std::vector<int> order{};  // order[q]: visibility position of rank q (0 = front-most)
  std::vector<rect> rects{};  // rects[q]: bounding rect of rank q's pixels, half-open, may be empty

  // Tighter per-tile rects (optional): tight[q] lists rank q's non-empty
  // (tile, rect) pairs in ascending tile order, for tiles tight_columns x tight_rows.
  std::vector<std::vector<tile_rect>> tight{};
  int tight_columns = 0;
  int tight_rows = 0;

  [[nodiscard]] int size() const noexcept { return int(rects.size()); }
  [[nodiscard]] rect screen() const noexcept { return {0, 0, width, height}; }
  [[nodiscard]] bool has_tight() const noexcept { return !tight.empty(); }
};

// ranks[k] = the rank at visibility position k (the inverse of order).
[[nodiscard]] inline std::vector<int> front_to_back(const layout& l) {
  std::vector<int> ranks(l.order.size());
  for (std::size_t q = 0; q < l.order.size(); ++q) ranks[std::size_t(l.order[q])] = int(q);
  return ranks;
}

// Throws dsh::error for the first rank q (in rank order) whose visibility
// position order[q] is outside 0..n-1 or the same as an earlier rank's;
// field_of(q) names the field ("ranks[3].order", "visibility_position").
template <class FieldOf>
void check_permutation(std::span<const int> order, FieldOf&& field_of, std::vector<int>& seen) {
  const int n = int(order.size());
  seen.assign(order.size(), -1);
  for (int q = 0; q < n; ++q) {
    const int k = order[std::size_t(q)];
    if (k < 0 || k >= n)
      throw error(q, field_of(q), std::to_string(k),
                  "visibility position outside 0.." + std::to_string(n - 1) + " (positions must be a permutation)");
    if (seen[std::size_t(k)] >= 0)
      throw error(q, field_of(q), std::to_string(k),
                  "same visibility position as rank " + std::to_string(seen[std::size_t(k)]) +
                      "'s (positions must be a permutation)");
    seen[std::size_t(k)] = q;
  }
}
template <class FieldOf>
void check_permutation(std::span<const int> order, FieldOf&& field_of) {
  std::vector<int> seen;
  check_permutation(order, std::forward<FieldOf>(field_of), seen);
}

// Throws dsh::error naming the rank, the field and the value of the first
// problem found: screen smaller than 1x1, no ranks, order not a permutation,
// a rect inverted or outside the screen, malformed tight rects.
inline void validate(const layout& l) {
  if (l.width < 1 || l.height < 1)
    throw error(-1, "screen", "[" + std::to_string(l.width) + "," + std::to_string(l.height) + "]",
                "screen must be at least 1x1");
  const int n = l.size();
  if (n < 1) throw error(-1, "ranks", "[]", "a layout needs at least one rank");
  if (l.order.size() != l.rects.size())
    throw error(-1, "order", std::to_string(l.order.size()) + " entries",
                "expected one visibility position per rank (" + std::to_string(n) + ")");
  check_permutation(l.order, [](int q) { return "ranks[" + std::to_string(q) + "].order"; });
  for (int q = 0; q < n; ++q) {
    const std::string field = "ranks[" + std::to_string(q) + "]";
    const rect& r = l.rects[std::size_t(q)];
    if (r.x1 < r.x0 || r.y1 < r.y0) throw error(q, field + ".rect", to_string(r), "inverted rect (x1 < x0 or y1 < y0)");
    if (!r.empty() && !l.screen().contains(r))
      throw error(q, field + ".rect", to_string(r),
                  "outside the " + std::to_string(l.width) + "x" + std::to_string(l.height) + " screen");
  }
  if (!l.has_tight()) return;
  if (int(l.tight.size()) != n)
    throw error(-1, "tight", std::to_string(l.tight.size()) + " entries", "expected one list per rank (" + std::to_string(n) + ")");
  const tiling t(l.width, l.height, l.tight_columns, l.tight_rows);
  for (int q = 0; q < n; ++q) {
    int previous = -1;
    for (std::size_t e = 0; e < l.tight[std::size_t(q)].size(); ++e) {
      const tile_rect& tr = l.tight[std::size_t(q)][e];
      const std::string field = "ranks[" + std::to_string(q) + "].tile_rects[" + std::to_string(e) + "]";
      if (tr.tile < 0 || tr.tile >= t.count())
        throw error(q, field + ".tile", std::to_string(tr.tile), "tile index outside 0.." + std::to_string(t.count() - 1));
      if (tr.tile <= previous)
        throw error(q, field + ".tile", std::to_string(tr.tile), "tiles must be listed once each, in ascending order");
      previous = tr.tile;
      const rect limit = intersect(l.rects[std::size_t(q)], t.tile(tr.tile));
      if (tr.bounds.empty() || !limit.contains(tr.bounds))
        throw error(q, field + ".rect", to_string(tr.bounds),
                    "must be non-empty and inside the rank's rect within tile " + std::to_string(tr.tile) + " " +
                        to_string(limit));
    }
  }
}

// For each tile, the ranks with a non-empty rect in it, in visibility order,
// with that rect (tight if the layout has tight rects, else rect ∩ tile).
// Stored compressed: tile d's entries are [offsets[d], offsets[d+1]).
struct tile_participants {
  std::vector<int> offsets;
  std::vector<int> ranks;
  std::vector<rect> bounds;
  [[nodiscard]] int count(int d) const noexcept { return offsets[std::size_t(d) + 1] - offsets[std::size_t(d)]; }
};

// The most (rank, tile) entries participants() builds (about 1.3 GB of them).
inline constexpr std::int64_t max_participant_pairs = std::int64_t(1) << 26;

// Requires a valid layout. If the layout has tight rects, their tiling must
// be t (the error says which tiling each side has). With `only` (ascending
// tile indices), entries of other tiles are left out, and the work is
// proportional to the entries of those tiles (plus t.count()), not to all of
// them: a rank that plans its own tiles does not pay for the whole screen.
[[nodiscard]] inline tile_participants participants(const layout& l, const tiling& t,
                                                    const std::vector<int>* only = nullptr) {
  const int n = l.size();
  const int D = t.count();
  if (t.width() != l.width || t.height() != l.height)
    throw error(-1, "tiles", std::to_string(t.width()) + "x" + std::to_string(t.height()) + " screen",
                "tiling screen differs from the layout's " + std::to_string(l.width) + "x" + std::to_string(l.height));
  if (l.has_tight() && (l.tight_columns != t.columns() || l.tight_rows != t.rows()))
    throw error(-1, "tiles", std::to_string(t.columns()) + "x" + std::to_string(t.rows()),
                "the layout's tight rects are for " + std::to_string(l.tight_columns) + "x" +
                    std::to_string(l.tight_rows) + " tiles");
  // The wanted tiles, and the range of tile columns and rows that holds them.
  std::vector<char> wanted;
  tile_range span{0, t.columns(), 0, t.rows()};
  if (only != nullptr) {
    wanted.assign(std::size_t(D), 0);
    span = tile_range{t.columns(), 0, t.rows(), 0};
    for (const int d : *only) {
      if (d < 0 || d >= D) throw error(-1, "only_tiles", std::to_string(d), "tile index outside 0.." + std::to_string(D - 1));
      wanted[std::size_t(d)] = 1;
      const int i = d % t.columns(), j = d / t.columns();
      span = tile_range{std::min(span.i0, i), std::max(span.i1, i + 1), std::min(span.j0, j), std::max(span.j1, j + 1)};
    }
  }
  auto is_wanted = [&](int d) { return wanted.empty() || wanted[std::size_t(d)] != 0; };
  // The tiles of r (a rank's rect) within the wanted span.
  auto range_of = [&](const rect& r) {
    tile_range tr = t.overlapping(r);
    tr = tile_range{std::max(tr.i0, span.i0), std::min(tr.i1, span.i1), std::max(tr.j0, span.j0), std::min(tr.j1, span.j1)};
    return tr;
  };
  // Entries are rank-tile pairs: count them from the rects (O(n)) before
  // allocating, so full-screen ranks on a huge tile grid are an error, not
  // gigabytes (1000 ranks x 2^20 tiles would be 10^9 entries).
  std::int64_t pairs = 0;
  for (int q = 0; q < n; ++q) {
    if (l.has_tight()) {
      pairs += std::int64_t(l.tight[std::size_t(q)].size());
    } else if (!l.rects[std::size_t(q)].empty()) {
      const tile_range tr = range_of(l.rects[std::size_t(q)]);
      if (!tr.empty()) pairs += std::int64_t(tr.i1 - tr.i0) * std::int64_t(tr.j1 - tr.j0);
    }
  }
  if (pairs > max_participant_pairs)
    throw error(-1, "tiles", std::to_string(t.columns()) + "x" + std::to_string(t.rows()),
                std::to_string(pairs) + " rank-tile pairs for " + std::to_string(n) + " ranks; at most " +
                    std::to_string(max_participant_pairs) + " (2^26): use fewer tiles");
  const std::vector<int> ranks = front_to_back(l);
  tile_participants p;
  p.offsets.assign(std::size_t(D) + 1, 0);
  auto for_each_entry = [&](auto&& fn) {
    for (int k = 0; k < n; ++k) {
      const int q = ranks[std::size_t(k)];
      if (l.has_tight()) {
        for (const tile_rect& tr : l.tight[std::size_t(q)])
          if (is_wanted(tr.tile)) fn(tr.tile, q, tr.bounds);
      } else {
        const rect& r = l.rects[std::size_t(q)];
        if (r.empty()) continue;
        const tile_range tr = range_of(r);
        for (int j = tr.j0; j < tr.j1; ++j)
          for (int i = tr.i0; i < tr.i1; ++i) {
            const int d = t.index(i, j);
            if (is_wanted(d)) fn(d, q, intersect(r, t.tile(d)));
          }
      }
    }
  };
  for_each_entry([&](int d, int, const rect&) { ++p.offsets[std::size_t(d) + 1]; });
  for (int d = 0; d < D; ++d) p.offsets[std::size_t(d) + 1] += p.offsets[std::size_t(d)];
  p.ranks.resize(std::size_t(p.offsets.back()));
  p.bounds.resize(std::size_t(p.offsets.back()));
  std::vector<int> fill(p.offsets.begin(), p.offsets.end() - 1);
  for_each_entry([&](int d, int q, const rect& r) {
    const int at = fill[std::size_t(d)]++;
    p.ranks[std::size_t(at)] = q;
    p.bounds[std::size_t(at)] = r;
  });
  return p;
}

}  // namespace dsh
