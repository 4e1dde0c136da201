// Screen tiling (dsh/tiling.hpp).
#include <catch2/catch.hpp>

#include "dsh/tiling.hpp"

TEST_CASE("tile edges follow floor(i * W / tx) and tiles are row-major", "[tiling]") {
  const dsh::tiling t(10, 7, 3, 2);
  CHECK(t.count() == 6);
  CHECK(t.column_edge(0) == 0);
  CHECK(t.column_edge(1) == 3);   // floor(10/3)
  CHECK(t.column_edge(2) == 6);   // floor(20/3)
  CHECK(t.column_edge(3) == 10);
  CHECK(t.row_edge(1) == 3);      // floor(7/2)
  CHECK(t.tile(0) == dsh::rect{0, 0, 3, 3});
  CHECK(t.tile(2) == dsh::rect{6, 0, 10, 3});
  CHECK(t.tile(3) == dsh::rect{0, 3, 3, 7});
  CHECK(t.tile(5) == dsh::rect{6, 3, 10, 7});
  CHECK(t.index(2, 1) == 5);
}

TEST_CASE("tiles partition the screen and column_of inverts the edges", "[tiling]") {
  for (int w = 1; w <= 40; w += 3)
    for (int h = 1; h <= 33; h += 4)
      for (int tx = 1; tx <= std::min(w, 12); ++tx)
        for (int ty = 1; ty <= std::min(h, 9); ty += 2) {
          const dsh::tiling t(w, h, tx, ty);
          std::int64_t area = 0;
          for (int d = 0; d < t.count(); ++d) {
            REQUIRE_FALSE(t.tile(d).empty());
            area += t.tile(d).area();
          }
          REQUIRE(area == std::int64_t(w) * h);
          for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) REQUIRE(t.tile(t.tile_of(x, y)).contains(x, y));
          const dsh::rect probe{w / 4, h / 3, w - w / 5, h};
          const dsh::tile_range r = t.overlapping(probe);
          for (int d = 0; d < t.count(); ++d) {
            const bool in_range = (d % tx) >= r.i0 && (d % tx) < r.i1 && (d / tx) >= r.j0 && (d / tx) < r.j1;
            REQUIRE(in_range == dsh::overlaps(t.tile(d), probe));
          }
        }
}

TEST_CASE("bad tilings are errors naming the value", "[tiling]") {
  CHECK_THROWS_WITH(dsh::tiling(10, 10, 0, 4), Catch::Contains("tiles = 0x4") && Catch::Contains("at least one tile"));
  CHECK_THROWS_WITH(dsh::tiling(10, 10, 11, 1), Catch::Contains("tiles = 11x1") && Catch::Contains("more tiles than pixels"));
  CHECK_THROWS_WITH(dsh::tiling(0, 10, 1, 1), Catch::Contains("screen"));
  CHECK_NOTHROW(dsh::tiling(10, 10, 10, 10));
}
