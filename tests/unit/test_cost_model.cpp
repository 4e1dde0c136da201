// The cost model (dsh/cost_model.hpp) against schedules whose cost is
// computed by hand, term by term.
#include <catch2/catch.hpp>

#include "dsh/cost_model.hpp"
#include "dsh/plan.hpp"
#include "dsh/wire.hpp"

namespace {
// Distinct powers of ten, so a wrong term shows up as a wrong digit.
constexpr dsh::cost_model model{.latency = 1e-6, .seconds_per_byte = 1e-9, .seconds_per_pixel = 1e-8,
                                .seconds_per_piece = 1e-7};
constexpr double a = model.latency, b = model.seconds_per_byte, c = model.seconds_per_pixel, d = model.seconds_per_piece;
}  // namespace

TEST_CASE("one message-size formula: 4 + 8 per piece + pixels x bytes per pixel", "[cost]") {
  CHECK(dsh::raw_message_bytes(1, 2, 16) == 44);
  const std::vector<dsh::rect> regions{{0, 0, 2, 1}, {0, 0, 3, 3}};
  CHECK(dsh::max_message_bytes<dsh::rgba8>(regions) == std::size_t(4 + 16 + 11 * 4));
  CHECK(dsh::max_message_bytes<dsh::rgba32f>(regions) == std::size_t(dsh::raw_message_bytes(2, 11, 16)));
}

TEST_CASE("a two-rank tree: one stage, one message", "[cost]") {
  const dsh::layout l{.width = 4, .height = 1, .order = {0, 1}, .rects = {{0, 0, 4, 1}, {0, 0, 2, 1}}};
  const dsh::schedule s = dsh::make_plan(dsh::method::tree, l);
  REQUIRE(s.tasks.size() == 1);
  // Planning: one piece. Stage 0: the receiver is slowest: one message end,
  // 4 + 8 + 2 x 16 = 44 bytes, 2 pixels composited, one piece.
  const double want = d + (a + 44 * b + 2 * c + d);
  CHECK(dsh::estimate_seconds(s, l, model, 16) == Approx(want).epsilon(1e-12));
  // rgba8 on the wire: 4 + 8 + 2 x 4 = 20 bytes.
  CHECK(dsh::estimate_seconds(s, l, model, 4) == Approx(d + a + 20 * b + 2 * c + d).epsilon(1e-12));
}

TEST_CASE("per stage the slowest rank counts, stages add, metadata is paid once", "[cost]") {
  dsh::schedule s;
  s.ranks = 3;
  s.width = 4;
  s.height = 1;
  s.tasks = {{0, 0, 1, 0, {0, 0, 2, 1}, false}, {0, 0, 2, 0, {2, 0, 4, 1}, false}, {0, 1, 0, 2, {0, 0, 4, 1}, true}};
  const dsh::layout l{.width = 4, .height = 1, .order = {0, 1, 2}, .rects = {{0, 0, 4, 1}, {0, 0, 2, 1}, {2, 0, 4, 1}}};
  // Stage 0: rank 0 receives two messages of 44 bytes (full duplex: max(sent 0, received 88)), 4 pixels, 2 pieces.
  const double stage0 = 2 * a + 88 * b + 4 * c + 2 * d;
  // Stage 1: rank 2 receives 4 + 8 + 4 x 16 = 76 bytes and composites 4 pixels.
  const double stage1 = a + 76 * b + 4 * c + d;
  const double planning = 3 * d, rects = 5 * 20 * b;
  CHECK(dsh::estimate_seconds(s, l, model, 16, 5) == Approx(planning + rects + stage0 + stage1).epsilon(1e-12));
}

TEST_CASE("estimate_tilings: square tilings for tiled strategies, one candidate otherwise", "[cost]") {
  const dsh::layout l{.width = 64, .height = 32, .order = {1, 0}, .rects = {{0, 0, 40, 32}, {20, 0, 64, 20}}};
  const auto tiled = dsh::estimate_tilings(dsh::method::dsh_rf, l, model, 16, 64);
  REQUIRE(tiled.size() == 6);  // 1, 2, 4, 8, 16, 32 (the screen is 32 rows high)
  for (std::size_t i = 0; i < tiled.size(); ++i) {
    CHECK(tiled[i].columns == 1 << i);
    const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {tiled[i].columns, tiled[i].rows});
    const std::size_t rects = i == 0 ? 0 : dsh::participants(l, dsh::tiling(64, 32, tiled[i].columns, tiled[i].rows)).ranks.size();
    CHECK(tiled[i].seconds == Approx(dsh::estimate_seconds(s, l, model, 16, rects)).epsilon(1e-12));
  }
  const dsh::tiles_estimate best = dsh::best_tiles(tiled);
  for (const auto& e : tiled) CHECK(best.seconds <= e.seconds);
  CHECK(dsh::estimate_tilings(dsh::method::bswap, l, model, 16).size() == 1);
  // Latency-bound: more tiles only add messages, so one tile wins.
  const dsh::cost_model latency_only{.latency = 1e-3};
  CHECK(dsh::best_tiles(dsh::estimate_tilings(dsh::method::dsh_rf, l, latency_only, 16)).columns == 1);
}
