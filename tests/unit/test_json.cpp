// JSON I/O (dsh/json.hpp): round trips and errors naming fields.
#include <catch2/catch.hpp>

#include <fstream>

#include "dsh/json.hpp"
#include "dsh/scene/order.hpp"
#include "dsh/plan.hpp"

namespace {
void expect_parse_error(const std::string& text, const std::string& words) {
  try {
    (void)dsh::layout_from_json(nlohmann::json::parse(text));
    FAIL("expected an error for " << text);
  } catch (const dsh::error& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(words) != std::string::npos);
  }
}
}  // namespace

TEST_CASE("layouts round-trip through JSON", "[json]") {
  const std::string text = R"({"screen":[16,8],"ranks":[{"rect":[0,0,8,8],"order":1},{"rect":null,"order":0},{"rect":[4,2,16,6],"order":2}]})";
  const dsh::layout l = dsh::layout_from_json(nlohmann::json::parse(text));
  CHECK(l.width == 16);
  CHECK(l.order == std::vector<int>{1, 0, 2});
  CHECK(l.rects[1].empty());
  CHECK(l.rects[2] == dsh::rect{4, 2, 16, 6});
  const dsh::layout again = dsh::layout_from_json(dsh::to_json(l));
  CHECK(again.rects == l.rects);
  CHECK(again.order == l.order);
}

TEST_CASE("tight per-tile rects round-trip", "[json]") {
  const std::string text =
      R"({"screen":[16,8],"tight_tiles":[2,1],"ranks":[{"rect":[0,0,16,8],"order":0,"tile_rects":[{"tile":0,"rect":[1,1,2,2]},{"tile":1,"rect":[9,0,16,8]}]}]})";
  const dsh::layout l = dsh::layout_from_json(nlohmann::json::parse(text));
  REQUIRE(l.has_tight());
  CHECK(l.tight[0].size() == 2);
  CHECK(dsh::to_json(l) == nlohmann::json::parse(text));
}

TEST_CASE("schedules round-trip through JSON with their statistics", "[json]") {
  const dsh::layout l = dsh::block_layout(dsh::uniform_grid({{0, 0, 0}, {1, 1, 1}}, 2, 2, 1),
                                          dsh::orbit_camera({0, 0, 0}, {1, 1, 1}, 32, 32, dsh::orbit{10, 10}));
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 4, .tile_rows = 4});
    const nlohmann::json j = dsh::to_json(s);
    CHECK(j["method"] == std::string(m.name));
    CHECK(j["stats"]["stages"] == s.stage_count());
    CHECK(dsh::schedule_from_json(j) == s);
  }
}

TEST_CASE("malformed layouts name the field and value", "[json]") {
  expect_parse_error(R"({"ranks":[]})", "layout.screen: missing");
  expect_parse_error(R"({"screen":[4],"ranks":[]})", "screen = [4]: expected [a,b]");
  expect_parse_error(R"({"screen":[4,4],"ranks":{}})", "ranks = {}: expected an array");
  expect_parse_error(R"({"screen":[4,4],"ranks":[{"order":0}]})", "rank 0: ranks[0].rect: missing");
  expect_parse_error(R"({"screen":[4,4],"ranks":[{"rect":[0,0,1],"order":0}]})", "rank 0: ranks[0].rect = [0,0,1]");
  expect_parse_error(R"({"screen":[4,4],"ranks":[{"rect":[0,0,1,"a"],"order":0}]})", "ranks[0].rect[3] = \"a\": expected an integer");
  expect_parse_error(R"({"screen":[4,4],"ranks":[{"rect":null,"order":1.5}]})", "ranks[0].order = 1.5: expected an integer");
  expect_parse_error(R"({"screen":[4,4],"ranks":[{"rect":null,"order":0},{"rect":[0,0,9,1],"order":1}]})",
                     "rank 1: ranks[1].rect = [0,0,9,1]: outside the 4x4 screen");
  CHECK_THROWS_WITH(dsh::parse_json_text("{\"screen\": [4,", "x.json"), Catch::Contains("x.json: malformed JSON"));
  CHECK_THROWS_WITH(dsh::read_layout("/nonexistent/layout.json"), Catch::Contains("cannot open"));
}
