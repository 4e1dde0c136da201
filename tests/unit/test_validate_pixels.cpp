// Pixel validation (dsh/validate_pixels.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include "dsh/detail/denormals.hpp"
#include "dsh/premultiply.hpp"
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

TEST_CASE("the SSE2 validity scans find the scalar loop's first invalid pixel", "[validate_pixels]") {
  // Rows of random lengths, mostly valid, with one or two hard pixels each:
  // NaN and infinities in any channel, -0 (valid), negative subnormals,
  // alpha just above 1, colour one ulp above alpha, and rgba8 colour one
  // above alpha; the SIMD scan must stop where the scalar predicate does.
  std::mt19937 rng(2024);
  auto uniform = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float specials[] = {nan, inf, -inf, -0.0f, -std::numeric_limits<float>::denorm_min(), std::nextafter(1.0f, 2.0f),
                            0.0f, 1.0f};
  // Lengths up to 37 end in the SSE2 and scalar loops; up to 150 cross the
  // AVX2 blocks (16 and 32 pixels) too, where the CPU has AVX2.
#if defined(DSH_DETAIL_AVX2_SCAN)
  INFO("AVX2 scans: " << (dsh::detail::avx2_scan() ? "yes" : "no (this CPU lacks AVX2)"));
#endif
  for (int trial = 0; trial < 4000; ++trial) {
    const int n = trial % 2 == 0 ? uniform(0, 37) : uniform(0, 150);
    std::vector<dsh::rgba32f> f(static_cast<std::size_t>(n));
    std::vector<dsh::rgba8> b(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const float a = float(uniform(0, 1000)) / 1000.0f;
      f[std::size_t(i)] = {a * 0.5f, a * 0.25f, a, a};
      const auto a8 = std::uint8_t(uniform(0, 255));
      b[std::size_t(i)] = {std::uint8_t(uniform(0, a8)), std::uint8_t(uniform(0, a8)), a8, a8};
    }
    for (int k = 0; k < uniform(0, 2) && n > 0; ++k) {
      const int i = uniform(0, n - 1), ch = uniform(0, 3);
      float* c = &f[std::size_t(i)].r;
      c[ch] = uniform(0, 3) == 0 ? std::nextafter(c[3], 2.0f) : specials[uniform(0, 7)];
      std::uint8_t* c8 = &b[std::size_t(i)].r;
      if (c8[3] < 255 && ch < 3) c8[ch] = std::uint8_t(c8[3] + 1);
    }
    auto scalar = [](const auto& row) {
      for (std::size_t i = 0; i < row.size(); ++i)
        if (!dsh::detail::valid_pixel(row[i])) return int(i);
      return int(row.size());
    };
    INFO("trial " << trial << ", n = " << n);
    const int want_f = scalar(f), want_b = scalar(b);
    CHECK(dsh::detail::first_invalid(f.data(), n) == want_f);
    CHECK(dsh::detail::first_invalid(b.data(), n) == want_b);
    CHECK(dsh::detail::row_valid(f.data(), n) == (want_f == n));
    CHECK(dsh::detail::row_valid(b.data(), n) == (want_b == n));
    // The same verdicts under denormals-are-zero (the engines run their
    // reads with it, and -ffast-math programs run with it throughout): the
    // checks decide on the bits, so a negative subnormal stays negative.
    {
      const dsh::detail::flush_guard daz;
      CHECK(dsh::detail::first_invalid(f.data(), n) == want_f);
      CHECK(dsh::detail::row_valid(f.data(), n) == (want_f == n));
      if (want_f < n) CHECK_THROWS_AS(dsh::detail::check_pixel(f[std::size_t(want_f)], 0, 0, 0), dsh::error);
    }
  }
  // Spelled out: -0 is valid (it is zero), a negative subnormal is not.
  const dsh::rgba32f minus_zero{-0.0f, -0.0f, -0.0f, 0.5f};
  const dsh::rgba32f negative_tiny{-std::numeric_limits<float>::denorm_min(), 0, 0, 0.5f};
  for (const bool daz : {false, true}) {
    std::optional<dsh::detail::flush_guard> guard;
    if (daz) guard.emplace();
    CHECK(dsh::detail::valid_pixel(minus_zero));
    CHECK(!dsh::detail::valid_pixel(negative_tiny));
    CHECK_THROWS_WITH(dsh::detail::check_pixel(negative_tiny, 1, 2, 3), Catch::Contains("negative channel"));
  }
}

TEST_CASE("checked active bounds are the active bounds, and throw on the first bad pixel", "[validate_pixels]") {
  dsh::image<dsh::rgba32f> img(dsh::rect{3, 4, 40, 30});
  img.at(10, 12) = {0.1f, 0.1f, 0.1f, 0.5f};
  img.at(33, 20) = {0.0f, 0.0f, 0.0f, 0.25f};
  CHECK(dsh::checked_active_bounds(img.const_view(), 2) == dsh::active_bounds(img.const_view()));
  // Inactive pixels are checked too: a NaN alpha reads as transparent, a
  // colour with zero alpha as nothing, both silently without the check.
  img.at(38, 25) = {0.5f, 0.0f, 0.0f, 0.0f};
  CHECK_THROWS_WITH(dsh::checked_active_bounds(img.const_view(), 2),
                    Catch::Contains("rank 2: pixel (38,25).r = 0.5: premultiplied channel > alpha 0"));
  img.at(38, 25) = {};
  img.at(4, 29) = {0, 0, 0, std::numeric_limits<float>::quiet_NaN()};
  CHECK_THROWS_WITH(dsh::checked_active_bounds(img.const_view(), 2), Catch::Contains("pixel (4,29).a"));
}

TEST_CASE("premultiplying straight colour rounds to nearest, exactly for rgba8", "[validate_pixels]") {
  for (unsigned c = 0; c < 256; ++c)
    for (unsigned a = 0; a < 256; ++a) {
      const dsh::rgba8 p = dsh::premultiplied(dsh::rgba8{std::uint8_t(c), 0, std::uint8_t(255 - c), std::uint8_t(a)});
      const auto nearest = [&](unsigned v) { return unsigned(std::lround(double(v) * double(a) / 255.0)); };
      REQUIRE(p.r == nearest(c));
      REQUIRE(p.b == nearest(255 - c));
      REQUIRE(p.a == a);
      REQUIRE(p.r <= p.a);
    }
  const dsh::rgba32f f = dsh::premultiplied(dsh::rgba32f{1.0f, 0.5f, 0.25f, 0.5f});
  CHECK(f == dsh::rgba32f{0.5f, 0.25f, 0.125f, 0.5f});
  dsh::image<dsh::rgba8> straight(dsh::rect{1, 1, 3, 2});
  straight.at(1, 1) = {255, 255, 0, 128};
  dsh::image<dsh::rgba8> out;
  dsh::premultiply_into(straight.const_view(), out);
  CHECK(out.bounds() == straight.bounds());
  CHECK(out.at(1, 1) == dsh::rgba8{128, 128, 0, 128});
}
