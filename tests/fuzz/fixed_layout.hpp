// fixed_layout.hpp — the layout fuzz_schedule_json checks schedules against
// (overlapping rects, one empty rank, visibility order not rank order); the
// seed writer plans it with every method.
#pragma once

#include "dsh/layout.hpp"

namespace dsh_fuzz {

inline dsh::layout fixed_layout() {
  dsh::layout x;
  x.width = 24;
  x.height = 16;
  x.rects = {dsh::rect{0, 0, 14, 10}, dsh::rect{6, 4, 24, 16}, dsh::rect{}, dsh::rect{3, 2, 20, 13}};
  x.order = {2, 0, 3, 1};
  return x;
}

}  // namespace dsh_fuzz
