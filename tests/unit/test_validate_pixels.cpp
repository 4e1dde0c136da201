// Pixel validation (dsh/validate_pixels.hpp).
#include <catch2/catch.hpp>

#include <limits>

#include "dsh/validate_pixels.hpp"

namespace {
void expect_pixel_error(dsh::rgba32f bad, const std::string& field, const std::string& words) {
  dsh::image<dsh::rgba32f> img(dsh::rect{10, 20, 13, 22});
  for (auto& p : img.pixels()) p = {0.1f, 0.1f, 0.1f, 0.5f};
  img.at(12, 21) = bad;
  try {
    dsh::validate_pixels(img.const_view(), 5);
    FAIL("expected an error");
  } catch (const dsh::error& e) {
    INFO(e.what());
    CHECK(e.rank() == 5);
    CHECK(e.field() == field);
    CHECK(std::string(e.what()).find(words) != std::string::npos);
  }
}
}  // namespace

TEST_CASE("invalid pixels are reported with rank, pixel, channel and value", "[validate_pixels]") {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  expect_pixel_error({nan, 0, 0, 0.5f}, "pixel (12,21).r", "not a finite number");
  expect_pixel_error({0, 0, 0, inf}, "pixel (12,21).a", "not a finite number");
  expect_pixel_error({0, -0.25f, 0, 0.5f}, "pixel (12,21).g", "negative");
  expect_pixel_error({0, 0, 0, 1.5f}, "pixel (12,21).a", "alpha > 1");
  expect_pixel_error({0, 0, 0.75f, 0.5f}, "pixel (12,21).b", "premultiplied channel > alpha");
  dsh::image<dsh::rgba32f> ok(dsh::rect{0, 0, 2, 2});
  ok.at(1, 1) = {1, 1, 1, 1};
  CHECK_NOTHROW(dsh::validate_pixels(ok.const_view(), 0));
}

TEST_CASE("partials must match their declared rects", "[validate_pixels]") {
  dsh::layout l{.width = 8, .height = 8, .order = {0}, .rects = {{2, 2, 4, 4}}};
  dsh::image<dsh::rgba8> img(dsh::rect{0, 0, 8, 8});
  img.at(3, 3) = {1, 1, 1, 1};
  CHECK_NOTHROW(dsh::validate_partial(l, 0, img.const_view()));
  img.at(6, 6) = {1, 1, 1, 1};
  CHECK_THROWS_WITH(dsh::validate_partial(l, 0, img.const_view()),
                    Catch::Contains("rank 0") && Catch::Contains("pixel (6,6)") && Catch::Contains("outside the rank's declared rect"));
  dsh::image<dsh::rgba8> small(dsh::rect{2, 2, 3, 4});
  CHECK_THROWS_WITH(dsh::validate_partial(l, 0, small.const_view()), Catch::Contains("does not cover"));
}
