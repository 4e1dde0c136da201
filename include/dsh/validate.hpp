// dsh/validate.hpp — exact validation of a schedule against its layout.
//
// validate(layout, schedule) does not trust the planner. It simulates the
// schedule pixel by pixel with the engines' semantics (dsh/schedule.hpp):
// at pixel p, the contributors are the ranks whose rect (tight per-tile rect
// when the layout has them) contains p, numbered 0..m-1 front to back; each
// rank holds a contiguous range of those numbers (initially its own, or
// nothing). A transfer is valid only if the sent range and the receiver's
// range are adjacent in the order src_in_front says (a range of transparent
// pixels fits anywhere). Overlapping ranges mean a contribution is used
// twice; a gap means one would be skipped. No rank may send and receive the
// same pixel in one stage. At the end every pixel with contributors has
// exactly one owner, holding the full range 0..m-1.
//
// An unordered schedule (schedule.ordered false: the z-buffer's commutative
// operator) has the unordered rule instead: a rank holds a set of
// contributions, any set may join any disjoint one (a shared contribution
// would be used twice), and the owner must end with all m; src_in_front and
// the visibility order play no part. Every ordered schedule that is valid is
// valid under the unordered rule too.
//
// Cost: the check is exact per pixel but never visits pixels one by one. It
// sweeps the distinct row intervals between rect edges (contribution, task
// and owner rects) and, inside each, the column cells between the edges of
// the rects that meet it; every pixel of such a cell behaves the same. With
// R rects in all, time is O(R log R + sum over bands of the cells the live
// rects cover) and memory O(R + the largest band's cells x ranks in it),
// independent of the screen size: an empty 5e8 x 1 screen or a 10^6 x 10^6
// screen with a few small rects validates at once. Errors name the first
// violating pixel in row-major order, as a per-pixel sweep would.
#pragma once

#include <algorithm>
#include <bit>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/detail/merge_rule.hpp"
#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

namespace detail {

inline std::string describe(const task& t, std::size_t index) {
  return "tasks[" + std::to_string(index) + "] {tile " + std::to_string(t.tile) + ", stage " +
         std::to_string(t.stage) + ", " + std::to_string(t.src) + " -> " + std::to_string(t.dst) + ", " +
         to_string(t.region) + (t.src_in_front ? ", src in front}" : ", src behind}");
}

inline std::string pixel_text(int x, int y) { return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ")"; }

}  // namespace detail

