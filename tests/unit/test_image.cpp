// Images, views and active bounds (dsh/image.hpp, dsh/bounds.hpp).
#include <catch2/catch.hpp>

#include <cstdint>
#include <iterator>
#include <limits>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include "dsh/bounds.hpp"
#include "dsh/image.hpp"

TEST_CASE("views address pixels in screen coordinates through a stride", "[image]") {
  // A 10x6 frame buffer placed at (100, 50); the view is its middle part.
  std::vector<dsh::rgba32f> frame(60);
  for (int i = 0; i < 60; ++i) frame[std::size_t(i)].r = float(i);
  const dsh::image_view<dsh::rgba32f> whole(frame.data(), dsh::rect{100, 50, 110, 56}, 10);
  CHECK(whole.at(100, 50).r == 0);
  CHECK(whole.at(103, 52).r == 23);
  const auto part = whole.subview({102, 51, 106, 55});
  CHECK(part.stride() == 10);
  CHECK(part.at(102, 51).r == 12);
  CHECK(part.row(54).size() == 4);
  CHECK(part.row(54)[0].r == 42);
  const dsh::image_view<const dsh::rgba32f> read_only = part;
  CHECK(read_only.at(105, 54).r == 45);
  CHECK_THROWS_WITH(whole.subview({99, 50, 101, 51}), Catch::Contains("outside the view bounds"));
  CHECK_THROWS_WITH(dsh::image_view<dsh::rgba32f>(frame.data(), dsh::rect{0, 0, 10, 6}, 9),
                    Catch::Contains("stride"));
}

TEST_CASE("a negative stride reads a bottom-up (OpenGL) buffer without a copy", "[image]") {
  // A 7x5 screen in a buffer with 9-pixel rows, bottom row first: buffer row
  // k holds screen row 4 - k; pixel value = 10 * screen y + x.
  const int width = 7, height = 5, pitch = 9;
  std::vector<dsh::rgba8> gl(std::size_t(pitch * height));
  for (int k = 0; k < height; ++k)
    for (int x = 0; x < width; ++x) gl[std::size_t(k * pitch + x)].r = std::uint8_t(10 * (height - 1 - k) + x);
  const dsh::rect r{2, 1, 6, 4};
  const dsh::image_view<dsh::rgba8> v = dsh::flipped_view(gl.data(), width, height, pitch, r);
  CHECK(v.bounds() == r);
  CHECK(v.stride() == -pitch);
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) CHECK(v.at(x, y).r == 10 * y + x);
  CHECK(v.row(3, 3, 5)[1].r == 34);
  CHECK(v.subview({3, 2, 5, 4}).at(4, 3).r == 34);
  // Copying it into an owning image (what the engines do through row()) keeps screen order.
  dsh::image<dsh::rgba8> copy(dsh::rect{0, 0, width, height});
  CHECK(dsh::copy_pixels(dsh::image_view<const dsh::rgba8>(v), copy.view()) == r);
  CHECK(copy.at(5, 1).r == 15);
  CHECK_THROWS_WITH(dsh::flipped_view(gl.data(), width, height, pitch, dsh::rect{0, 0, 8, 1}),
                    Catch::Contains("outside the 7x5 buffer"));
  CHECK_THROWS_WITH(dsh::flipped_view(gl.data(), width, height, 6, r), Catch::Contains("pitch"));
  CHECK_THROWS_WITH(dsh::image_view<dsh::rgba8>(gl.data(), r, -3), Catch::Contains("stride"));
}

TEST_CASE("owning images start transparent and copy between formats", "[image]") {
  dsh::image<dsh::rgba32f> a(dsh::rect{2, 2, 6, 5});
  CHECK(a.width() == 4);
  CHECK(a.height() == 3);
  for (auto& p : a.pixels()) CHECK(p == dsh::rgba32f{});
  a.at(3, 3) = {0.25f, 0.5f, 0, 0.5f};
  dsh::image<dsh::rgba16f> b(dsh::rect{0, 0, 4, 4});
  const dsh::rect copied = dsh::copy_pixels(a.const_view(), b.view());
  CHECK(copied == dsh::rect{2, 2, 4, 4});
  CHECK(dsh::decode(b.at(3, 3)) == dsh::rgba32f{0.25f, 0.5f, 0, 0.5f});
}

