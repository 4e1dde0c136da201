// Planners (dsh/plan/*.hpp): hand-worked schedules and their documented rules.
#include <catch2/catch.hpp>

#include <cmath>

#include "dsh/plan.hpp"
#include "dsh/stats.hpp"
#include "dsh/validate.hpp"

using dsh::rect;
using dsh::task;

namespace {
// Five ranks in a row on one tile; areas 4, 9, 1, 9, 2 front to back.
dsh::layout row_of_five() {
  return dsh::layout{.width = 100, .height = 10, .order = {0, 1, 2, 3, 4},
                     .rects = {{0, 0, 4, 1}, {4, 0, 13, 1}, {13, 0, 14, 1}, {14, 0, 23, 1}, {23, 0, 25, 1}}};
}
}  // namespace

TEST_CASE("DSH receiver-first follows the rules and tie-breaks", "[plan][dsh]") {
  const dsh::layout l = row_of_five();
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(100, 10, 1, 1), dsh::plan::dsh_scheme::receiver_first);
  // Stage 0: the largest are ranks 1 and 3 (area 9): the tie goes to the front one, 1; its
  // neighbours 0 (area 4) and 2 (area 1): the smaller, 2, sends. Then 3 takes 4; 0 has no free neighbour.
  // Stage 1: areas 4, 10, 11: 3 receives 1. Stage 2: 3 receives 0.
  const std::vector<task> want{{0, 0, 2, 1, {13, 0, 14, 1}, false},
                               {0, 0, 4, 3, {23, 0, 25, 1}, false},
                               {0, 1, 1, 3, {4, 0, 14, 1}, true},
                               {0, 2, 0, 3, {0, 0, 4, 1}, true}};
  CHECK(s.tasks == want);
  REQUIRE(s.owners.size() == 1);
  CHECK(s.owners[0] == dsh::owner_region{{0, 0, 100, 10}, 3});
  CHECK_NOTHROW(dsh::validate(l, s));
}

TEST_CASE("DSH sender-first follows the rules and tie-breaks", "[plan][dsh]") {
  const dsh::layout l = row_of_five();
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(100, 10, 1, 1), dsh::plan::dsh_scheme::sender_first);
  // Stage 0: the smallest, 2, sends to the larger neighbour; 1 and 3 tie at 9 -> the front one, 1.
  // Then 4 (area 2) sends to 3. Stage 1: 0 (4) sends to 1. Stage 2: 3 (11) sends to 1 (14).
  const std::vector<task> want{{0, 0, 2, 1, {13, 0, 14, 1}, false},
                               {0, 0, 4, 3, {23, 0, 25, 1}, false},
                               {0, 1, 0, 1, {0, 0, 4, 1}, true},
                               {0, 2, 3, 1, {14, 0, 25, 1}, false}};
  CHECK(s.tasks == want);
  REQUIRE(s.owners.size() == 1);
  CHECK(s.owners[0].owner == 1);
  CHECK_NOTHROW(dsh::validate(l, s));
}

TEST_CASE("DSH: empty tiles have no owner, one participant needs no task", "[plan][dsh]") {
  const dsh::layout l{.width = 8, .height = 4, .order = {1, 0}, .rects = {{0, 0, 2, 2}, {1, 1, 3, 4}}};
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(8, 4, 4, 2), dsh::plan::dsh_scheme::receiver_first);
  // Tiles are 2x2. Tile 0 [0,0,2,2]: ranks 1 (front, [1,1,2,2]) and 0 ([0,0,2,2]); tile 1: rank 1 only
  // ([2,1,3,2]); tile 4 [0,2,2,4]: rank 1 ([1,2,2,4]); tile 5: rank 1 ([2,2,3,4]).
  REQUIRE(s.tasks.size() == 1);
  CHECK(s.tasks[0] == task{0, 0, 1, 0, {1, 1, 2, 2}, true});
  const std::vector<dsh::owner_region> owners{{{0, 0, 2, 2}, 0}, {{2, 0, 4, 2}, 1}, {{0, 2, 2, 4}, 1}, {{2, 2, 4, 4}, 1}};
  CHECK(s.owners == owners);
  CHECK_NOTHROW(dsh::validate(l, s));
}

TEST_CASE("the DSH stage bound f(m)", "[plan][dsh]") {
  CHECK(dsh::plan::dsh_stage_bound(1) == 0);
  CHECK(dsh::plan::dsh_stage_bound(2) == 1);
  CHECK(dsh::plan::dsh_stage_bound(3) == 2);  // 3 -> 2 -> 1
  CHECK(dsh::plan::dsh_stage_bound(4) == 3);  // 4 -> 3 -> 2 -> 1 (ceil(3/3) = 1 pair per stage)
  CHECK(dsh::plan::dsh_stage_bound(5) == 3);  // 5 -> 3 -> 2 -> 1
  CHECK(dsh::plan::dsh_stage_bound(7) == 4);  // 7 -> 5 -> 3 -> 2 -> 1
  for (int m = 1; m < 5000; ++m)
    REQUIRE(dsh::plan::dsh_stage_bound(m) <= int(std::ceil(std::log(double(m)) / std::log(1.5)) + 1e-9));
}

