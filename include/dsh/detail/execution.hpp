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

// Which of rank q's pixels its working buffer must hold before stage 0, for
// engines that read the rest straight from q's partial image. The buffer's
// content differs from the partial only where q receives, and only what q
// owns is read at the end; so `regions` is every region q receives into or
// owns, plus every region q sends that overlaps one of those (such a send may
// carry pixels composited earlier). Every other send reads pixels that are
// still q's own: from_partial[t] = 1 for those tasks t (src == q). The buffer
// is read nowhere else, so outside `regions` it may hold anything.
struct fill_plan {
  std::vector<rect> regions;
  std::vector<char> from_partial;  // per task of the schedule
};

[[nodiscard]] inline fill_plan plan_fill(const layout& l, const schedule& s, int q) {
  fill_plan f;
  f.from_partial.assign(s.tasks.size(), 0);
  // Pixels q's buffer must hold, bucketed by tile (untiled schedules: one
  // bucket); owner regions not inside one tile go in `wide`, checked against
  // every send.
  const bool tiled = is_tiled(s.kind) && s.tile_columns * s.tile_rows > 1;
  const int buckets = tiled ? s.tile_columns * s.tile_rows : 1;
  std::vector<std::vector<rect>> need(static_cast<std::size_t>(buckets));
  std::vector<rect> wide;
  auto bucket_of_task = [&](const task& t) { return tiled && t.tile >= 0 && t.tile < buckets ? t.tile : 0; };
  for (const task& t : s.tasks)
    if (t.dst == q && !t.region.empty()) need[std::size_t(bucket_of_task(t))].push_back(t.region);
  if (tiled) {
    const tiling tl(l.width, l.height, s.tile_columns, s.tile_rows);
    for (const owner_region& o : s.owners) {
      if (o.owner != q || o.region.empty()) continue;
      const int d = l.screen().contains(o.region) ? tl.tile_of(o.region.x0, o.region.y0) : -1;
      if (d >= 0 && tl.tile(d).contains(o.region))
        need[std::size_t(d)].push_back(o.region);
      else
        wide.push_back(o.region);
    }
  } else {
    for (const owner_region& o : s.owners)
      if (o.owner == q && !o.region.empty()) need[0].push_back(o.region);
  }
  auto overlaps_any = [](const rect& r, const std::vector<rect>& v) {
    return std::any_of(v.begin(), v.end(), [&](const rect& x) { return overlaps(r, x); });
  };
  std::vector<std::vector<rect>> sends(static_cast<std::size_t>(buckets));
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    const task& t = s.tasks[i];
    if (t.src != q || t.region.empty()) continue;
    const std::size_t b = std::size_t(bucket_of_task(t));
    if (overlaps_any(t.region, need[b]) || (tiled && overlaps_any(t.region, wide)))
      sends[b].push_back(t.region);
    else
      f.from_partial[i] = 1;
  }
  // The union of the bucket's rects, minus rects another one contains (DSH's
  // receive regions grow inside the tile a rank owns).
  for (std::size_t b = 0; b < need.size(); ++b) {
    std::vector<rect>& v = need[b];
    v.insert(v.end(), sends[b].begin(), sends[b].end());
    std::sort(v.begin(), v.end(), [](const rect& a, const rect& c) { return a.area() > c.area(); });
    for (std::size_t i = 0; i < v.size(); ++i) {
      bool inside = false;
      for (std::size_t j = 0; j < i && !inside; ++j) inside = v[j].contains(v[i]);
      if (!inside) f.regions.push_back(v[i]);
    }
  }
  f.regions.insert(f.regions.end(), wide.begin(), wide.end());
  return f;
}

}  // namespace dsh::detail
