// dsh/testing/check_planner.hpp — a rapidcheck property for anyone's planner
// (or anything else that writes a schedule): on generated layouts, the
// schedule it returns must pass dsh::validate exactly; a failure is reported
// with the shrunk layout, the validator's message and the failing pixel's
// account from dsh::explain_pixel (its contributions front to back, the
// merges it went through, the rule broken).
//
//   bool ok = dsh::testing::check_planner("my planner", [](const dsh::layout& l) { return my_plan(l); });
#pragma once

#include <rapidcheck.h>

#include <string>

#include "dsh/error.hpp"
#include "dsh/explain.hpp"
#include "dsh/schedule.hpp"
#include "dsh/testing/generators.hpp"
#include "dsh/testing/reference.hpp"
#include "dsh/validate.hpp"

namespace dsh::testing {

struct planner_check_options {
  int max_ranks = 64;   // layouts of 1..max_ranks ranks (random rects or block grids)
  int max_side = 96;    // screens of 1..max_side pixels per axis
};

// The validator's verdict on s for l, as a report ("" when valid).
[[nodiscard]] inline std::string schedule_report(const layout& l, const schedule& s) {
  try {
    validate(l, s);
    return "";
  } catch (const schedule_error& e) {
    std::string t = "layout: " + layout_text(l) + "\ninvalid schedule: " + e.what() + "\n";
    if (e.has_pixel()) t += to_text(explain_pixel(l, s, e.pixel_x(), e.pixel_y()));
    return t;
  }
}

// f(layout) -> schedule.
template <class F>
bool check_planner(const std::string& description, F f, planner_check_options o = {}) {
  return rc::check(description, [=] {
    const layout l = *gen_any_layout(o.max_ranks, o.max_side);
    const schedule s = f(l);
    const std::string report = schedule_report(l, s);
    if (!report.empty()) RC_FAIL(report);
  });
}

}  // namespace dsh::testing
