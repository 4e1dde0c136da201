// dsh/deliver.hpp: reshaping tiled schedules so tiles end at the gather root.
#include <catch2/catch.hpp>

#include "dsh/deliver.hpp"
#include "dsh/plan.hpp"
#include "dsh/validate.hpp"

using dsh::task;

TEST_CASE("deliver_to reverses the last transfer out of the root, sending what the owner holds", "[deliver]") {
  // Five ranks in a row on one tile (as in test_planners): RF ends with 0 -> 3.
  const dsh::layout l{.width = 100, .height = 10, .order = {0, 1, 2, 3, 4},
                      .rects = {{0, 0, 4, 1}, {4, 0, 13, 1}, {13, 0, 14, 1}, {14, 0, 23, 1}, {23, 0, 25, 1}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l);
  REQUIRE(s.tasks.back() == task{0, 2, 0, 3, {0, 0, 4, 1}, true});

  const dsh::schedule to0 = dsh::deliver_to(l, s, 0);
  // Rank 3 holds its own rect, then 4's (stage 0) and 1's with 2's (stage 1): [4, 25).
  CHECK(to0.tasks.back() == task{0, 2, 3, 0, {4, 0, 25, 1}, false});
  CHECK(std::equal(s.tasks.begin(), s.tasks.end() - 1, to0.tasks.begin()));
  CHECK(to0.owners == std::vector<dsh::owner_region>{{{0, 0, 100, 10}, 0}});
  CHECK_NOTHROW(dsh::validate(l, to0));

  // The root is not in the last transfer, or already owns the tile: nothing changes.
  CHECK(dsh::deliver_to(l, s, 2) == s);
  CHECK(dsh::deliver_to(l, s, 3) == s);
}

TEST_CASE("deliver_to drops a direct-send transfer to an owner that holds nothing", "[deliver]") {
  // Direct send with one participant (rank 1) in a tile owned by rank 0.
  const dsh::layout l{.width = 8, .height = 8, .order = {0, 1}, .rects = {{}, {0, 0, 4, 4}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::direct, l);
  REQUIRE(s.owners == std::vector<dsh::owner_region>{{{0, 0, 8, 8}, 0}});  // owner of tile d: rank d mod n
  REQUIRE(s.tasks == std::vector<task>{{0, 0, 1, 0, {0, 0, 4, 4}, false}});
  const dsh::schedule to1 = dsh::deliver_to(l, s, 1);
  CHECK(to1.tasks.empty());
  CHECK(to1.owners[0].owner == 1);
  CHECK_NOTHROW(dsh::validate(l, to1));
}

TEST_CASE("deliver_to ends a tile the root has no pixels in with a transfer to the root", "[deliver]") {
  // Ranks 1 and 2 share the tile, rank 0 has nothing: RF sends 2's small rect to 1.
  const dsh::layout l{.width = 8, .height = 8, .order = {0, 1, 2}, .rects = {{}, {0, 0, 6, 6}, {0, 0, 2, 2}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l);
  REQUIRE(s.tasks == std::vector<task>{{0, 0, 2, 1, {0, 0, 2, 2}, false}});
  REQUIRE(s.owners[0].owner == 1);
  const dsh::schedule to0 = dsh::deliver_to(l, s, 0);
  CHECK(to0.tasks == std::vector<task>{{0, 0, 2, 1, {0, 0, 2, 2}, false}, {0, 1, 1, 0, {0, 0, 6, 6}, true}});
  CHECK(to0.owners[0].owner == 0);
  CHECK_NOTHROW(dsh::validate(l, to0));
  // Without added transfers (lossy wires) the tile stays with its owner for the gather.
  CHECK(dsh::deliver_to(l, s, 0, false) == s);
  // A tile with a single participant and no transfers gets one at stage 0.
  const dsh::layout one{.width = 8, .height = 8, .order = {0, 1}, .rects = {{}, {1, 1, 3, 3}}};
  const dsh::schedule s1 = dsh::make_plan(dsh::method::dsh_sf, one);
  REQUIRE(s1.tasks.empty());
  const dsh::schedule d1 = dsh::deliver_to(one, s1, 0);
  CHECK(d1.tasks == std::vector<task>{{0, 0, 1, 0, {1, 1, 3, 3}, true}});
  CHECK(d1.owners[0].owner == 0);
  CHECK_NOTHROW(dsh::validate(one, d1));
}

TEST_CASE("deliver_to puts the root in place of a direct-send owner when neither has pixels", "[deliver]") {
  // Tile owned by rank 0 (no pixels); ranks 1 and 2 send to it; the root, rank 3, has none either.
  const dsh::layout l{.width = 8, .height = 8, .order = {0, 1, 2, 3}, .rects = {{}, {0, 0, 4, 4}, {2, 2, 8, 8}, {}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::direct, l);
  REQUIRE(s.owners[0].owner == 0);
  REQUIRE(s.tasks.size() == 2);
  const dsh::schedule to3 = dsh::deliver_to(l, s, 3);
  REQUIRE(to3.tasks.size() == 2);
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    task expected = s.tasks[i];
    expected.dst = 3;
    CHECK(to3.tasks[i] == expected);
  }
  CHECK(to3.owners[0].owner == 3);
  CHECK_NOTHROW(dsh::validate(l, to3));
}

TEST_CASE("deliver_to rejects a root outside the communicator", "[deliver]") {
  const dsh::layout l{.width = 8, .height = 8, .order = {0, 1}, .rects = {{0, 0, 8, 8}, {0, 0, 8, 8}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l);
  CHECK_THROWS_WITH(dsh::deliver_to(l, s, 2), Catch::Contains("root") && Catch::Contains("outside 0..1"));
}
