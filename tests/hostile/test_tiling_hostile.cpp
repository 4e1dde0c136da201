// dsh::tiling on hostile tile counts: columns x rows past int (65536 x 65536
// wrapped to 0 and crashed participants()), and past what per-tile lists can
// hold (20000 x 20000 tiles took 3.1 GB). One dsh::error names "tiles".
#include <catch2/catch.hpp>

#include <string>

#include "dsh/dsh.hpp"
#include "expect_error.hpp"

namespace {

using dsh_hostile::error_from;

}  // namespace

TEST_CASE("tile counts past int are one error naming tiles", "[hostile][tiling]") {
  struct tc {
    int w, h, tx, ty;
    const char* count;
  };
  for (const tc& c : {tc{70000, 70000, 65536, 65536, "4294967296"}, tc{50000, 50000, 46341, 46341, "2147488281"},
                      tc{50000, 50000, 20000, 20000, "400000000"}, tc{2000000, 1, 1048577, 1, "1048577"}}) {
    const std::string value = std::to_string(c.tx) + "x" + std::to_string(c.ty);
    INFO(value);
    const dsh::error e = error_from([&] { (void)dsh::tiling(c.w, c.h, c.tx, c.ty); });
    CHECK(e.field() == "tiles");
    CHECK(e.value() == value);
    CHECK_THAT(e.problem(), Catch::StartsWith(std::string(c.count) + " tiles; at most 1048576 (2^20)"));
    // The planners take the same path (they used to crash in participants()).
    const dsh::layout l{.width = c.w, .height = c.h, .order = {0}, .rects = {{0, 0, 10, 1}}};
    for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::direct})
      CHECK(error_from([&] { (void)dsh::make_plan(m, l, {c.tx, c.ty, {}}); }).field() == "tiles");
  }
  const dsh::tiling most(1024, 1024, 1024, 1024);
  CHECK(most.count() == 1048576);
  CHECK(most.tile(most.count() - 1) == dsh::rect{1023, 1023, 1024, 1024});
}

TEST_CASE("full-screen ranks on a huge tile grid are one error, not gigabytes of rank-tile pairs", "[hostile][tiling]") {
  dsh::layout l{.width = 1024, .height = 1024};
  for (int q = 0; q < 1000; ++q) {
    l.order.push_back(q);
    l.rects.push_back(l.screen());
  }
  for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::direct}) {
    const dsh::error e = error_from([&] { (void)dsh::make_plan(m, l, {.tile_columns = 1024, .tile_rows = 1024}); });
    CHECK(e.field() == "tiles");
    CHECK(e.value() == "1024x1024");
    CHECK_THAT(e.problem(), Catch::Contains("1048576000 rank-tile pairs for 1000 ranks; at most 67108864"));
  }
  // Just under the limit still plans (and validates): 64 ranks x 1024 tiles.
  l.order.resize(64);
  l.rects.resize(64);
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 32, .tile_rows = 32});
  CHECK(s.owners.size() == 1024);
  CHECK_NOTHROW(dsh::validate(l, s));
}
