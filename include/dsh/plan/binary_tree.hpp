// dsh/plan/binary_tree.hpp — binary-tree compositing with bounding rectangles.
//
// Reference: K.-L. Ma, J. S. Painter, C. D. Hansen, M. F. Krogh (IEEE CG&A
// 1994) describe it as the baseline binary swap improves on. Ranks are placed
// in visibility order; at stage k the rank at position i + 2^k (i a multiple
// of 2^(k+1)) sends everything it holds (its bounding rect) to the rank at
// position i, which composites it behind its own. After ceil(log2 n) stages
// the front-most rank owns the whole screen. Works for any n: a rank without
// a partner at some stage simply waits. Half the ranks idle at every stage.
#pragma once

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh::plan {

[[nodiscard]] inline schedule binary_tree(const layout& l) {
  validate(l);
  const int n = l.size();
  schedule s;
  s.ranks = n;
  s.width = l.width;
  s.height = l.height;
  const std::vector<int> ranks = front_to_back(l);
  std::vector<rect> bounds(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) bounds[std::size_t(i)] = l.rects[std::size_t(ranks[std::size_t(i)])];
  for (int k = 0; (1 << k) < n; ++k) {
    const int step = 1 << k;
    for (int i = 0; i + step < n; i += 2 * step) {
      const rect sent = bounds[std::size_t(i + step)];
      if (sent.empty()) continue;
      s.tasks.push_back(task{0, k, ranks[std::size_t(i + step)], ranks[std::size_t(i)], sent, false});
      bounds[std::size_t(i)] = unite(bounds[std::size_t(i)], sent);
    }
  }
  s.owners.push_back(owner_region{l.screen(), ranks[0]});
  return s;
}

}  // namespace dsh::plan