// Throws dsh::schedule_error naming the task, pixel and ranks of the first
// violation found; returns normally if the schedule is valid for the layout.
// A broken rule carries its pixel (has_pixel()), for explain_pixel().
inline void validate(const layout& l, const schedule& s) {
  validate(l);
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
    auto fail = [&](const std::string& why) { throw schedule_error(-1, detail::describe(t, i), "", why); };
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
  // Tasks in the order the checks visit them: stage by stage, each stage's
  // receives in canonical order; visit[g] is a task index, stage_of[g] its stage.
  std::vector<int> visit, stage_of;
  for (std::size_t si = 0; si < stages.size(); ++si)
    for (int ti : stages[si].receives) {
      visit.push_back(ti);
      stage_of.push_back(int(si));
    }

  // Sweep over the rows where some rect starts or ends. Between two such
  // edges every row meets the same rects, so the schedule does the same on
  // each of them and the band's first row stands for all its rows (and is
  // the first row a per-row sweep would report). Inside a band the columns
  // are cut at every edge of the rects it meets: each cell of that cut is
  // uniform, so its first pixel stands for it. The cost follows the rects
  // and tasks, never the screen area.
  enum class kind : int { contribution, task, owner };
  struct edge {
    int y;
    int opens;  // 0: the rect ends at y, 1: it starts at y
    kind k;
    int key;    // contribution index, visit position, owner index
  };
  std::vector<edge> edges;
  auto add_rect = [&](const rect& r, kind k, int key) {
    if (r.empty()) return;
    edges.push_back({r.y0, 1, k, key});
    edges.push_back({r.y1, 0, k, key});
  };
  for (std::size_t c = 0; c < contributions.size(); ++c) add_rect(contributions[c].r, kind::contribution, int(c));
  for (std::size_t g = 0; g < visit.size(); ++g) add_rect(s.tasks[std::size_t(visit[g])].region, kind::task, int(g));
  for (std::size_t i = 0; i < s.owners.size(); ++i) add_rect(s.owners[i].region, kind::owner, int(i));
  std::sort(edges.begin(), edges.end(), [](const edge& a, const edge& b) { return std::tie(a.y, a.opens) < std::tie(b.y, b.opens); });
  std::set<int> live_contributions, live_tasks, live_owners;  // ordered as the checks visit them
  auto live = [&](kind k) -> std::set<int>& {
    return k == kind::contribution ? live_contributions : k == kind::task ? live_tasks : live_owners;
  };

  // Per band: the column cut, and per rank a span of cells with its held
  // range [lo, hi] (empty when hi < lo) and the stage token of its last send.
  std::vector<int> xs;
  std::vector<int> span_first(static_cast<std::size_t>(n), INT_MAX), span_last(static_cast<std::size_t>(n), -1);
  std::vector<std::ptrdiff_t> base(static_cast<std::size_t>(n), 0);
  std::vector<int> ranks_in_band;
  std::vector<int> lo, hi, sent, total, owner_of;
  // The unordered rule: per rank and cell the set of held contributions, as
  // `words` 64-bit words (bit i: contribution i).
  const bool ordered = s.ordered;
  std::vector<std::uint64_t> held;
  std::size_t words = 1;
  auto held_at = [&](std::size_t a) { return held.data() + a * words; };
  struct cells {
    int first, last;  // [first, last)
  };
  auto cells_of = [&](const rect& r) {
    return cells{int(std::lower_bound(xs.begin(), xs.end(), r.x0) - xs.begin()),
                 int(std::lower_bound(xs.begin(), xs.end(), r.x1) - xs.begin())};
  };
  auto has = [&](int q, int c) { return c >= span_first[std::size_t(q)] && c < span_last[std::size_t(q)]; };
  auto at = [&](int q, int c) { return std::size_t(base[std::size_t(q)] + c); };

  for (std::size_t e = 0; e < edges.size();) {
    const int y = edges[e].y;
    for (; e < edges.size() && edges[e].y == y; ++e) {
      if (edges[e].opens)
        live(edges[e].k).insert(edges[e].key);
      else
        live(edges[e].k).erase(edges[e].key);
    }
    if (live_contributions.empty() && live_tasks.empty() && live_owners.empty()) continue;

    xs.clear();
    auto cut_at = [&](const rect& r) {
      xs.push_back(r.x0);
      xs.push_back(r.x1);
    };
    for (int c : live_contributions) cut_at(contributions[std::size_t(c)].r);
    for (int g : live_tasks) cut_at(s.tasks[std::size_t(visit[std::size_t(g)])].region);
    for (int i : live_owners) cut_at(s.owners[std::size_t(i)].region);
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    const int C = int(xs.size()) - 1;

    for (int q : ranks_in_band) {
      span_first[std::size_t(q)] = INT_MAX;
      span_last[std::size_t(q)] = -1;
    }
    ranks_in_band.clear();
    auto widen = [&](int q, const rect& r) {
      const cells cs = cells_of(r);
      if (span_last[std::size_t(q)] < 0) ranks_in_band.push_back(q);
      span_first[std::size_t(q)] = std::min(span_first[std::size_t(q)], cs.first);
      span_last[std::size_t(q)] = std::max(span_last[std::size_t(q)], cs.last);
    };
    for (int c : live_contributions) widen(contributions[std::size_t(c)].rank, contributions[std::size_t(c)].r);
    for (int g : live_tasks) {
      const task& t = s.tasks[std::size_t(visit[std::size_t(g)])];
      widen(t.src, t.region);
      widen(t.dst, t.region);
    }
    std::ptrdiff_t cursor = 0;
    for (int q : ranks_in_band) {
      base[std::size_t(q)] = cursor - span_first[std::size_t(q)];
      cursor += span_last[std::size_t(q)] - span_first[std::size_t(q)];
    }
    lo.assign(std::size_t(cursor), 0);
    hi.assign(std::size_t(cursor), -1);
    sent.assign(std::size_t(cursor), -1);
    total.assign(std::size_t(std::max(C, 0)), 0);

    for (int ci : live_contributions) {
      const contribution& c = contributions[std::size_t(ci)];
      const cells cs = cells_of(c.r);
      for (int x = cs.first; x < cs.last; ++x) lo[at(c.rank, x)] = hi[at(c.rank, x)] = total[std::size_t(x)]++;
    }
    if (!ordered) {
      const int most = total.empty() ? 0 : *std::max_element(total.begin(), total.end());
      words = std::size_t(std::max(1, (most + 63) / 64));
      held.assign(std::size_t(cursor) * words, 0);
      for (std::size_t a = 0; a < std::size_t(cursor); ++a)
        if (hi[a] >= lo[a]) held_at(a)[std::size_t(lo[a]) / 64] |= std::uint64_t(1) << (unsigned(lo[a]) % 64);
    }
    // The contributions in set a (unordered rule), increasing, for the messages.
    auto members_of = [&](std::size_t a) {
      std::vector<int> members;
      for (std::size_t w = 0; w < words; ++w)
        for (std::uint64_t bits = held_at(a)[w]; bits != 0; bits &= bits - 1)
          members.push_back(int(w * 64) + std::countr_zero(bits));
      return members;
    };

    for (auto g = live_tasks.begin(); g != live_tasks.end();) {
      const int token = stage_of[std::size_t(*g)];
      auto stage_end = g;
      while (stage_end != live_tasks.end() && stage_of[std::size_t(*stage_end)] == token) ++stage_end;
      for (auto it = g; it != stage_end; ++it) {
        const task& t = s.tasks[std::size_t(visit[std::size_t(*it)])];
        const cells cs = cells_of(t.region);
        for (int x = cs.first; x < cs.last; ++x) sent[at(t.src, x)] = token;
      }
      for (auto it = g; it != stage_end; ++it) {
        const int ti = visit[std::size_t(*it)];
        const task& t = s.tasks[std::size_t(ti)];
        const cells cs = cells_of(t.region);
        for (int x = cs.first; x < cs.last; ++x) {
          const std::size_t a = at(t.src, x);
          const std::size_t b = at(t.dst, x);
          auto fail = [&](const std::string& why) {
            throw schedule_error(t.dst, detail::describe(t, std::size_t(ti)), "",
                                 detail::pixel_text(xs[std::size_t(x)], y) + ": " + why, xs[std::size_t(x)], y);
          };
          if (sent[b] == token)
            fail("rank " + std::to_string(t.dst) + " both sends and receives this pixel in stage " + std::to_string(t.stage));
          if (!ordered) {
            std::uint64_t* from = held_at(a);
            std::uint64_t* into = held_at(b);
            for (std::size_t w = 0; w < words; ++w)
              if ((from[w] & into[w]) != 0)
                fail(detail::merge_set_text(t.src, members_of(a), total[std::size_t(x)], t.dst, members_of(b)) + ": " +
                     detail::fault_text(detail::merge_fault::used_twice));
            for (std::size_t w = 0; w < words; ++w) into[w] |= from[w];
            continue;
          }
          const int slo = lo[a], shi = hi[a];
          // The message is built only on failure (the held range is then unchanged).
          if (const detail::merge_fault f = detail::merge_range(slo, shi, lo[b], hi[b], t.src_in_front);
              f != detail::merge_fault::none)
            fail(detail::merge_text(t.src, slo, shi, total[std::size_t(x)], t.dst, lo[b], hi[b]) + ": " + detail::fault_text(f));
        }
      }
      g = stage_end;
    }

    owner_of.assign(std::size_t(std::max(C, 0)), -1);
    for (int i : live_owners) {
      const owner_region& o = s.owners[std::size_t(i)];
      const cells cs = cells_of(o.region);
      for (int x = cs.first; x < cs.last; ++x) {
        if (owner_of[std::size_t(x)] >= 0)
          throw schedule_error(o.owner, "owners[" + std::to_string(i) + "]", to_string(o.region),
                               detail::pixel_text(xs[std::size_t(x)], y) + " is also owned by rank " +
                                   std::to_string(owner_of[std::size_t(x)]),
                               xs[std::size_t(x)], y);
        owner_of[std::size_t(x)] = o.owner;
      }
    }
    // The ranks whose contributions to cell x the owner o does not hold
    // (outside [held_lo, held_hi], or not in its set), front to back.
    auto lost_ranks = [&](int x, int o, int held_lo, int held_hi) {
      std::string names;
      int index = 0;
      for (int ci : live_contributions) {
        const contribution& c = contributions[std::size_t(ci)];
        if (c.r.x0 > xs[std::size_t(x)] || c.r.x1 <= xs[std::size_t(x)]) continue;
        const bool kept = ordered ? index >= held_lo && index <= held_hi
                                  : o >= 0 && has(o, x) &&
                                        (held_at(at(o, x))[std::size_t(index) / 64] >> (unsigned(index) % 64) & 1) != 0;
        if (!kept) names += (names.empty() ? "" : ", ") + std::to_string(c.rank);
        ++index;
      }
      return names;
    };
    for (int x = 0; x < C; ++x) {
      const int m = total[std::size_t(x)];
      if (m == 0) continue;
      const int o = owner_of[std::size_t(x)];
      const std::string where = detail::pixel_text(xs[std::size_t(x)], y);
      if (o < 0)
        throw schedule_error(-1, "owners", "", where + " has " + std::to_string(m) + " contributions but no owner (lost: ranks " +
                                                   lost_ranks(x, -1, 0, -1) + ")", xs[std::size_t(x)], y);
      if (!ordered) {
        int count = 0;
        if (has(o, x))
          for (std::size_t w = 0; w < words; ++w) count += std::popcount(held_at(at(o, x))[w]);
        if (count != m)
          throw schedule_error(o, "owners", "rank " + std::to_string(o),
                               where + ": the owner holds " + detail::set_text(has(o, x) ? members_of(at(o, x)) : std::vector<int>{}) +
                                   " of " + std::to_string(m) + " (lost: ranks " + lost_ranks(x, o, 0, -1) + ")",
                               xs[std::size_t(x)], y);
        continue;
      }
      const int held_lo = has(o, x) ? lo[at(o, x)] : 0;
      const int held_hi = has(o, x) ? hi[at(o, x)] : -1;
      if (held_lo != 0 || held_hi != m - 1)
        throw schedule_error(o, "owners", "rank " + std::to_string(o),
                             where + ": the owner holds " + detail::range_text(held_lo, held_hi) + " of " +
                                 std::to_string(m) + " (lost: ranks " + lost_ranks(x, o, held_lo, held_hi) + ")",
                             xs[std::size_t(x)], y);
    }
  }
}

}  // namespace dsh
