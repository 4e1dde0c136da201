// dsh/detail/execution.hpp — how a schedule runs, shared by validate() and
// both engines so that all three agree on the semantics in dsh/schedule.hpp.
#pragma once

#include <algorithm>
#include <tuple>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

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

// One message: all tasks of one (src, dst) pair in one stage, ascending task index.
struct message_plan {
  int src = 0;
  int dst = 0;
  std::vector<int> tasks;
};

struct stage_plan {
  int stage = 0;
  std::vector<message_plan> messages;  // ordered by (src, dst)
  std::vector<int> receives;           // task indices in canonical apply order (by dst)
};

// Stages with their messages; message_of[t] / piece_of[t] locate task t
// (message index within its stage, position within the message).
struct execution_plan {
  std::vector<stage_plan> stages;
  std::vector<int> message_of;
  std::vector<int> piece_of;
};

[[nodiscard]] inline execution_plan plan_execution(const schedule& s, const std::vector<int>& order) {
  execution_plan p;
  p.message_of.assign(s.tasks.size(), -1);
  p.piece_of.assign(s.tasks.size(), -1);
  for (stage_tasks& st : stage_order(s, order)) {
    stage_plan sp;
    sp.stage = st.stage;
    std::vector<int> by_pair = st.sends;
    std::stable_sort(by_pair.begin(), by_pair.end(), [&](int a, int b) {
      const task &ta = s.tasks[std::size_t(a)], &tb = s.tasks[std::size_t(b)];
      return std::tie(ta.src, ta.dst) < std::tie(tb.src, tb.dst);
    });
    for (int t : by_pair) {
      const task& tk = s.tasks[std::size_t(t)];
      if (sp.messages.empty() || sp.messages.back().src != tk.src || sp.messages.back().dst != tk.dst)
        sp.messages.push_back(message_plan{tk.src, tk.dst, {}});
      p.message_of[std::size_t(t)] = int(sp.messages.size()) - 1;
      p.piece_of[std::size_t(t)] = int(sp.messages.back().tasks.size());
      sp.messages.back().tasks.push_back(t);
    }
    sp.receives = std::move(st.receives);
    p.stages.push_back(std::move(sp));
  }
  return p;
}

// The regions of a message's tasks, in message order.
[[nodiscard]] inline std::vector<rect> message_regions(const schedule& s, const message_plan& m) {
  std::vector<rect> r;
  r.reserve(m.tasks.size());
  for (int t : m.tasks) r.push_back(s.tasks[std::size_t(t)].region);
  return r;
}

// Per task of a message, in message order: the task's entry of a per-task flag
// vector (plan_fill's from_partial).
[[nodiscard]] inline std::vector<char> message_flags(const message_plan& m, const std::vector<char>& per_task) {
  std::vector<char> f;
  f.reserve(m.tasks.size());
  for (int t : m.tasks) f.push_back(per_task[std::size_t(t)]);
  return f;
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
