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
//
// dsh_pairing::any, for a commutative operator (the z-buffer; the schedule
// is then unordered, validate()'s unordered rule): the neighbour constraint
// is dropped. In priority order as above, the first rank of S pairs with the
// first rank of S in the reverse priority order (RF: smallest area first,
// SF: largest first; ties: larger position first) whose rect overlaps its
// own, or the first of them all when none overlaps; RF sends the partner to
// the first rank, SF the first rank to the partner, as before. Every stage
// then pairs all of S but at most one rank, so a tile with m participants
// takes exactly ceil(log2 m) stages.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh::plan {

enum class dsh_scheme { receiver_first, sender_first };
enum class dsh_pairing { neighbours, any };  // any: for a commutative operator (see above)

[[nodiscard]] inline schedule dsh(const layout& l, const tiling& t, dsh_scheme scheme = dsh_scheme::receiver_first,
                                  const std::vector<int>* only = nullptr, dsh_pairing pairing = dsh_pairing::neighbours) {
  validate(l);
  const tile_participants p = participants(l, t, only);
  schedule s;
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  s.tile_columns = t.columns();
  s.tile_rows = t.rows();
  s.ordered = pairing == dsh_pairing::neighbours;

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
      // Emits sender -> receiver: the receiver's rect grows to the union, both
      // leave S and the sender leaves W.
      auto merge = [&](int sender, int receiver) {
        s.tasks.push_back(task{d, stage, rank_of(sender), rank_of(receiver), bounds[std::size_t(sender)], sender < receiver});
        bounds[std::size_t(receiver)] = unite(bounds[std::size_t(receiver)], bounds[std::size_t(sender)]);
        area[std::size_t(receiver)] = bounds[std::size_t(receiver)].area();
        in_s[std::size_t(sender)] = 0;
        in_s[std::size_t(receiver)] = 0;
        const int sp = prev[std::size_t(sender)], sn = next[std::size_t(sender)];
        if (sp >= 0) next[std::size_t(sp)] = sn; else head = sn;
        if (sn >= 0) prev[std::size_t(sn)] = sp;
        --alive;
      };
      if (pairing == dsh_pairing::any) {
        // by_priority is S in priority order; its reverse is the partner
        // order (RF: smallest first; SF: largest first). lowest: the first
        // entry of the reverse order still in S.
        std::size_t lowest = 0;
        const std::size_t count = by_priority.size();
        auto partner_at = [&](std::size_t j) { return by_priority[count - 1 - j]; };
        for (const int first : by_priority) {
          if (!in_s[std::size_t(first)]) continue;
          in_s[std::size_t(first)] = 0;
          while (lowest < count && !in_s[std::size_t(partner_at(lowest))]) ++lowest;
          if (lowest == count) break;  // first is the one rank left unpaired
          int partner = -1;
          for (std::size_t j = lowest; j < count && partner < 0; ++j) {
            const int c = partner_at(j);
            if (in_s[std::size_t(c)] && !intersect(bounds[std::size_t(c)], bounds[std::size_t(first)]).empty()) partner = c;
          }
          if (partner < 0) partner = partner_at(lowest);
          if (scheme == dsh_scheme::receiver_first) merge(partner, first);
          else merge(first, partner);
        }
        continue;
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
        merge(sender, receiver);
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