TEST_CASE("binary swap: power of two, folding, and bounding rects", "[plan][bswap]") {
  for (int n = 1; n <= 9; ++n) {
    dsh::layout l{.width = 16, .height = 8};
    for (int q = 0; q < n; ++q) {
      l.order.push_back(n % 2 ? n - 1 - q : q);
      l.rects.push_back({q % 8, 0, q % 8 + 8, 8});
    }
    const dsh::schedule s = dsh::plan::binary_swap(l);
    INFO("n = " << n);
    CHECK_NOTHROW(dsh::validate(l, s));
    const int P = 1 << int(std::floor(std::log2(n)));
    CHECK(int(s.owners.size()) <= P);
    CHECK(s.stage_count() <= int(std::ceil(std::log2(n))) + (P < n ? 1 : 0));
  }
  // Two ranks, whole screen each: one exchange of halves.
  const dsh::layout two{.width = 8, .height = 4, .order = {0, 1}, .rects = {{0, 0, 8, 4}, {0, 0, 8, 4}}};
  const dsh::schedule s = dsh::plan::binary_swap(two);
  const std::vector<task> want{{0, 0, 0, 1, {4, 0, 8, 4}, true}, {0, 0, 1, 0, {0, 0, 4, 4}, false}};
  CHECK(s.tasks == want);
  // A rank with nothing in the half it gives away sends nothing.
  const dsh::layout sparse{.width = 8, .height = 4, .order = {0, 1}, .rects = {{0, 0, 3, 4}, {0, 0, 8, 4}}};
  CHECK(dsh::plan::binary_swap(sparse).tasks.size() == 1);
}

TEST_CASE("radix-k factors and errors", "[plan][radixk]") {
  CHECK(dsh::plan::default_radix_factors(64) == std::vector<int>{8, 8});
  CHECK(dsh::plan::default_radix_factors(256) == std::vector<int>{8, 8, 4});
  CHECK(dsh::plan::default_radix_factors(12) == std::vector<int>{6, 2});
  CHECK(dsh::plan::default_radix_factors(7) == std::vector<int>{7});
  CHECK(dsh::plan::default_radix_factors(22) == std::vector<int>{11, 2});
  CHECK(dsh::plan::default_radix_factors(1).empty());
  dsh::layout l{.width = 12, .height = 12};
  for (int q = 0; q < 12; ++q) {
    l.order.push_back(11 - q);
    l.rects.push_back({q, 0, 12, 12 - q});
  }
  for (const std::vector<int>& k : {std::vector<int>{12}, {2, 6}, {3, 2, 2}, {2, 2, 3}, {}}) {
    const dsh::schedule s = dsh::plan::radix_k(l, k);
    CHECK_NOTHROW(dsh::validate(l, s));
    const std::vector<int> used = k.empty() ? dsh::plan::default_radix_factors(12) : k;
    CHECK(s.stage_count() == int(used.size()));
    std::string text = "k=";
    for (std::size_t i = 0; i < used.size(); ++i) text += (i ? "," : "") + std::to_string(used[i]);
    CHECK(s.parameters == text);
  }
  CHECK_THROWS_WITH(dsh::plan::radix_k(l, {5, 2}), Catch::Contains("k = 5,2") && Catch::Contains("must equal the number of ranks 12"));
  CHECK_THROWS_WITH(dsh::plan::radix_k(l, {1, 12}), Catch::Contains("at least 2"));
}

TEST_CASE("direct send and binary tree", "[plan]") {
  const dsh::layout l{.width = 10, .height = 10, .order = {2, 0, 1}, .rects = {{0, 0, 10, 10}, {0, 0, 5, 5}, {5, 5, 10, 10}}};
  const dsh::schedule d = dsh::plan::direct_send(l, dsh::tiling(10, 10, 2, 2));
  CHECK(d.owners.size() == 4);
  for (int t = 0; t < 4; ++t) CHECK(d.owners[std::size_t(t)].owner == t % 3);
  CHECK(d.stage_count() == 1);
  CHECK_NOTHROW(dsh::validate(l, d));
  const dsh::schedule t = dsh::plan::binary_tree(l);
  // Front to back: 1, 2, 0. Stage 0: 2 -> 1 (behind). Stage 1: 0 -> 1 (behind).
  const std::vector<task> want{{0, 0, 2, 1, {5, 5, 10, 10}, false}, {0, 1, 0, 1, {0, 0, 10, 10}, false}};
  CHECK(t.tasks == want);
  CHECK(t.owners == std::vector<dsh::owner_region>{{{0, 0, 10, 10}, 1}});
  CHECK_NOTHROW(dsh::validate(l, t));
}

TEST_CASE("make_plan dispatches every method and names bad ones", "[plan]") {
  const dsh::layout l = row_of_five();
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 4, .tile_rows = 2, .k = {5}});
    CHECK(s.method == m.name);
    CHECK(dsh::find_strategy(m.name) == m);
    CHECK(s.tile_columns * s.tile_rows == (m.tiled ? 8 : 1));
    CHECK_NOTHROW(dsh::validate(l, s));
  }
  CHECK_THROWS_WITH(dsh::find_strategy("swap"), Catch::Contains("method = swap") && Catch::Contains("unknown method") &&
                                                     Catch::Contains("dsh-rf, dsh-sf, bswap, radixk, direct, tree"));
}
