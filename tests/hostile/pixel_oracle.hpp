// tests/hostile/pixel_oracle.hpp — the validator as it was before the sweep
// (dsh/validate.hpp up to commit 0c22bab): it walks every pixel of every row,
// so it is slow and needs O(screen width) memory per row, but it is plainly
// correct. The hostile tests hold the sweep to it: on every generated
// schedule both accept, or both throw the same exception with the same text.
#pragma once

#include <algorithm>
#include <climits>
#include <cstdint>
#include <string>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh_hostile {

using namespace dsh;  // NOLINT: the oracle is the old code, spelled as it was

namespace oracle_detail {

inline std::string describe(const task& t, std::size_t index) {
  return "tasks[" + std::to_string(index) + "] {tile " + std::to_string(t.tile) + ", stage " +
         std::to_string(t.stage) + ", " + std::to_string(t.src) + " -> " + std::to_string(t.dst) + ", " +
         to_string(t.region) + (t.src_in_front ? ", src in front}" : ", src behind}");
}

inline std::string pixel_text(int x, int y) { return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ")"; }

inline std::string range_text(int lo, int hi) {
  if (hi < lo) return "nothing";
  return lo == hi ? "contribution " + std::to_string(lo) : "contributions " + std::to_string(lo) + ".." + std::to_string(hi);
}

}  // namespace oracle_detail