TEST_CASE("reshape keeps the allocation while it is large enough, and copies and moves keep the pixels", "[image]") {
  dsh::image<dsh::rgba32f> a(dsh::rect{0, 0, 8, 8});
  for (auto& p : a.pixels()) p = {0.5f, 0.5f, 0.5f, 0.5f};
  const dsh::rgba32f* storage = a.pixels().data();
  a.reshape({10, 10, 14, 12});  // smaller, elsewhere on the screen: same storage, no pixels rewritten
  CHECK(a.pixels().data() == storage);
  CHECK(a.pixels().size() == 8);
  CHECK(a.bounds() == dsh::rect{10, 10, 14, 12});
  CHECK(a.pixels()[0] == dsh::rgba32f{0.5f, 0.5f, 0.5f, 0.5f});
  a.reshape({0, 0, 8, 8});  // back to the size allocated: still the same storage
  CHECK(a.pixels().data() == storage);
  a.reshape({0, 0, 9, 8});  // larger: new storage, half as much again (96 pixels), so 12x8 fits it too
  const dsh::rgba32f* grown = a.pixels().data();
  a.reshape({0, 0, 12, 8});
  CHECK(a.pixels().data() == grown);
  for (int i = 0; i < 96; ++i) a.pixels()[std::size_t(i)] = {float(i), 0, 0, 1};
  a.reshape({});
  CHECK((a.empty() && a.pixels().empty()));
  a.reshape({0, 0, 12, 8});
  const dsh::image<dsh::rgba32f> copy = a;  // copies the pixels in bounds only
  CHECK(copy == a);
  CHECK(copy.pixels().data() != a.pixels().data());
  CHECK(copy.at(11, 7).r == 95);
  dsh::image<dsh::rgba32f> moved = std::move(a);
  CHECK(moved == copy);
  CHECK(moved.pixels().data() == grown);
  CHECK(a.empty());  // NOLINT(bugprone-use-after-move): a moved-from image is empty
  moved.at(0, 0).r = -1;
  CHECK_FALSE(moved == copy);
  dsh::image<dsh::rgba32f> assigned(dsh::rect{0, 0, 1, 1});
  assigned = copy;
  CHECK(assigned == copy);
  CHECK_THROWS_WITH(assigned.reshape({5, 5, 4, 6}), Catch::Contains("inverted"));
  CHECK(assigned == copy);  // a bad shape changes nothing
}

TEST_CASE("active bounds are tight, globally and per tile", "[image][bounds]") {
  std::mt19937 rng(9);
  for (int trial = 0; trial < 200; ++trial) {
    const int w = 1 + int(rng() % 40), h = 1 + int(rng() % 30);
    const dsh::rect where{int(rng() % 5), int(rng() % 5), 0, 0};
    dsh::image<dsh::rgba8> img(dsh::rect{where.x0, where.y0, where.x0 + w, where.y0 + h});
    const int count = int(rng() % 6);
    for (int k = 0; k < count; ++k)
      img.at(where.x0 + int(rng() % unsigned(w)), where.y0 + int(rng() % unsigned(h))) = {1, 1, 1, 2};
    const dsh::tiling t(50, 40, 1 + int(rng() % 7), 1 + int(rng() % 5));
    const dsh::rect global = dsh::active_bounds(img.const_view());
    const auto per_tile = dsh::active_bounds_per_tile(img.const_view(), t);
    // Brute force.
    dsh::rect want;
    std::vector<dsh::rect> want_tile(static_cast<std::size_t>(t.count()));
    for (int y = img.bounds().y0; y < img.bounds().y1; ++y)
      for (int x = img.bounds().x0; x < img.bounds().x1; ++x)
        if (img.at(x, y).a > 0) {
          want = dsh::unite(want, {x, y, x + 1, y + 1});
          auto& r = want_tile[std::size_t(t.tile_of(x, y))];
          r = dsh::unite(r, {x, y, x + 1, y + 1});
        }
    REQUIRE(global == want);
    std::vector<dsh::tile_rect> expected;
    for (int d = 0; d < t.count(); ++d)
      if (!want_tile[std::size_t(d)].empty()) expected.push_back({d, want_tile[std::size_t(d)]});
    REQUIRE(per_tile == expected);
  }
}

TEST_CASE("the SSE2 activity scans find the scalar loop's first and last active pixel", "[image]") {
  std::mt19937 rng(5);
  const float alphas[] = {0.0f, -0.0f, 1.0f, 0.5f, -0.25f, 1e-40f, -1e-40f, std::numeric_limits<float>::quiet_NaN(),
                          -std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity()};
  auto scalar_first = [](const auto* row, int n) {
    using Q = std::remove_cv_t<std::remove_reference_t<decltype(*row)>>;
    for (int i = 0; i < n; ++i)
      if (dsh::over_blend::is_active<Q>(row[i])) return i;
    return n;
  };
  auto scalar_last = [](const auto* row, int n) {
    using Q = std::remove_cv_t<std::remove_reference_t<decltype(*row)>>;
    for (int i = n - 1; i >= 0; --i)
      if (dsh::over_blend::is_active<Q>(row[i])) return i;
    return -1;
  };
  for (int trial = 0; trial < 4000; ++trial) {
    const int n = int(rng() % 41);
    const int density = int(rng() % 4);  // how often a pixel is active: never .. often
    std::vector<dsh::rgba32f> f(static_cast<std::size_t>(n));
    std::vector<dsh::rgba8> b(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const bool on = density != 0 && int(rng() % 16) < density;
      f[std::size_t(i)] = {1.0f, 2.0f, 3.0f, on ? alphas[rng() % std::size(alphas)] : (rng() % 2 ? 0.0f : -0.0f)};
      // Colour bytes without alpha must not count: only the alpha byte decides.
      b[std::size_t(i)] = {std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng()),
                           std::uint8_t(on ? rng() % 256 : 0)};
    }
    INFO("n " << n << " trial " << trial);
    CHECK(dsh::detail::first_active<dsh::over_blend>(f.data(), n) == scalar_first(f.data(), n));
    CHECK(dsh::detail::last_active<dsh::over_blend>(f.data(), n) == scalar_last(f.data(), n));
    CHECK(dsh::detail::first_active<dsh::over_blend>(b.data(), n) == scalar_first(b.data(), n));
    CHECK(dsh::detail::last_active<dsh::over_blend>(b.data(), n) == scalar_last(b.data(), n));
  }
}
