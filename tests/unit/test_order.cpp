// Cameras and block-grid visibility order (dsh/scene/camera.hpp, dsh/scene/order.hpp).
#include <catch2/catch.hpp>

#include <cmath>

#include "dsh/scene/order.hpp"

TEST_CASE("orbit camera conventions", "[camera]") {
  const dsh::camera c = dsh::orbit_camera({0, 0, 0}, {2, 2, 2}, 100, 50, dsh::orbit{});
  CHECK(c.forward.y == Approx(1.0));  // azimuth 0, elevation 0 looks along +y
  CHECK(c.up.z == Approx(1.0));
  CHECK(c.right.x == Approx(1.0));
  CHECK(c.half_width == Approx(2 * c.half_height));
  // The box centre projects to the screen centre; +x is to the right, +z up.
  const auto centre = c.project({1, 1, 1});
  REQUIRE(centre);
  CHECK(centre->x == Approx(50));
  CHECK(centre->y == Approx(25));
  CHECK(c.project({1.5, 1, 1})->x > 50);
  CHECK(c.project({1, 1, 1.5})->y < 25);
  // Azimuth 90: looking along -x.
  const dsh::camera c90 = dsh::orbit_camera({0, 0, 0}, {2, 2, 2}, 64, 64, dsh::orbit{90, 0});
  CHECK(c90.forward.x == Approx(-1.0));
  // Elevation 90: looking down -z.
  const dsh::camera top = dsh::orbit_camera({0, 0, 0}, {2, 2, 2}, 64, 64, dsh::orbit{0, 90});
  CHECK(top.forward.z == Approx(-1.0));
  CHECK(glm::length(top.up) == Approx(1.0));
}

TEST_CASE("rays through pixel centres project back onto those centres", "[camera]") {
  for (auto kind : {dsh::projection::orthographic, dsh::projection::perspective}) {
    dsh::orbit o{37, -20, 1.7, kind, 40};
    const dsh::camera c = dsh::orbit_camera({-3, 0, 1}, {5, 2, 9}, 33, 21, o);
    for (int y = 0; y < 21; y += 4)
      for (int x = 0; x < 33; x += 5) {
        const dsh::ray r = c.ray_through(x + 0.5, y + 0.5);
        const auto p = c.project(r.origin + 7.0 * r.direction);
        REQUIRE(p);
        CHECK(p->x == Approx(x + 0.5).margin(1e-9));
        CHECK(p->y == Approx(y + 0.5).margin(1e-9));
      }
  }
}

TEST_CASE("orthographic visibility order of a row of blocks", "[order]") {
  const dsh::block_grid g = dsh::uniform_grid({{0, 0, 0}, {4, 1, 1}}, 4, 1, 1);
  // Looking along +y: blocks along x do not occlude each other; any order is valid, ties by index.
  CHECK(dsh::visibility_order(g, dsh::orbit_camera({0, 0, 0}, {4, 1, 1}, 64, 64, dsh::orbit{0, 0})) ==
        std::vector<int>{0, 1, 2, 3});
  // Azimuth 90 looks along -x: block 3 (largest x) is in front.
  CHECK(dsh::visibility_order(g, dsh::orbit_camera({0, 0, 0}, {4, 1, 1}, 64, 64, dsh::orbit{90, 0})) ==
        std::vector<int>{3, 2, 1, 0});
  CHECK(dsh::visibility_order(g, dsh::orbit_camera({0, 0, 0}, {4, 1, 1}, 64, 64, dsh::orbit{-90, 0})) ==
        std::vector<int>{0, 1, 2, 3});
}

TEST_CASE("block layouts: rects cover the projected blocks and bad grids are errors", "[order]") {
  const dsh::block_grid g = dsh::uniform_grid({{0, 0, 0}, {2, 2, 2}}, 2, 2, 2);
  const dsh::camera c = dsh::orbit_camera({0, 0, 0}, {2, 2, 2}, 64, 64, dsh::orbit{30, 20});
  const dsh::layout l = dsh::block_layout(g, c);
  REQUIRE_NOTHROW(dsh::validate(l));
  for (int b = 0; b < 8; ++b) {
    const dsh::box bb = g.block_box(b);
    const auto centre = c.project(0.5 * (bb.lo + bb.hi));
    REQUIRE(l.rects[std::size_t(b)].contains(int(centre->x), int(centre->y)));
  }
  CHECK_THROWS_WITH(dsh::uniform_grid({{0, 0, 0}, {1, 1, 1}}, 0, 1, 1), Catch::Contains("at least one block"));
  CHECK_THROWS_WITH(dsh::voxel_grid({10, 10, 10}, {1, 1, 1}, {11, 1, 1}), Catch::Contains("between 1 and the voxel count"));
  const dsh::block_grid v = dsh::voxel_grid({10, 7, 5}, {1.0, 2.0, 0.5}, {3, 2, 1});
  CHECK(v.edges(0) == std::vector<double>{0, 3, 6, 10});
  CHECK(v.edges(1) == std::vector<double>{0, 6, 14});
  CHECK(v.edges(2) == std::vector<double>{0, 2.5});
}
