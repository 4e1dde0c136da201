// dsh/detail/execution.hpp — how a schedule runs, shared by validate() and
// both engines so that all three agree on the semantics in dsh/schedule.hpp.
#pragma once

#include <algorithm>
#include <map>
#include <tuple>
#include <utility>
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
[[nodiscard]] inline std::vector<rect> message_regions(const schedule& s, const std::vector<int>& tasks) {
  std::vector<rect> r;
  r.reserve(tasks.size());
  for (int t : tasks) r.push_back(s.tasks[std::size_t(t)].region);
  return r;
}
[[nodiscard]] inline std::vector<rect> message_regions(const schedule& s, const message_plan& m) {
  return message_regions(s, m.tasks);
}

// Per task of a message, in message order: the task's entry of a per-task flag
// vector (plan_fill's from_partial).
[[nodiscard]] inline std::vector<char> message_flags(const std::vector<int>& tasks, const std::vector<char>& per_task) {
  std::vector<char> f;
  f.reserve(tasks.size());
  for (int t : tasks) f.push_back(per_task[std::size_t(t)]);
  return f;
}
[[nodiscard]] inline std::vector<char> message_flags(const message_plan& m, const std::vector<char>& per_task) {
  return message_flags(m.tasks, per_task);
}

// The rect rank q's working buffer must cover: its own rect and every
// region it sends or receives.
[[nodiscard]] inline rect buffer_hull(const layout& l, const schedule& s, int q) {
  rect hull = l.rects[std::size_t(q)].empty() ? rect{} : l.rects[std::size_t(q)];
  for (const task& t : s.tasks)
    if (t.dst == q || t.src == q) hull = unite(hull, t.region);
  return hull;
}

// The same for every rank.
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

