// explain_pixel (dsh/explain.hpp): one pixel's account of a schedule, and its
// agreement with validate() on the pixel validate() names.
#include <catch2/catch.hpp>

#include "dsh/explain.hpp"
#include "dsh/json.hpp"
#include "dsh/plan.hpp"
#include "dsh/scene.hpp"
#include "dsh/validate.hpp"
#include "support/hand_schedule.hpp"

using dsh_test::schedule_of;

namespace {

// Four ranks in a row, overlapping their neighbours, front to back 0..3:
// rank q covers columns [2q, 2q + 4) of an 10x2 screen.
dsh::layout row() {
  return dsh::layout{.width = 10, .height = 2, .order = {0, 1, 2, 3}, .rects = {{0, 0, 4, 2}, {2, 0, 6, 2}, {4, 0, 8, 2}, {6, 0, 10, 2}}};
}


}  // namespace

TEST_CASE("a pixel's contributors, steps, owner and arrival stages", "[explain]") {
  const dsh::layout l = row();
  // Pixel (5, 0) lies in ranks 1 and 2. Stage 0: 2 -> 1 (behind); stage 1: 1 -> 0 (behind).
  const dsh::rect px{4, 0, 6, 2};
  const dsh::schedule s = schedule_of(l, {{0, 0, 2, 1, px, false}, {0, 1, 1, 0, px, false}, {0, 1, 3, 0, {9, 0, 10, 1}, false}},
                                      {{px, 0}});
  const dsh::pixel_explanation e = dsh::explain_pixel(l, s, 5, 0);
  INFO(dsh::to_text(e));
  REQUIRE(e.contributors.size() == 2);
  CHECK(e.contributors[0] == dsh::pixel_contributor{1, 1, 1});
  CHECK(e.contributors[1] == dsh::pixel_contributor{2, 2, 1});
  REQUIRE(e.steps.size() == 2);  // the task at (9, 0) does not cover the pixel
  CHECK(e.steps[0] == dsh::pixel_step{0, 0, 2, 1, false, 1, 1, 0, 1});
  CHECK(e.steps[1] == dsh::pixel_step{1, 1, 1, 0, false, 0, 1, 0, 1});  // rank 0 had nothing here
  CHECK(e.owner == 0);
  CHECK(e.owner_lo == 0);
  CHECK(e.owner_hi == 1);
  CHECK(e.valid());
  const std::string text = dsh::to_text(e);
  CHECK(text.find("contribution 1: rank 2 (visibility position 2), reaches the owner in stage 1") != std::string::npos);
  const nlohmann::json j = dsh::to_json(e);
  CHECK(j["owner_holds"] == nlohmann::json::array({0, 1}));
  CHECK(j["steps"][0]["sent"] == nlohmann::json::array({1, 1}));
  CHECK(j["valid"] == true);
  // The pixel at (9, 1) has one contributor, rank 3, and no owner.
  const dsh::pixel_explanation lone = dsh::explain_pixel(l, s, 9, 1);
  CHECK(!lone.valid());
  CHECK(lone.violation == "has 1 contributions but no owner");
  CHECK_THROWS_WITH(dsh::explain_pixel(l, s, 10, 0), Catch::Contains("outside the 10x2 screen"));
}

TEST_CASE("a broken rule: the step that breaks it, in validate()'s words", "[explain]") {
  const dsh::layout l = row();
  const dsh::rect px{4, 0, 6, 2};
  // Rank 2 sends in front of rank 1: wrong side.
  const dsh::schedule s = schedule_of(l, {{0, 0, 2, 1, px, true}}, {{px, 1}});
  const dsh::pixel_explanation e = dsh::explain_pixel(l, s, 4, 1);
  CHECK(!e.valid());
  CHECK(e.violation == "tasks[0] (stage 0, 2 -> 1): rank 2 sends contribution 1 of 2, rank 1 holds contribution 0: "
                       "src_in_front, but the sent pixels lie behind the receiver's");
  try {
    dsh::validate(l, s);
    FAIL("validate accepted it");
  } catch (const dsh::schedule_error& err) {
    REQUIRE(err.has_pixel());
    CHECK(err.pixel_x() == 4);
    CHECK(err.pixel_y() == 0);
    CHECK(std::string(err.what()).find("src_in_front, but the sent pixels lie behind the receiver's") != std::string::npos);
  }
  // Both sending and receiving in one stage; owned twice.
  CHECK(dsh::explain_pixel(l, schedule_of(l, {{0, 0, 2, 1, px, false}, {0, 0, 1, 0, px, false}}, {{px, 0}}), 4, 0).violation ==
        "tasks[0] (stage 0, 2 -> 1): rank 1 both sends and receives this pixel in stage 0");
  CHECK(dsh::explain_pixel(l, schedule_of(l, {{0, 0, 2, 1, px, false}}, {{px, 1}, {{5, 0, 6, 1}, 2}}), 5, 0).violation ==
        "owned by both rank 1 and rank 2");
}

