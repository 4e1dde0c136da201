// The in-process engine (dsh/serial/execute.hpp) and the serial reference.
#include <catch2/catch.hpp>

#include "dsh/plan.hpp"
#include "dsh/serial/execute.hpp"
#include "dsh/serial/front_to_back.hpp"

namespace {
dsh::image<dsh::rgba32f> filled(dsh::rect r, dsh::rgba32f p) {
  dsh::image<dsh::rgba32f> img(r);
  for (auto& x : img.pixels()) x = p;
  return img;
}
}  // namespace

TEST_CASE("two ranks: the engine composites front over back where they overlap", "[execute]") {
  // Rank 0 is behind (order 1), rank 1 in front (order 0).
  const dsh::layout l{.width = 6, .height = 2, .order = {1, 0}, .rects = {{0, 0, 4, 2}, {2, 0, 6, 2}}};
  const dsh::rgba32f back{0, 0, 0.5f, 0.5f}, front{0.25f, 0, 0, 0.5f};
  const std::vector<dsh::image<dsh::rgba32f>> partials{filled(l.rects[0], back), filled(l.rects[1], front)};
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 3, .tile_rows = 1});
    const auto out = dsh::serial::composite(l, s, partials);
    INFO(m.name);
    REQUIRE(out.bounds() == dsh::rect{0, 0, 6, 2});
    for (int y = 0; y < 2; ++y) {
      CHECK(out.at(0, y) == back);
      CHECK(out.at(1, y) == back);
      CHECK(out.at(2, y) == dsh::over(front, back));
      CHECK(out.at(3, y) == dsh::over(front, back));
      CHECK(out.at(4, y) == front);
      CHECK(out.at(5, y) == front);
    }
    CHECK(out == dsh::serial::composite_front_to_back(l, partials));
  }
}

TEST_CASE("the wire format quantizes what is sent, compositing stays in float", "[execute]") {
  const dsh::layout l{.width = 1, .height = 1, .order = {0, 1}, .rects = {{0, 0, 1, 1}, {0, 0, 1, 1}}};
  const dsh::rgba32f f{0.1f, 0.2f, 0.3f, 0.4f}, b{0.3f, 0.2f, 0.1f, 0.7f};
  const std::vector<dsh::image<dsh::rgba32f>> partials{filled(l.rects[0], f), filled(l.rects[1], b)};
  const dsh::schedule s = dsh::plan::binary_tree(l);  // rank 1 sends to rank 0
  const auto out8 = dsh::serial::composite<dsh::rgba32f, dsh::rgba8>(l, s, partials);
  CHECK(out8.at(0, 0) == dsh::over(f, dsh::decode(dsh::encode<dsh::rgba8>(b))));
  const auto out16 = dsh::serial::composite<dsh::rgba32f, dsh::rgba16f>(l, s, partials);
  CHECK(out16.at(0, 0) == dsh::over(f, dsh::decode(dsh::encode<dsh::rgba16f>(b))));
  const auto out32 = dsh::serial::composite(l, s, partials);
  CHECK(out32.at(0, 0) == dsh::over(f, b));
  // Accumulating in 16-bit rounds the stored result as well.
  const auto acc16 = dsh::serial::composite<dsh::rgba16f>(l, s, partials);
  CHECK(acc16.at(0, 0) == dsh::over(dsh::encode<dsh::rgba16f>(f), dsh::encode<dsh::rgba16f>(b)));
}

TEST_CASE("views with a stride, offsets and only the rect's pixels are used", "[execute]") {
  // Rank 0's frame buffer is the whole 8x4 screen but its rect is [1,1,3,3];
  // a stray pixel outside the rect is ignored (validate_partial would reject it).
  const dsh::layout l{.width = 8, .height = 4, .order = {0, 1}, .rects = {{1, 1, 3, 3}, {2, 0, 8, 4}}};
  dsh::image<dsh::rgba32f> frame = filled({0, 0, 8, 4}, {});
  for (int y = 1; y < 3; ++y)
    for (int x = 1; x < 3; ++x) frame.at(x, y) = {0.5f, 0, 0, 0.5f};
  frame.at(7, 3) = {1, 1, 1, 1};
  const auto back = filled(l.rects[1], {0, 0.25f, 0, 0.25f});
  const std::vector<dsh::image_view<const dsh::rgba32f>> views{frame.const_view(), back.const_view()};
  const dsh::schedule s = dsh::plan::dsh(l, dsh::tiling(8, 4, 2, 2));
  const auto out = dsh::serial::composite(l, s, std::span<const dsh::image_view<const dsh::rgba32f>>(views));
  CHECK(out.at(7, 3) == dsh::rgba32f{0, 0.25f, 0, 0.25f});
  CHECK(out.at(2, 2) == dsh::over(dsh::rgba32f{0.5f, 0, 0, 0.5f}, dsh::rgba32f{0, 0.25f, 0, 0.25f}));
  CHECK(out.at(1, 1) == dsh::rgba32f{0.5f, 0, 0, 0.5f});
  CHECK(out.at(0, 0) == dsh::rgba32f{});
}

TEST_CASE("engine input errors name the rank", "[execute]") {
  const dsh::layout l{.width = 4, .height = 4, .order = {0, 1}, .rects = {{0, 0, 4, 4}, {0, 0, 2, 2}}};
  const dsh::schedule s = dsh::plan::binary_swap(l);
  const std::vector<dsh::image<dsh::rgba32f>> too_small{filled({0, 0, 4, 4}, {}), filled({0, 0, 1, 2}, {})};
  CHECK_THROWS_WITH(dsh::serial::composite(l, s, too_small),
                    Catch::Contains("rank 1") && Catch::Contains("partials[1].bounds") && Catch::Contains("does not cover"));
  const std::vector<dsh::image<dsh::rgba32f>> one{filled({0, 0, 4, 4}, {})};
  CHECK_THROWS_WITH(dsh::serial::composite(l, s, one), Catch::Contains("one partial image per rank"));
}
