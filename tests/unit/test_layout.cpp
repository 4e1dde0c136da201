// Layouts (dsh/layout.hpp): validation errors and per-tile participants.
#include <catch2/catch.hpp>

#include "dsh/layout.hpp"

namespace {
dsh::layout small() {
  return dsh::layout{.width = 20, .height = 10, .order = {1, 0, 2}, .rects = {{0, 0, 10, 10}, {5, 2, 20, 8}, {}}};
}

void expect_error(const dsh::layout& l, int rank, const std::string& field, const std::string& value,
                  const std::string& words) {
  try {
    dsh::validate(l);
    FAIL("expected dsh::error");
  } catch (const dsh::error& e) {
    INFO(e.what());
    CHECK(e.rank() == rank);
    CHECK(e.field() == field);
    CHECK(e.value() == value);
    CHECK(std::string(e.what()).find(words) != std::string::npos);
  }
}
}  // namespace

TEST_CASE("a valid layout passes and front_to_back inverts the order", "[layout]") {
  const dsh::layout l = small();
  CHECK_NOTHROW(dsh::validate(l));
  CHECK(dsh::front_to_back(l) == std::vector<int>{1, 0, 2});
}

TEST_CASE("invalid layouts name the rank, field and value", "[layout]") {
  auto l = small();
  l.order = {1, 1, 2};
  expect_error(l, 1, "ranks[1].order", "1", "same visibility position as rank 0");
  l = small();
  l.order = {0, 3, 1};
  expect_error(l, 1, "ranks[1].order", "3", "outside 0..2");
  l = small();
  l.rects[2] = {4, 4, 2, 6};
  expect_error(l, 2, "ranks[2].rect", "[4,4,2,6]", "inverted");
  l = small();
  l.rects[0] = {15, 0, 21, 5};
  expect_error(l, 0, "ranks[0].rect", "[15,0,21,5]", "outside the 20x10 screen");
  l = small();
  l.rects[0] = {-1, 0, 5, 5};
  expect_error(l, 0, "ranks[0].rect", "[-1,0,5,5]", "outside");
  l = small();
  l.width = 0;
  expect_error(l, -1, "screen", "[0,10]", "at least 1x1");
  l = small();
  l.rects.clear();
  l.order.clear();
  expect_error(l, -1, "ranks", "[]", "at least one rank");
  l = small();
  l.tight_columns = 2;
  l.tight_rows = 1;
  l.tight = {{{0, {0, 0, 10, 10}}}, {{1, {10, 2, 11, 3}}, {0, {5, 2, 6, 3}}}, {}};
  expect_error(l, 1, "ranks[1].tile_rects[1].tile", "0", "ascending");
  l.tight[1] = {{0, {5, 2, 11, 3}}};
  expect_error(l, 1, "ranks[1].tile_rects[0].rect", "[5,2,11,3]", "inside the rank's rect within tile 0");
}

TEST_CASE("participants list each tile's ranks in visibility order", "[layout]") {
  const dsh::layout l = small();
  const dsh::tiling t(20, 10, 2, 1);
  const dsh::tile_participants p = dsh::participants(l, t);
  REQUIRE(p.count(0) == 2);
  CHECK(p.ranks[0] == 1);  // rank 1 is in front
  CHECK(p.bounds[0] == dsh::rect{5, 2, 10, 8});
  CHECK(p.ranks[1] == 0);
  CHECK(p.bounds[1] == dsh::rect{0, 0, 10, 10});
  REQUIRE(p.count(1) == 1);
  CHECK(p.ranks[2] == 1);
  CHECK(p.bounds[2] == dsh::rect{10, 2, 20, 8});
  CHECK_THROWS_WITH(dsh::participants(l, dsh::tiling(21, 10, 1, 1)), Catch::Contains("tiling screen differs"));
}

TEST_CASE("tight per-tile rects replace rect ∩ tile", "[layout]") {
  dsh::layout l = small();
  l.tight_columns = 2;
  l.tight_rows = 1;
  l.tight = {{{0, {1, 1, 3, 3}}}, {{1, {12, 4, 13, 5}}}, {}};
  REQUIRE_NOTHROW(dsh::validate(l));
  const dsh::tile_participants p = dsh::participants(l, dsh::tiling(20, 10, 2, 1));
  REQUIRE(p.count(0) == 1);
  CHECK(p.ranks[0] == 0);
  CHECK(p.bounds[0] == dsh::rect{1, 1, 3, 3});
  REQUIRE(p.count(1) == 1);
  CHECK(p.bounds[1] == dsh::rect{12, 4, 13, 5});
  CHECK_THROWS_WITH(dsh::participants(l, dsh::tiling(20, 10, 4, 1)), Catch::Contains("tight rects are for 2x1 tiles"));
}
