// dsh/detail/execution.hpp — how a schedule runs, shared by validate() and
// both engines so that all three agree on the semantics in dsh/schedule.hpp.
#pragma once

#include <algorithm>
#include <tuple>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh::detail {

struct stage_tasks {
  int stage = 0;
  std::vector<int> sends;     // task indices, in list order
  std::vector<int> receives;  // task indices in canonical apply order (by dst)
};

// Stages in increasing order, each with its receives in the canonical order:
// by dst; for one dst, front pieces by decreasing src visibility position,
// then back pieces by increasing position; task index breaks remaining ties.
[[nodiscard]] inline std::vector<stage_tasks> stage_order(const schedule& s, const std::vector<int>& order) {
  std::vector<int> idx(s.tasks.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = int(i);
  auto key = [&](int i) {
    const task& t = s.tasks[std::size_t(i)];
    const int pos = order[std::size_t(t.src)];
    return std::make_tuple(t.stage, t.dst, t.src_in_front ? 0 : 1, t.src_in_front ? -pos : pos, i);
  };
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return key(a) < key(b); });
  std::vector<stage_tasks> stages;
  for (int i : idx) {
    const task& t = s.tasks[std::size_t(i)];
    if (stages.empty() || stages.back().stage != t.stage) stages.push_back(stage_tasks{t.stage, {}, {}});
    stages.back().receives.push_back(i);
  }
  for (stage_tasks& st : stages) {
    st.sends = st.receives;
    std::sort(st.sends.begin(), st.sends.end());
  }
  return stages;
}

// The rect each rank's working buffer must cover: its own rect and every
// region it sends or receives.
[[nodiscard]] inline std::vector<rect> buffer_hulls(const layout& l, const schedule& s) {
  std::vector<rect> hull(l.rects.size());
  for (std::size_t q = 0; q < hull.size(); ++q) hull[q] = l.rects[q].empty() ? rect{} : l.rects[q];
  for (const task& t : s.tasks) {
    hull[std::size_t(t.dst)] = unite(hull[std::size_t(t.dst)], t.region);
    hull[std::size_t(t.src)] = unite(hull[std::size_t(t.src)], t.region);
  }
  return hull;
}

}  // namespace dsh::detail
