// tests/support/toys.hpp — a method and an operator that dsh does not ship,
// defined the way a user would (no dsh header is edited): they prove that a
// new strategy is one planner + one table row, and a new operator one policy
// type. Used by the unit tests and the MPI tests (no test framework here).
#pragma once

#include <algorithm>
#include <span>
#include <string_view>

#include "dsh/blend.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"

namespace dsh_test {

// "sequential": the rank at visibility position k + 1 sends its rect to the
// front-most rank in stage k, which composites it behind what it holds; the
// front-most rank owns the screen. n - 1 stages, the slowest possible schedule.
inline dsh::schedule plan_sequential(const dsh::layout& l, const dsh::plan_options&) {
  dsh::validate(l);
  dsh::schedule s;
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  const std::vector<int> ranks = dsh::front_to_back(l);
  int stage = 0;
  for (std::size_t k = 1; k < ranks.size(); ++k) {
    const dsh::rect r = l.rects[std::size_t(ranks[k])];
    if (r.empty()) continue;
    s.tasks.push_back(dsh::task{0, stage++, ranks[k], ranks[0], r, false});
  }
  s.owners.push_back(dsh::owner_region{l.screen(), ranks[0]});
  return s;
}

// The one table row (a user's own: dsh::strategies is not edited).
inline constexpr dsh::strategy sequential{"sequential", "toy: everyone sends to the front-most rank, one per stage",
                                          false, {}, &plan_sequential};

// A toy operator: per-channel maximum (maximum intensity projection of
// premultiplied pixels). Order-independent, identity = transparent.
struct max_blend {
  static constexpr std::string_view name = "max";
  template <dsh::pixel_format P>
  static constexpr bool is_active(const P& p) noexcept {
    return dsh::pixel_traits<P>::decode(p.a) > 0.0f;
  }
  template <dsh::pixel_format P>
  static bool is_identity(const P& p) noexcept {
    return dsh::over_blend::is_identity(p);
  }
  template <dsh::pixel_format P>
  static constexpr P identity() noexcept {
    return P{};
  }
  template <dsh::pixel_format Front, dsh::pixel_format Back>
  static void into_back(std::span<const Front> front, std::span<Back> back) noexcept {
    for (std::size_t i = 0; i < front.size(); ++i) back[i] = dsh::encode<Back>(max_of(dsh::decode(front[i]), dsh::decode(back[i])));
  }
  template <dsh::pixel_format Front, dsh::pixel_format Back>
  static void into_front(std::span<Front> front, std::span<const Back> back) noexcept {
    for (std::size_t i = 0; i < front.size(); ++i) front[i] = dsh::encode<Front>(max_of(dsh::decode(front[i]), dsh::decode(back[i])));
  }
  static constexpr dsh::rgba32f max_of(const dsh::rgba32f& a, const dsh::rgba32f& b) noexcept {
    return {std::max(a.r, b.r), std::max(a.g, b.g), std::max(a.b, b.b), std::max(a.a, b.a)};
  }
};
static_assert(dsh::blend_policy<max_blend>);

}  // namespace dsh_test
