// validate(layout, schedule) (dsh/validate.hpp) rejects every kind of broken schedule.
#include <catch2/catch.hpp>

#include <functional>

#include "dsh/scene/order.hpp"
#include "dsh/plan.hpp"
#include "dsh/validate.hpp"
#include "support/hand_schedule.hpp"

using dsh::rect;
using dsh::task;

using dsh_test::schedule_of;

namespace {

// Three ranks covering the same 4x4 square, front to back 0, 1, 2.
dsh::layout stacked() {
  return dsh::layout{.width = 4, .height = 4, .order = {0, 1, 2}, .rects = {{0, 0, 4, 4}, {0, 0, 4, 4}, {0, 0, 4, 4}}};
}


void expect_invalid(const dsh::layout& l, const dsh::schedule& s, const std::string& words) {
  try {
    dsh::validate(l, s);
    FAIL("expected dsh::schedule_error containing \"" << words << "\"");
  } catch (const dsh::schedule_error& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(words) != std::string::npos);
  }
}

const rect all{0, 0, 4, 4};

}  // namespace

TEST_CASE("hand-made valid schedules pass", "[validate]") {
  const dsh::layout l = stacked();
  // Chain: 2 -> 1 (behind), then 1 -> 0 (behind).
  CHECK_NOTHROW(dsh::validate(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{all, 0}})));
  // Direct: 0 and 2 both send to 1 in one stage (canonical order combines them).
  CHECK_NOTHROW(dsh::validate(l, schedule_of(l, {{0, 0, 0, 1, all, true}, {0, 0, 2, 1, all, false}}, {{all, 1}})));
  // Sending transparent pixels is harmless: rank 2 sends a region it has nothing in.
  dsh::layout partial = l;
  partial.rects[2] = {0, 0, 2, 2};
  CHECK_NOTHROW(dsh::validate(partial, schedule_of(partial, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{all, 0}})));
}

TEST_CASE("order, adjacency and double use are checked per pixel", "[validate]") {
  const dsh::layout l = stacked();
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 0, all, false}, {0, 1, 1, 0, all, false}}, {{all, 0}}),
                 "not adjacent");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, true}, {0, 1, 1, 0, all, false}}, {{all, 0}}),
                 "src_in_front, but the sent pixels lie behind");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, true}}, {{all, 0}}),
                 "src_in_front, but the sent pixels lie behind");
  expect_invalid(l, schedule_of(l, {{0, 0, 0, 1, all, false}, {0, 1, 2, 1, all, false}}, {{all, 1}}),
                 "src behind, but the sent pixels lie in front");
  // The same transfer twice in one stage, or again later from stale pixels.
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{all, 0}}),
                 "used twice");
  expect_invalid(l,
                 schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}, {0, 2, 2, 0, all, false}}, {{all, 0}}),
                 "used twice");
  // Rank 1 forwards in the stage it receives.
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 0, 1, 0, all, false}}, {{all, 0}}),
                 "both sends and receives this pixel in stage 0");
}

TEST_CASE("lost contributions and ownership are checked", "[validate]") {
  const dsh::layout l = stacked();
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}}, {{all, 0}}), "lost: ranks 1, 2");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{all, 1}}),
                 "the owner holds contributions 1..2 of 3 (lost: ranks 0)");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{{0, 0, 4, 2}, 0}}),
                 "no owner");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, all, false}}, {{all, 0}, {{1, 1, 2, 2}, 2}}),
                 "also owned by rank 0");
  // Losing one pixel is enough.
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, all, false}, {0, 1, 1, 0, {0, 0, 4, 3}, false}, {0, 1, 1, 0, {0, 3, 3, 4}, false}}, {{all, 0}}),
                 "pixel (3,3)");
}

TEST_CASE("malformed tasks and owners are named", "[validate]") {
  const dsh::layout l = stacked();
  const std::vector<dsh::owner_region> o{{all, 0}};
  expect_invalid(l, schedule_of(l, {{0, 0, 1, 1, all, false}}, o), "cannot send to itself");
  expect_invalid(l, schedule_of(l, {{0, 0, 3, 1, all, false}}, o), "tasks[0] {tile 0, stage 0, 3 -> 1, [0,0,4,4], src behind}: rank outside 0..2");
  expect_invalid(l, schedule_of(l, {{0, -1, 2, 1, all, false}}, o), "negative stage");
  expect_invalid(l, schedule_of(l, {{1, 0, 2, 1, all, false}}, o), "tile outside 0..0");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, {0, 0, 5, 4}, false}}, o), "not inside its tile");
  expect_invalid(l, schedule_of(l, {{0, 0, 2, 1, {2, 2, 2, 4}, false}}, o), "empty or inverted region");
  expect_invalid(l, schedule_of(l, {}, {{all, 7}}), "owners[0].owner = 7");
  dsh::schedule s = schedule_of(l, {}, o);
  s.ranks = 4;
  expect_invalid(l, s, "the layout has 3 ranks");
}