namespace dsh::detail {

// One rank's part of a schedule as a dataflow graph, for engines that run
// stages as far ahead as the pixels allow (dsh/mpi/exchange.hpp). Derived
// only from the tasks the rank sends or receives (a rank may hold only
// those), so the graph is the same whatever else the schedule holds, as
// long as those tasks keep their relative order.
//
// A message is every task of one (src, dst, stage), in task order, as
// plan_execution groups them. The stage semantics of dsh/schedule.hpp are
// kept per pixel: a send of stage k must be built after every piece of an
// earlier stage received into its regions, and before any piece of stage
// k or later received into them; a piece is applied after the pieces before
// it in canonical order that it overlaps. Pieces of different tiles never
// overlap, so only pieces of one tile are compared.
struct flow_message {
  int stage = 0;
  int peer = 0;            // dst of a send, src of a receive
  std::vector<int> tasks;  // task indices, in task order
};

struct flow_piece {
  int task = 0;
  int message = 0;  // index into rank_flow::in
  int piece = 0;    // position within that message
};

struct rank_flow {
  std::vector<flow_message> out, in;  // by (stage, peer)
  std::vector<flow_piece> pieces;     // received pieces in canonical order (stage, then stage_order's)
  // Counts of what must happen first (arrival of its message not included
  // for pieces), and the edges that count them down.
  std::vector<int> send_waits, piece_waits;
  std::vector<std::vector<int>> piece_then_send, piece_then_piece, send_then_piece;
  // Messages with the same peer and tag (stages congruent modulo the tag
  // period) must not be in flight together: the earlier such receive
  // (send) of each, or -1.
  std::vector<int> in_after, out_after;
};

[[nodiscard]] inline rank_flow plan_flow(const schedule& s, const std::vector<int>& order, int me, int tag_period) {
  rank_flow f;
  std::vector<int> mine;  // tasks me sends or receives, ascending
  for (std::size_t i = 0; i < s.tasks.size(); ++i)
    if (s.tasks[i].src == me || s.tasks[i].dst == me) mine.push_back(int(i));
  auto group = [&](bool sending) {
    std::vector<int> v;
    for (int t : mine)
      if ((sending ? s.tasks[std::size_t(t)].src : s.tasks[std::size_t(t)].dst) == me) v.push_back(t);
    std::stable_sort(v.begin(), v.end(), [&](int a, int b) {
      const task &ta = s.tasks[std::size_t(a)], &tb = s.tasks[std::size_t(b)];
      const int pa = sending ? ta.dst : ta.src, pb = sending ? tb.dst : tb.src;
      return std::tie(ta.stage, pa) < std::tie(tb.stage, pb);
    });
    std::vector<flow_message> msgs;
    for (int t : v) {
      const task& tk = s.tasks[std::size_t(t)];
      const int peer = sending ? tk.dst : tk.src;
      if (msgs.empty() || msgs.back().stage != tk.stage || msgs.back().peer != peer)
        msgs.push_back(flow_message{tk.stage, peer, {}});
      msgs.back().tasks.push_back(t);
    }
    return msgs;
  };
  f.out = group(true);
  f.in = group(false);
  // Received pieces in canonical order: stage, then stage_order's key for one dst.
  for (std::size_t m = 0; m < f.in.size(); ++m)
    for (std::size_t p = 0; p < f.in[m].tasks.size(); ++p) f.pieces.push_back(flow_piece{f.in[m].tasks[p], int(m), int(p)});
  auto key = [&](const flow_piece& fp) {
    const task& t = s.tasks[std::size_t(fp.task)];
    const int pos = order[std::size_t(t.src)];
    return std::make_tuple(t.stage, t.src_in_front ? 0 : 1, t.src_in_front ? -pos : pos, fp.task);
  };
  std::sort(f.pieces.begin(), f.pieces.end(), [&](const flow_piece& a, const flow_piece& b) { return key(a) < key(b); });

  f.send_waits.assign(f.out.size(), 0);
  f.piece_waits.assign(f.pieces.size(), 0);
  f.piece_then_send.resize(f.pieces.size());
  f.piece_then_piece.resize(f.pieces.size());
  f.send_then_piece.resize(f.out.size());
  // Pieces and send regions bucketed by tile (tile -1 and others alike: a key).
  std::vector<std::pair<int, int>> piece_by_tile, send_by_tile;  // (tile, index)
  for (std::size_t p = 0; p < f.pieces.size(); ++p) piece_by_tile.emplace_back(s.tasks[std::size_t(f.pieces[p].task)].tile, int(p));
  std::stable_sort(piece_by_tile.begin(), piece_by_tile.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t o = 0; o < f.out.size(); ++o)
    for (int t : f.out[o].tasks) send_by_tile.emplace_back(s.tasks[std::size_t(t)].tile, int(o));
  std::stable_sort(send_by_tile.begin(), send_by_tile.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  auto same_tile = [](const std::vector<std::pair<int, int>>& v, int tile) {
    const auto lo = std::lower_bound(v.begin(), v.end(), tile, [](const auto& e, int x) { return e.first < x; });
    const auto hi = std::upper_bound(v.begin(), v.end(), tile, [](int x, const auto& e) { return x < e.first; });
    return std::make_pair(lo, hi);
  };
  for (std::size_t p = 0; p < f.pieces.size(); ++p) {
    const task& tp = s.tasks[std::size_t(f.pieces[p].task)];
    if (tp.region.empty()) continue;
    // Earlier pieces it overlaps (piece_by_tile keeps canonical order within a tile).
    const auto [lo, hi] = same_tile(piece_by_tile, tp.tile);
    for (auto it = lo; it != hi && it->second != int(p); ++it)
      if (overlaps(s.tasks[std::size_t(f.pieces[std::size_t(it->second)].task)].region, tp.region)) {
        f.piece_then_piece[std::size_t(it->second)].push_back(int(p));
        ++f.piece_waits[p];
      }
    // Sends of its regions: those of its stage or before read the pixels
    // before it, those after it read them after it.
    const auto [slo, shi] = same_tile(send_by_tile, tp.tile);
    int last_send = -1;  // a send with several regions in this tile counts once
    for (auto it = slo; it != shi; ++it) {
      const int o = it->second;
      if (o == last_send) continue;
      bool hit = false;
      for (int t : f.out[std::size_t(o)].tasks) {
        const task& ts = s.tasks[std::size_t(t)];
        hit = hit || (ts.tile == tp.tile && overlaps(ts.region, tp.region));
      }
      if (!hit) continue;
      last_send = o;
      if (f.out[std::size_t(o)].stage <= tp.stage) {
        f.send_then_piece[std::size_t(o)].push_back(int(p));
        ++f.piece_waits[p];
      } else {
        f.piece_then_send[p].push_back(o);
        ++f.send_waits[std::size_t(o)];
      }
    }
  }
  auto chain = [&](const std::vector<flow_message>& msgs) {
    std::vector<int> after(msgs.size(), -1);
    std::map<std::pair<int, int>, int> last;  // (peer, stage mod period) -> message
    for (std::size_t j = 0; j < msgs.size(); ++j) {
      const int residue = ((msgs[j].stage % tag_period) + tag_period) % tag_period;
      auto [it, fresh] = last.try_emplace({msgs[j].peer, residue}, int(j));
      if (!fresh) after[j] = std::exchange(it->second, int(j));
    }
    return after;
  };
  f.in_after = chain(f.in);
  f.out_after = chain(f.out);
  return f;
}

}  // namespace dsh::detail