TEST_CASE("every pixel of a real DSH schedule: the owner holds all, and the arrival stages follow the steps", "[explain]") {
  const dsh::block_grid g = dsh::uniform_grid({{0, 0, 0}, {1, 1, 1}}, 2, 2, 2);
  const dsh::layout l = dsh::block_layout(g, dsh::orbit_camera({0, 0, 0}, {1, 1, 1}, 24, 20, dsh::orbit{25, 15}));
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(24, 20, 2, 2));
  const std::vector<int> ftb = dsh::front_to_back(l);
  for (int y = 0; y < l.height; ++y)
    for (int x = 0; x < l.width; ++x) {
      const dsh::pixel_explanation e = dsh::explain_pixel(l, s, x, y);
      INFO(dsh::to_text(e));
      REQUIRE(e.valid());
      std::vector<int> expected;
      for (int q : ftb)
        if (l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1})) expected.push_back(q);
      std::vector<int> got;
      for (const dsh::pixel_contributor& c : e.contributors) {
        got.push_back(c.rank);
        CHECK(c.reaches_owner_stage >= -1);
        CHECK((c.reaches_owner_stage == -1) == (c.rank == e.owner));
      }
      CHECK(got == expected);
    }
}

TEST_CASE("an unordered schedule: sets, any pairing, and validate()'s unordered words", "[explain][unordered]") {
  const dsh::layout l{.width = 2, .height = 1, .order = {0, 1, 2}, .rects = {{0, 0, 2, 1}, {0, 0, 2, 1}, {0, 0, 2, 1}}};
  const dsh::rect all{0, 0, 2, 1};
  // 0 -> 2 (not neighbours), then 2 -> 1.
  dsh::schedule s = schedule_of(l, {{0, 0, 0, 2, all, true}, {0, 1, 2, 1, all, false}}, {{all, 1}});
  s.ordered = false;
  const dsh::pixel_explanation e = dsh::explain_pixel(l, s, 1, 0);
  INFO(dsh::to_text(e));
  CHECK(e.valid());
  CHECK_FALSE(e.ordered);
  REQUIRE(e.steps.size() == 2);
  CHECK(e.steps[0].sent_set == std::vector<int>{0});
  CHECK(e.steps[0].held_set == std::vector<int>{0, 2});
  CHECK(e.steps[1].sent_set == std::vector<int>{0, 2});
  CHECK(e.steps[1].held_set == std::vector<int>{0, 1, 2});
  CHECK(e.owner_set == std::vector<int>{0, 1, 2});
  CHECK(e.contributors[0].reaches_owner_stage == 1);
  CHECK(e.contributors[1].reaches_owner_stage == -1);
  CHECK(e.contributors[2].reaches_owner_stage == 1);
  CHECK(dsh::to_text(e).find("sends contributions {0, 2}; rank 1 now holds contributions {0, 1, 2}") != std::string::npos);
  const nlohmann::json j = dsh::to_json(e);
  CHECK(j["ordered"] == false);
  CHECK(j["owner_set"] == nlohmann::json::array({0, 1, 2}));
  // The same schedule as an ordered one breaks the adjacency rule.
  s.ordered = true;
  CHECK_FALSE(dsh::explain_pixel(l, s, 1, 0).valid());
  // A broken unordered one: rank 0's contribution twice; explain names the
  // pixel validate() names, in its words.
  s.ordered = false;
  s.tasks.push_back({0, 2, 0, 1, all, true});
  try {
    dsh::validate(l, s);
    FAIL("expected a schedule_error");
  } catch (const dsh::schedule_error& err) {
    REQUIRE(err.has_pixel());
    const dsh::pixel_explanation b = dsh::explain_pixel(l, s, err.pixel_x(), err.pixel_y());
    INFO(dsh::to_text(b));
    CHECK_FALSE(b.valid());
    CHECK(b.violation.find("rank 0 sends contribution 0 of 3, rank 1 holds contributions {0, 1, 2}: a contribution would be used twice") !=
          std::string::npos);
    CHECK(std::string(err.what()).find("rank 0 sends contribution 0 of 3, rank 1 holds contributions {0, 1, 2}") !=
          std::string::npos);
  }
}

TEST_CASE("a schedule's ordered flag survives JSON", "[explain][unordered][json]") {
  const dsh::layout l{.width = 2, .height = 1, .order = {0, 1}, .rects = {{0, 0, 2, 1}, {0, 0, 2, 1}}};
  dsh::schedule s = schedule_of(l, {{0, 0, 0, 1, {0, 0, 2, 1}, true}}, {{{0, 0, 2, 1}, 1}});
  CHECK_FALSE(dsh::to_json(s).contains("ordered"));
  CHECK(dsh::schedule_from_json(dsh::to_json(s)).ordered);
  s.ordered = false;
  CHECK(dsh::to_json(s)["ordered"] == false);
  CHECK(dsh::schedule_from_json(dsh::to_json(s)) == s);
  nlohmann::json bad = dsh::to_json(s);
  bad["ordered"] = "no";
  CHECK_THROWS_WITH(dsh::schedule_from_json(bad), Catch::Contains("ordered = \"no\": expected true or false"));
}
