// dsh/plan/binary_swap.hpp — binary swap with bounding rectangles, any n >= 1.
//
// Reference: K.-L. Ma, J. S. Painter, C. D. Hansen, M. F. Krogh, "Parallel
// Volume Rendering Using Binary-Swap Compositing", IEEE CG&A 14(4), 1994.
// Ranks are placed in visibility order. At stage k, partners i and i XOR 2^k
// split their common region in half along its longer side; the front partner
// keeps the first half (left or top), the back partner the second, and each
// sends the part of its bounding rect that falls in the half it gives away.
// Bounding rects shrink to what each rank holds after every stage.
//
// Non-powers of two are handled by FOLDING (as IceT's BSWAP_FOLDING does):
// with P the largest power of two <= n and r = n - P, the first 2r ranks in
// visibility order pair up as (0,1), (2,3), ...; in stage 0 the one with the
// smaller rect (ties: the back one) sends its whole rect to the other, which
// continues; then P ranks run plain binary swap from stage 1. The r folded
// ranks are idle afterwards and own nothing.
#pragma once

#include <bit>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh::plan {

namespace detail {
// Splits r into two halves along its longer side (width on ties).
inline std::pair<rect, rect> halve(const rect& r) {
  if (r.empty()) return {rect{}, rect{}};
  if (r.width() >= r.height()) {
    const int mid = r.x0 + r.width() / 2;
    return {intersect(r, rect{r.x0, r.y0, mid, r.y1}), intersect(r, rect{mid, r.y0, r.x1, r.y1})};
  }
  const int mid = r.y0 + r.height() / 2;
  return {intersect(r, rect{r.x0, r.y0, r.x1, mid}), intersect(r, rect{r.x0, mid, r.x1, r.y1})};
}

// Folds n ranks (in visibility order) onto P = 2^floor(log2 n): appends the
// fold tasks at stage 0 and returns the P continuing ranks in visibility order.
inline std::vector<int> fold_to_power_of_two(const std::vector<int>& ranks, std::vector<rect>& bounds,
                                             std::vector<task>& tasks) {
  const int n = int(ranks.size());
  const int P = int(std::bit_floor(unsigned(n)));
  const int r = n - P;
  std::vector<int> kept;
  kept.reserve(std::size_t(P));
  for (int j = 0; j < r; ++j) {
    const int front = ranks[std::size_t(2 * j)], back = ranks[std::size_t(2 * j + 1)];
    const bool front_receives = bounds[std::size_t(front)].area() >= bounds[std::size_t(back)].area();
    const int receiver = front_receives ? front : back;
    const int sender = front_receives ? back : front;
    if (!bounds[std::size_t(sender)].empty())
      tasks.push_back(task{0, 0, sender, receiver, bounds[std::size_t(sender)], sender == front});
    bounds[std::size_t(receiver)] = unite(bounds[std::size_t(receiver)], bounds[std::size_t(sender)]);
    kept.push_back(receiver);
  }
  for (int i = 2 * r; i < n; ++i) kept.push_back(ranks[std::size_t(i)]);
  return kept;
}
}  // namespace detail

[[nodiscard]] inline schedule binary_swap(const layout& l) {
  validate(l);
  schedule s;
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  std::vector<rect> bounds = l.rects;
  for (rect& b : bounds) b = b.empty() ? rect{} : b;
  const std::vector<int> kept = detail::fold_to_power_of_two(front_to_back(l), bounds, s.tasks);
  const int P = int(kept.size());
  const int first_stage = P < l.size() ? 1 : 0;
  std::vector<rect> region(static_cast<std::size_t>(P), l.screen());
  std::vector<rect> next_bounds(static_cast<std::size_t>(P));
  for (int k = 0; (1 << k) < P; ++k) {
    const int stage = first_stage + k;
    for (int i = 0; i < P; ++i) {
      const int partner = i ^ (1 << k);
      if (partner < i) continue;
      const auto [first_half, second_half] = detail::halve(region[std::size_t(i)]);
      const int a = kept[std::size_t(i)], b = kept[std::size_t(partner)];
      const rect a_sends = intersect(bounds[std::size_t(a)], second_half);
      const rect b_sends = intersect(bounds[std::size_t(b)], first_half);
      if (!a_sends.empty()) s.tasks.push_back(task{0, stage, a, b, a_sends, true});
      if (!b_sends.empty()) s.tasks.push_back(task{0, stage, b, a, b_sends, false});
      next_bounds[std::size_t(i)] =
          unite(intersect(bounds[std::size_t(a)], first_half), b_sends);
      next_bounds[std::size_t(partner)] = unite(intersect(bounds[std::size_t(b)], second_half), a_sends);
      region[std::size_t(i)] = first_half;
      region[std::size_t(partner)] = second_half;
    }
    for (int i = 0; i < P; ++i) bounds[std::size_t(kept[std::size_t(i)])] = next_bounds[std::size_t(i)];
  }
  for (int i = 0; i < P; ++i)
    if (!region[std::size_t(i)].empty()) s.owners.push_back(owner_region{region[std::size_t(i)], kept[std::size_t(i)]});
  return s;
}

}  // namespace dsh::plan
