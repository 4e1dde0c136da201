// dsh/plan/dsh.hpp — divided-screenwise hierarchical (DSH) compositing.
//
// Reference: F. Ino, T. Sasaki, A. Takeuchi, K. Hagihara, "A Divided-Screenwise
// Hierarchical Compositing for Sort-Last Parallel Volume Rendering", IPDPS 2003
// (Figure 3). Per tile, ranks with pixels in the tile are paired greedily with
// their visibility-order neighbours; the smaller rect is sent to the larger.
// Rules, with the tie-breaks that make the result unique:
//  * W = ranks whose per-tile rect B[q] is non-empty, in visibility order.
//  * While |W| > 1 (one stage per pass): S = W; while S is non-empty:
//      RF: q_l = rank in S with the largest area(B) (ties: smaller visibility
//          position); candidates = q_l's neighbours in W that are in S; none ->
//          drop q_l from S; else q_s = the candidate with the smaller area
//          (ties: the front neighbour).
//      SF: q_s = rank in S with the smallest area (ties: smaller position);
//          q_l = the candidate neighbour with the larger area (ties: front).
//      Emit {tile, stage, q_s -> q_l, B[q_s], q_s before q_l}; B[q_l] = B[q_l] ∪ B[q_s];
//      drop both from S; drop q_s from W.
//  * The one rank left in W owns the tile; an empty tile has no owner.
// Tasks are listed tile by tile, stage by stage, in emission order; owners
// tile by tile. Tiles are independent: with `only` (ascending tile indices)
// the schedule holds just those tiles' tasks and owners, exactly as the full
// schedule lists them (what an MPI rank plans of its own tiles). Per tile with m participants: ceil(log2 m) <= stages <= f(m),
// f(1) = 0, f(m) = 1 + f(m - ceil((m - 1) / 3)).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh::plan {

enum class dsh_scheme { receiver_first, sender_first };

[[nodiscard]] inline schedule dsh(const layout& l, const tiling& t, dsh_scheme scheme = dsh_scheme::receiver_first,
                                  const std::vector<int>* only = nullptr) {
  validate(l);
  const tile_participants p = participants(l, t, only);
  schedule s;
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  s.tile_columns = t.columns();
  s.tile_rows = t.rows();

  // Scratch reused across tiles (indices are positions within the tile's W).
  std::vector<rect> bounds;
  std::vector<std::int64_t> area;
  std::vector<int> prev, next, by_priority;
  std::vector<char> in_s;

  const int tiles = only ? int(only->size()) : t.count();
  for (int k = 0; k < tiles; ++k) {
    const int d = only ? (*only)[std::size_t(k)] : k;
    const int m = p.count(d);
    if (m == 0) continue;
    const int base = p.offsets[std::size_t(d)];
    auto rank_of = [&](int i) { return p.ranks[std::size_t(base + i)]; };
    bounds.assign(p.bounds.begin() + base, p.bounds.begin() + base + m);
    area.resize(std::size_t(m));
    prev.resize(std::size_t(m));
    next.resize(std::size_t(m));
    in_s.assign(std::size_t(m), 0);
    for (int i = 0; i < m; ++i) {
      area[std::size_t(i)] = bounds[std::size_t(i)].area();
      prev[std::size_t(i)] = i - 1;
      next[std::size_t(i)] = i + 1 < m ? i + 1 : -1;
    }
    int head = 0;  // first member of W; W is the linked list head -> next ...
    int alive = m;
    for (int stage = 0; alive > 1; ++stage) {
      // S = W, visited in priority order (areas of members of S do not change
      // during a stage: a rank's rect grows only when it leaves S).
      by_priority.clear();
      for (int i = head; i >= 0; i = next[std::size_t(i)]) {
        by_priority.push_back(i);
        in_s[std::size_t(i)] = 1;
      }
      // Index order is visibility order, so "smaller index" is the tie-break.
      if (scheme == dsh_scheme::receiver_first) {
        std::stable_sort(by_priority.begin(), by_priority.end(),
                         [&](int a, int b) { return area[std::size_t(a)] > area[std::size_t(b)]; });
      } else {
        std::stable_sort(by_priority.begin(), by_priority.end(),
                         [&](int a, int b) { return area[std::size_t(a)] < area[std::size_t(b)]; });
      }
      for (const int first : by_priority) {
        if (!in_s[std::size_t(first)]) continue;
        const int before = prev[std::size_t(first)];
        const int after = next[std::size_t(first)];
        const bool has_before = before >= 0 && in_s[std::size_t(before)];
        const bool has_after = after >= 0 && in_s[std::size_t(after)];
        if (!has_before && !has_after) {
          in_s[std::size_t(first)] = 0;
          continue;
        }
        int sender, receiver;
        if (scheme == dsh_scheme::receiver_first) {
          receiver = first;
          if (has_before && has_after)
            sender = area[std::size_t(before)] <= area[std::size_t(after)] ? before : after;
          else
            sender = has_before ? before : after;
        } else {
          sender = first;
          if (has_before && has_after)
            receiver = area[std::size_t(before)] >= area[std::size_t(after)] ? before : after;
          else
            receiver = has_before ? before : after;
        }
        s.tasks.push_back(task{d, stage, rank_of(sender), rank_of(receiver), bounds[std::size_t(sender)],
                               sender < receiver});
        bounds[std::size_t(receiver)] = unite(bounds[std::size_t(receiver)], bounds[std::size_t(sender)]);
        area[std::size_t(receiver)] = bounds[std::size_t(receiver)].area();
        in_s[std::size_t(sender)] = 0;
        in_s[std::size_t(receiver)] = 0;
        // Remove the sender from W.
        const int sp = prev[std::size_t(sender)], sn = next[std::size_t(sender)];
        if (sp >= 0) next[std::size_t(sp)] = sn; else head = sn;
        if (sn >= 0) prev[std::size_t(sn)] = sp;
        --alive;
      }
    }
    s.owners.push_back(owner_region{t.tile(d), rank_of(head)});
  }
  return s;
}

// The worst-case stage count f(m) of the greedy pairing (see header comment).
[[nodiscard]] constexpr int dsh_stage_bound(int m) noexcept {
  int stages = 0;
  while (m > 1) {
    m -= (m - 1 + 2) / 3;  // ceil((m - 1) / 3)
    ++stages;
  }
  return stages;
}

}  // namespace dsh::plan
