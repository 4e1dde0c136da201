// dsh/explain.hpp — what a schedule does to one pixel, step by step.
//
// explain_pixel(layout, schedule, x, y) follows pixel (x, y) through the
// schedule with the semantics of dsh/schedule.hpp and the rules validate()
// checks (dsh/validate.hpp): its contributors in visibility order (front
// first; contribution i is the i-th of them), every task that covers it in
// the order the engines apply them (stage by stage, each stage's receives in
// canonical order), the range of contributions each rank holds after each
// step, its final owner, and for every contributor the stage in which its
// contribution reaches that owner. A broken rule stops the walk and is named
// in `violation`, with the words validate() uses for it.
//
// validate() proves every pixel of the screen at once and says only where
// the first violation is; explain_pixel() is its per-pixel account, for the
// teaching explorer (dsh-plan --html), dsh-plan --explain, and checking
// someone else's schedule (dsh-check). Cost: O(tasks log tasks) for one pixel.
//
// An unordered schedule (schedule.ordered false, for the z-buffer) is
// followed with validate()'s unordered rule: a rank holds a set of
// contributions, listed in the steps' *_set members; the *_lo/*_hi members
// are then the sets' least and greatest members.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/detail/merge_rule.hpp"
#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"

namespace dsh {

struct pixel_contributor {
  int rank = 0;
  int position = 0;            // the rank's visibility position in the layout (0 = front)
  int reaches_owner_stage = -1;  // stage in which it reaches the final owner; -1: it is the
                                 // owner's own contribution; -2: it never does
  friend bool operator==(const pixel_contributor&, const pixel_contributor&) = default;
};

// One task covering the pixel, as applied.
struct pixel_step {
  int stage = 0;
  int task = 0;                // index into schedule.tasks
  int src = 0;
  int dst = 0;
  bool src_in_front = false;
  int sent_lo = 0, sent_hi = -1;  // contributions the sender held (none: hi < lo, a transparent send)
  int held_lo = 0, held_hi = -1;  // what dst holds after the step
  std::vector<int> sent_set{}, held_set{};  // unordered schedules: the sets, increasing
  friend bool operator==(const pixel_step&, const pixel_step&) = default;
};

struct pixel_explanation {
  int x = 0, y = 0;
  std::vector<pixel_contributor> contributors;  // front to back
  std::vector<pixel_step> steps;                // in apply order, up to a violation
  int owner = -1;                               // -1: no owner region covers the pixel
  int owner_lo = 0, owner_hi = -1;              // what the owner holds at the end
  bool ordered = true;                          // the schedule's rule (schedule.ordered)
  std::vector<int> owner_set{};                 // unordered: what the owner holds, increasing
  std::string violation;                        // empty when the pixel is composited right
  [[nodiscard]] bool valid() const noexcept { return violation.empty(); }
  friend bool operator==(const pixel_explanation&, const pixel_explanation&) = default;
};

// The layout and schedule must be well formed (validate(layout) passes and
// every task names ranks and tiles that exist); rule violations are what
// this reports. Throws dsh::error for a pixel outside the screen.
[[nodiscard]] inline pixel_explanation explain_pixel(const layout& l, const schedule& s, int x, int y) {
  if (x < 0 || y < 0 || x >= l.width || y >= l.height)
    throw error(-1, "pixel", "(" + std::to_string(x) + "," + std::to_string(y) + ")",
                "outside the " + std::to_string(l.width) + "x" + std::to_string(l.height) + " screen");
  pixel_explanation e;
  e.x = x;
  e.y = y;
  const int n = l.size();
  auto covers = [&](const rect& r) { return x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1; };

  // Contributors front to back; lo/hi: the range each rank holds.
  std::vector<int> lo(std::size_t(n), 0), hi(std::size_t(n), -1), sent(std::size_t(n), -1);
  for (int q : front_to_back(l)) {
    bool has = false;
    if (l.has_tight()) {
      for (const tile_rect& tr : l.tight[std::size_t(q)]) has = has || covers(tr.bounds);
    } else {
      has = covers(l.rects[std::size_t(q)]);
    }
    if (!has) continue;
    const int index = int(e.contributors.size());
    e.contributors.push_back({q, l.order[std::size_t(q)], -2});
    lo[std::size_t(q)] = hi[std::size_t(q)] = index;
  }
  const int m = int(e.contributors.size());
  e.ordered = s.ordered;
  // The unordered rule: the set each rank holds (held[q][i]: contribution i).
  std::vector<std::vector<char>> held;
  auto members = [&](int q) {
    std::vector<int> v;
    for (int i = 0; i < m; ++i)
      if (held[std::size_t(q)][std::size_t(i)]) v.push_back(i);
    return v;
  };
  auto bounds_of = [](const std::vector<int>& v, int& lo_out, int& hi_out) {
    lo_out = v.empty() ? 0 : v.front();
    hi_out = v.empty() ? -1 : v.back();
  };
  if (!s.ordered) {
    held.assign(std::size_t(n), std::vector<char>(std::size_t(m), 0));
    for (int q = 0; q < n; ++q)
      if (hi[std::size_t(q)] >= lo[std::size_t(q)]) held[std::size_t(q)][std::size_t(lo[std::size_t(q)])] = 1;
  }

  auto walk = [&]() -> bool {
    for (const detail::stage_tasks& st : detail::stage_order(s, l.order)) {
      for (int ti : st.receives)
        if (covers(s.tasks[std::size_t(ti)].region)) sent[std::size_t(s.tasks[std::size_t(ti)].src)] = st.stage;
      for (int ti : st.receives) {
        const task& t = s.tasks[std::size_t(ti)];
        if (!covers(t.region)) continue;
        pixel_step p{t.stage, ti, t.src, t.dst, t.src_in_front, lo[std::size_t(t.src)], hi[std::size_t(t.src)], 0, -1};
        int& dlo = lo[std::size_t(t.dst)];
        int& dhi = hi[std::size_t(t.dst)];
        auto fail = [&](const std::string& why) {
          e.violation = "tasks[" + std::to_string(ti) + "] (stage " + std::to_string(t.stage) + ", " + std::to_string(t.src) +
                        " -> " + std::to_string(t.dst) + "): " + why;
          p.held_lo = dlo;
          p.held_hi = dhi;
          e.steps.push_back(p);
          return false;
        };
        if (!s.ordered) {
          p.sent_set = members(t.src);
          p.held_set = members(t.dst);
          bounds_of(p.sent_set, p.sent_lo, p.sent_hi);
          bounds_of(p.held_set, dlo, dhi);
        }
        if (sent[std::size_t(t.dst)] == st.stage)
          return fail("rank " + std::to_string(t.dst) + " both sends and receives this pixel in stage " + std::to_string(t.stage));
        if (!s.ordered) {
          for (int i : p.sent_set)
            if (held[std::size_t(t.dst)][std::size_t(i)])
              return fail(detail::merge_set_text(t.src, p.sent_set, m, t.dst, p.held_set) + ": " +
                          detail::fault_text(detail::merge_fault::used_twice));
          for (int i : p.sent_set) held[std::size_t(t.dst)][std::size_t(i)] = 1;
          p.held_set = members(t.dst);
          bounds_of(p.held_set, dlo, dhi);
          p.held_lo = dlo;
          p.held_hi = dhi;
          e.steps.push_back(p);
          continue;
        }
        if (const detail::merge_fault f = detail::merge_range(p.sent_lo, p.sent_hi, dlo, dhi, t.src_in_front);
            f != detail::merge_fault::none)
          return fail(detail::merge_text(t.src, p.sent_lo, p.sent_hi, m, t.dst, dlo, dhi) + ": " + detail::fault_text(f));
        p.held_lo = dlo;
        p.held_hi = dhi;
        e.steps.push_back(p);
      }
    }
    return true;
  };
  const bool walked = walk();

  int owners = 0;
  for (const owner_region& o : s.owners)
    if (covers(o.region)) {
      if (owners++ == 0) e.owner = o.owner;
      else if (walked && e.violation.empty())
        e.violation = "owned by both rank " + std::to_string(e.owner) + " and rank " + std::to_string(o.owner);
    }
  if (e.owner >= 0) {
    e.owner_lo = lo[std::size_t(e.owner)];
    e.owner_hi = hi[std::size_t(e.owner)];
    if (!s.ordered) e.owner_set = members(e.owner);
    // When each contribution arrived at the owner.
    std::vector<int> at(std::size_t(m), -2);
    for (int i = 0; i < m; ++i)
      if (e.contributors[std::size_t(i)].rank == e.owner) at[std::size_t(i)] = -1;
    for (const pixel_step& p : e.steps)
      if (p.dst == e.owner) {
        if (!s.ordered) {
          for (int i : p.sent_set)
            if (at[std::size_t(i)] == -2) at[std::size_t(i)] = p.stage;
          continue;
        }
        for (int i = std::max(p.sent_lo, 0); i <= p.sent_hi && i < m; ++i)
          if (at[std::size_t(i)] == -2) at[std::size_t(i)] = p.stage;
      }
    // Only what the owner holds at the end has reached it.
    for (int i = 0; i < m; ++i)
      if (s.ordered ? i < e.owner_lo || i > e.owner_hi : !held[std::size_t(e.owner)][std::size_t(i)]) at[std::size_t(i)] = -2;
    for (int i = 0; i < m; ++i) e.contributors[std::size_t(i)].reaches_owner_stage = at[std::size_t(i)];
  }
  if (walked && e.violation.empty() && m > 0) {
    if (e.owner < 0)
      e.violation = "has " + std::to_string(m) + " contributions but no owner";
    else if (!s.ordered && int(e.owner_set.size()) != m)
      e.violation = "the owner, rank " + std::to_string(e.owner) + ", holds " + detail::set_text(e.owner_set) + " of " +
                    std::to_string(m);
    else if (s.ordered && (e.owner_lo != 0 || e.owner_hi != m - 1))
      e.violation = "the owner, rank " + std::to_string(e.owner) + ", holds " +
                    detail::range_text(e.owner_lo, e.owner_hi) + " of " + std::to_string(m);
  }
  return e;
}

// A person's account of an explanation, one fact per line.
[[nodiscard]] inline std::string to_text(const pixel_explanation& e) {
  std::string t = "pixel (" + std::to_string(e.x) + "," + std::to_string(e.y) + "): ";
  const int m = int(e.contributors.size());
  if (m == 0) t += "no contributors";
  else t += std::to_string(m) + (m == 1 ? " contributor" : " contributors") + ", front to back:";
  t += "\n";
  for (int i = 0; i < m; ++i) {
    const pixel_contributor& c = e.contributors[std::size_t(i)];
    t += "  contribution " + std::to_string(i) + ": rank " + std::to_string(c.rank) + " (visibility position " +
         std::to_string(c.position) + ")";
    if (c.reaches_owner_stage == -1) t += ", the owner's own";
    else if (c.reaches_owner_stage >= 0) t += ", reaches the owner in stage " + std::to_string(c.reaches_owner_stage);
    else if (e.owner >= 0) t += ", never reaches the owner";
    t += "\n";
  }
  for (const pixel_step& p : e.steps) {
    t += "  stage " + std::to_string(p.stage) + ", tasks[" + std::to_string(p.task) + "]: rank " + std::to_string(p.src) +
         " -> rank " + std::to_string(p.dst) + (!e.ordered ? "" : p.src_in_front ? " (in front)" : " (behind)") + ": ";
    if (p.sent_hi < p.sent_lo) t += e.ordered ? "transparent here, nothing to combine" : "nothing drawn here, nothing to combine";
    else if (e.ordered) t += "sends " + detail::range_text(p.sent_lo, p.sent_hi) + "; rank " + std::to_string(p.dst) + " now holds " +
              detail::range_text(p.held_lo, p.held_hi);
    else t += "sends " + detail::set_text(p.sent_set) + "; rank " + std::to_string(p.dst) + " now holds " +
              detail::set_text(p.held_set);
    t += "\n";
  }
  if (e.owner >= 0)
    t += "  owner: rank " + std::to_string(e.owner) + ", holding " +
         (e.ordered ? detail::range_text(e.owner_lo, e.owner_hi) : detail::set_text(e.owner_set)) + "\n";
  else
    t += "  owner: none\n";
  t += !e.valid()  ? "  rule broken: " + e.violation + "\n"
       : e.ordered ? "  valid: every contribution reaches the owner once, in visibility order\n"
                   : "  valid: every contribution reaches the owner once (unordered: any order)\n";
  return t;
}

}  // namespace dsh