// Throws dsh::schedule_error naming the task, pixel and ranks of the first
// violation found; returns normally if the schedule is valid for the layout.
inline void pixel_by_pixel_validate(const layout& l, const schedule& s) {
  dsh::validate(l);
  const int n = l.size();
  const int W = l.width, H = l.height;
  if (s.ranks != n)
    throw schedule_error(-1, "ranks", std::to_string(s.ranks), "the layout has " + std::to_string(n) + " ranks");
  if (s.width != W || s.height != H)
    throw schedule_error(-1, "screen", std::to_string(s.width) + "x" + std::to_string(s.height),
                         "the layout's screen is " + std::to_string(W) + "x" + std::to_string(H));
  const tiling tiles(W, H, s.tile_columns, s.tile_rows);
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    const task& t = s.tasks[i];
    auto fail = [&](const std::string& why) { throw schedule_error(-1, oracle_detail::describe(t, i), "", why); };
    if (t.src < 0 || t.src >= n || t.dst < 0 || t.dst >= n) fail("rank outside 0.." + std::to_string(n - 1));
    if (t.src == t.dst) fail("a rank cannot send to itself");
    if (t.stage < 0) fail("negative stage");
    if (t.tile < 0 || t.tile >= tiles.count()) fail("tile outside 0.." + std::to_string(tiles.count() - 1));
    if (t.region.empty() || t.region.x1 < t.region.x0) fail("empty or inverted region");
    if (!tiles.tile(t.tile).contains(t.region)) fail("region is not inside its tile " + to_string(tiles.tile(t.tile)));
  }
  for (std::size_t i = 0; i < s.owners.size(); ++i) {
    const owner_region& o = s.owners[i];
    const std::string field = "owners[" + std::to_string(i) + "]";
    if (o.owner < 0 || o.owner >= n) throw schedule_error(-1, field + ".owner", std::to_string(o.owner), "rank outside 0.." + std::to_string(n - 1));
    if (o.region.empty() || !l.screen().contains(o.region))
      throw schedule_error(o.owner, field + ".rect", to_string(o.region), "must be non-empty and inside the screen");
  }

  // Contribution rects: tight per-tile rects, or the rank's rect.
  struct contribution {
    int rank;
    rect r;
  };
  std::vector<contribution> contributions;
  const std::vector<int> by_position = front_to_back(l);
  for (int k = 0; k < n; ++k) {
    const int q = by_position[std::size_t(k)];
    if (l.has_tight()) {
      for (const tile_rect& tr : l.tight[std::size_t(q)]) contributions.push_back({q, tr.bounds});
    } else if (!l.rects[std::size_t(q)].empty()) {
      contributions.push_back({q, l.rects[std::size_t(q)]});
    }
  }

  const std::vector<detail::stage_tasks> stages = detail::stage_order(s, l.order);
  std::vector<rect> hull = detail::buffer_hulls(l, s);
  for (const owner_region& o : s.owners) hull[std::size_t(o.owner)] = unite(hull[std::size_t(o.owner)], o.region);

  // Per rank, one row of state over its hull's columns.
  struct row_state {
    std::vector<int> lo, hi, sent;  // held range [lo, hi] (empty when hi < lo); stage token of last send
  };
  std::vector<row_state> state(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) {
    const std::size_t w = std::size_t(hull[std::size_t(q)].width());
    state[std::size_t(q)].lo.assign(w, 0);
    state[std::size_t(q)].hi.assign(w, -1);
    state[std::size_t(q)].sent.assign(w, -1);
  }
  auto slot = [&](int q, int x) -> std::ptrdiff_t {
    const rect& h = hull[std::size_t(q)];
    return (x >= h.x0 && x < h.x1) ? x - h.x0 : -1;
  };

  std::vector<int> total(static_cast<std::size_t>(W));
  std::vector<int> owner_of(static_cast<std::size_t>(W));
  auto lost_ranks = [&](int x, int y, int lo, int hi) {
    std::string names;
    int index = 0;
    for (const contribution& c : contributions)
      if (c.r.contains(x, y)) {
        if (index < lo || index > hi) names += (names.empty() ? "" : ", ") + std::to_string(c.rank);
        ++index;
      }
    return names;
  };

  for (int y = 0; y < H; ++y) {
    for (int q = 0; q < n; ++q) {
      const rect& h = hull[std::size_t(q)];
      if (y < h.y0 || y >= h.y1) continue;
      std::fill(state[std::size_t(q)].hi.begin(), state[std::size_t(q)].hi.end(), -1);
      std::fill(state[std::size_t(q)].sent.begin(), state[std::size_t(q)].sent.end(), -1);
    }
    std::fill(total.begin(), total.end(), 0);
    for (const contribution& c : contributions) {
      if (y < c.r.y0 || y >= c.r.y1) continue;
      row_state& st = state[std::size_t(c.rank)];
      for (int x = c.r.x0; x < c.r.x1; ++x) {
        const std::ptrdiff_t at = slot(c.rank, x);
        st.lo[std::size_t(at)] = st.hi[std::size_t(at)] = total[std::size_t(x)]++;
      }
    }
    for (std::size_t si = 0; si < stages.size(); ++si) {
      const int token = int(si);
      for (int ti : stages[si].sends) {
        const task& t = s.tasks[std::size_t(ti)];
        if (y < t.region.y0 || y >= t.region.y1) continue;
        row_state& st = state[std::size_t(t.src)];
        for (int x = t.region.x0; x < t.region.x1; ++x) st.sent[std::size_t(slot(t.src, x))] = token;
      }
      for (int ti : stages[si].receives) {
        const task& t = s.tasks[std::size_t(ti)];
        if (y < t.region.y0 || y >= t.region.y1) continue;
        row_state& src = state[std::size_t(t.src)];
        row_state& dst = state[std::size_t(t.dst)];
        for (int x = t.region.x0; x < t.region.x1; ++x) {
          const std::size_t a = std::size_t(slot(t.src, x));
          const std::size_t b = std::size_t(slot(t.dst, x));
          auto fail = [&](const std::string& why) {
            throw schedule_error(t.dst, oracle_detail::describe(t, std::size_t(ti)), "", oracle_detail::pixel_text(x, y) + ": " + why);
          };
          if (dst.sent[b] == token)
            fail("rank " + std::to_string(t.dst) + " both sends and receives this pixel in stage " + std::to_string(t.stage));
          const int slo = src.lo[a], shi = src.hi[a];
          if (shi < slo) continue;  // transparent here: nothing to combine
          int& dlo = dst.lo[b];
          int& dhi = dst.hi[b];
          if (dhi < dlo) {
            dlo = slo;
            dhi = shi;
            continue;
          }
          auto what_text = [&] {
            return "rank " + std::to_string(t.src) + " sends " + oracle_detail::range_text(slo, shi) + " of " +
                   std::to_string(total[std::size_t(x)]) + ", rank " + std::to_string(t.dst) + " holds " +
                   oracle_detail::range_text(dlo, dhi);
          };
          if (slo <= dhi && dlo <= shi) fail(what_text() + ": a contribution would be used twice");
          if (t.src_in_front) {
            if (slo > dhi) fail(what_text() + ": src_in_front, but the sent pixels lie behind the receiver's");
            if (shi + 1 != dlo) fail(what_text() + ": not adjacent, contributions in between would be skipped");
            dlo = slo;
          } else {
            if (shi < dlo) fail(what_text() + ": src behind, but the sent pixels lie in front of the receiver's");
            if (dhi + 1 != slo) fail(what_text() + ": not adjacent, contributions in between would be skipped");
            dhi = shi;
          }
        }
      }
    }
    std::fill(owner_of.begin(), owner_of.end(), -1);
    for (std::size_t i = 0; i < s.owners.size(); ++i) {
      const owner_region& o = s.owners[i];
      if (y < o.region.y0 || y >= o.region.y1) continue;
      for (int x = o.region.x0; x < o.region.x1; ++x) {
        if (owner_of[std::size_t(x)] >= 0)
          throw schedule_error(o.owner, "owners[" + std::to_string(i) + "]", to_string(o.region),
                               oracle_detail::pixel_text(x, y) + " is also owned by rank " + std::to_string(owner_of[std::size_t(x)]));
        owner_of[std::size_t(x)] = o.owner;
      }
    }
    for (int x = 0; x < W; ++x) {
      const int m = total[std::size_t(x)];
      if (m == 0) continue;
      const int o = owner_of[std::size_t(x)];
      if (o < 0)
        throw schedule_error(-1, "owners", "", oracle_detail::pixel_text(x, y) + " has " + std::to_string(m) +
                                                   " contributions but no owner (lost: ranks " + lost_ranks(x, y, 0, -1) + ")");
      const std::ptrdiff_t at = slot(o, x);
      const int lo = at >= 0 ? state[std::size_t(o)].lo[std::size_t(at)] : 0;
      const int hi = at >= 0 ? state[std::size_t(o)].hi[std::size_t(at)] : -1;
      if (lo != 0 || hi != m - 1)
        throw schedule_error(o, "owners", "rank " + std::to_string(o),
                             oracle_detail::pixel_text(x, y) + ": the owner holds " + oracle_detail::range_text(lo, hi) + " of " +
                                 std::to_string(m) + " (lost: ranks " + lost_ranks(x, y, lo, hi) + ")");
    }
  }
}

}  // namespace dsh_hostile