TEST_CASE("mutating any task of a real DSH schedule is caught", "[validate]") {
  const dsh::block_grid g = dsh::uniform_grid({{0, 0, 0}, {1, 1, 1}}, 2, 2, 2);
  const dsh::layout l = dsh::block_layout(g, dsh::orbit_camera({0, 0, 0}, {1, 1, 1}, 40, 40, dsh::orbit{25, 15}));
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(40, 40, 2, 2));
  REQUIRE_NOTHROW(dsh::validate(l, s));
  int caught = 0, harmless = 0;
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    dsh::schedule dropped = s;
    dropped.tasks.erase(dropped.tasks.begin() + std::ptrdiff_t(i));
    CHECK_THROWS_AS(dsh::validate(l, dropped), dsh::schedule_error);
    dsh::schedule flipped = s;
    flipped.tasks[i].src_in_front = !flipped.tasks[i].src_in_front;
    try {
      dsh::validate(l, flipped);
      ++harmless;  // only possible where the two sides never both have pixels
    } catch (const dsh::schedule_error&) {
      ++caught;
    }
    dsh::schedule swapped = s;
    std::swap(swapped.tasks[i].src, swapped.tasks[i].dst);
    CHECK_THROWS_AS(dsh::validate(l, swapped), dsh::schedule_error);
  }
  CHECK(caught > 0);
  INFO("flips that change no pixel: " << harmless);
}

TEST_CASE("the unordered rule: any disjoint sets may join, each contribution once, the owner holds all", "[validate][unordered]") {
  const dsh::layout l = stacked();
  auto unordered = [&](std::vector<task> tasks, std::vector<dsh::owner_region> owners) {
    dsh::schedule s = schedule_of(l, std::move(tasks), std::move(owners));
    s.ordered = false;
    return s;
  };
  // 0 and 2 are not neighbours in visibility order: wrong for over, right for the z-buffer.
  const std::vector<task> skip = {{0, 0, 0, 2, all, true}, {0, 1, 2, 1, all, false}};
  expect_invalid(l, schedule_of(l, skip, {{all, 1}}), "not adjacent");
  CHECK_NOTHROW(dsh::validate(l, unordered(skip, {{all, 1}})));
  // src_in_front plays no part.
  CHECK_NOTHROW(dsh::validate(l, unordered({{0, 0, 2, 0, all, true}, {0, 1, 1, 0, all, true}}, {{all, 0}})));
  // A contribution used twice, named as sets.
  expect_invalid(l, unordered({{0, 0, 0, 1, all, true}, {0, 1, 0, 1, all, true}, {0, 2, 2, 1, all, true}}, {{all, 1}}),
                 "pixel (0,0): rank 0 sends contribution 0 of 3, rank 1 holds contributions {0, 1}: a contribution would be used twice");
  expect_invalid(l, unordered({{0, 0, 0, 2, all, true}, {0, 1, 2, 1, all, true}, {0, 2, 1, 0, all, true}}, {{all, 0}}),
                 "rank 1 sends contributions {0, 1, 2} of 3, rank 0 holds contribution 0");
  // A contribution lost.
  expect_invalid(l, unordered({{0, 0, 0, 2, all, true}}, {{all, 2}}),
                 "the owner holds contributions {0, 2} of 3 (lost: ranks 1)");
  // The stage rule stands: no rank sends and receives a pixel in one stage.
  expect_invalid(l, unordered({{0, 0, 0, 1, all, true}, {0, 0, 1, 2, all, true}}, {{all, 2}}),
                 "both sends and receives this pixel in stage 0");
}

TEST_CASE("the unordered rule past 64 contributions a pixel", "[validate][unordered]") {
  // 130 ranks stacked on one 2x1 screen; a chain 129 -> 128 -> ... -> 0 in
  // one task per stage, then a broken copy that sends 64's set twice.
  const int n = 130;
  dsh::layout l{.width = 2, .height = 1, .order = {}, .rects = {}};
  for (int q = 0; q < n; ++q) {
    l.order.push_back((q * 7) % n);  // a permutation (7 and 130 are coprime)
    l.rects.push_back({0, 0, 2, 1});
  }
  const rect screen{0, 0, 2, 1};
  std::vector<task> chain;
  for (int q = n - 1; q > 0; --q) chain.push_back({0, n - 1 - q, q, q - 1, screen, true});
  dsh::schedule s = schedule_of(l, chain, {{screen, 0}});
  s.ordered = false;
  CHECK_NOTHROW(dsh::validate(l, s));
  s.tasks.push_back({0, n, 64, 0, screen, true});
  expect_invalid(l, s, "a contribution would be used twice");
  s.tasks.pop_back();
  s.tasks.erase(s.tasks.begin() + 60);  // 69 -> 68 dropped: 69..129 never reach rank 0
  expect_invalid(l, s, "(lost: ranks ");
}
