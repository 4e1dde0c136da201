// dsh/depth_pixel.hpp and dsh/zbuffer.hpp: the z-buffer's rule on exact
// cases (nearest wins, the tie rule, -0.0, the far pixel), its span
// kernels, and the depth pixels' input check.
#include <catch2/catch.hpp>

#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "dsh/bounds.hpp"
#include "dsh/zbuffer.hpp"

using dsh::rgb8z32f;
using dsh::rgbz32f;

namespace {

template <class P>
void expect_bad(const P& p, const std::string& words) {
  try {
    dsh::check_depth_pixel(p, 3, 4, 2);
    FAIL("expected dsh::error containing \"" << words << "\"");
  } catch (const dsh::error& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(words) != std::string::npos);
    CHECK(e.rank() == 2);
  }
}

}  // namespace

TEST_CASE("z-buffer: the nearer pixel wins, whichever side it is on", "[zbuffer]") {
  const rgbz32f near{0.2f, 0.3f, 0.4f, 0.25f}, far_one{0.9f, 0.9f, 0.9f, 0.75f};
  CHECK(dsh::zmin(near, far_one) == near);
  CHECK(dsh::zmin(far_one, near) == near);
  const rgb8z32f a{10, 20, 30, 0, 0.5f}, b{200, 200, 200, 0, 0.5000001f};
  CHECK(dsh::zmin(a, b) == a);
  CHECK(dsh::zmin(b, a) == a);
}

TEST_CASE("z-buffer: equal depths are broken by the colour bits, r then g then b", "[zbuffer]") {
  const rgbz32f dim{0.1f, 0.9f, 0.9f, 0.5f}, bright{0.2f, 0.0f, 0.0f, 0.5f};
  CHECK(dsh::zmin(dim, bright) == bright);
  CHECK(dsh::zmin(bright, dim) == bright);
  const rgb8z32f g1{5, 7, 0, 0, 0.5f}, g2{5, 6, 255, 0, 0.5f};
  CHECK(dsh::zmin(g1, g2) == g1);
  CHECK(dsh::zmin(g2, g1) == g1);
  // -0.0 orders before +0.0: the two are different pixels with one winner.
  const rgbz32f minus{0.0f, 0.0f, 0.0f, -0.0f}, plus{1.0f, 1.0f, 1.0f, 0.0f};
  CHECK(dsh::zmin(minus, plus) == minus);
  CHECK(dsh::zmin(plus, minus) == minus);
  CHECK(dsh::depth_order_bits(-0.0f) < dsh::depth_order_bits(0.0f));
  CHECK(dsh::depth_order_bits(0.0f) < dsh::depth_order_bits(std::numeric_limits<float>::denorm_min()));
  CHECK(dsh::depth_order_bits(0.5f) < dsh::depth_order_bits(1.0f));
}

TEST_CASE("z-buffer: the far pixel is the identity and inactive; a coloured pixel at z = 1 is active", "[zbuffer]") {
  const rgbz32f far = dsh::far_pixel<rgbz32f>();
  CHECK(far == rgbz32f{0, 0, 0, 1});
  CHECK(dsh::zbuffer_blend::is_identity(far));
  CHECK_FALSE(dsh::zbuffer_blend::is_active(far));
  const rgbz32f at_far{0.0f, 0.0f, 1e-30f, 1.0f};
  CHECK(dsh::zbuffer_blend::is_active(at_far));
  CHECK(dsh::zmin(far, at_far) == at_far);
  CHECK(dsh::zmin(at_far, far) == at_far);
  const rgb8z32f far8 = dsh::zbuffer_blend::identity<rgb8z32f>();
  CHECK(far8 == rgb8z32f{0, 0, 0, 0, 1.0f});
  for (const rgb8z32f p : {rgb8z32f{1, 0, 0, 0, 1.0f}, rgb8z32f{0, 0, 0, 0, 0.0f}, rgb8z32f{9, 9, 9, 0, 0.3f}}) {
    CHECK(dsh::zmin(far8, p) == p);
    CHECK(dsh::zmin(p, far8) == p);
  }
}

TEST_CASE("z-buffer: into_back and into_front write the winner into the named span", "[zbuffer]") {
  std::vector<rgbz32f> front{{1, 0, 0, 0.1f}, {1, 0, 0, 0.9f}, {0, 0, 0, 1}, {0.5f, 0, 0, 0.5f}};
  std::vector<rgbz32f> back{{0, 1, 0, 0.2f}, {0, 1, 0, 0.3f}, {0, 0, 1, 0.7f}, {0.4f, 1, 1, 0.5f}};
  std::vector<rgbz32f> expected;
  for (std::size_t i = 0; i < front.size(); ++i) expected.push_back(dsh::zmin(front[i], back[i]));
  std::vector<rgbz32f> b = back;
  dsh::zbuffer_blend::into_back<rgbz32f, rgbz32f>(std::span<const rgbz32f>(front), std::span<rgbz32f>(b));
  CHECK(b == expected);
  std::vector<rgbz32f> f = front;
  dsh::zbuffer_blend::into_front<rgbz32f, rgbz32f>(std::span<rgbz32f>(f), std::span<const rgbz32f>(back));
  CHECK(f == expected);
  CHECK(expected[0] == front[0]);
  CHECK(expected[1] == back[1]);
  CHECK(expected[2] == back[2]);
  CHECK(expected[3] == front[3]);  // equal depth: the larger red
}

TEST_CASE("depth pixels: bad input names the pixel, the field and the value", "[zbuffer][errors]") {
  CHECK_NOTHROW(dsh::check_depth_pixel(rgbz32f{0.5f, 2.0f, 0.0f, 0.0f}, 0, 0, 0));  // HDR colour, z = 0
  CHECK_NOTHROW(dsh::check_depth_pixel(rgbz32f{0, 0, 0, -0.0f}, 0, 0, 0));
  CHECK_NOTHROW(dsh::check_depth_pixel(dsh::far_pixel<rgb8z32f>(), 0, 0, 0));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  expect_bad(rgbz32f{0, 0, 0, nan}, "pixel (3,4).z");
  expect_bad(rgbz32f{0, 0, 0, nan}, "not a finite number");
  expect_bad(rgbz32f{0, 0, 0, 1.5f}, "depth outside [0, 1]");
  expect_bad(rgbz32f{0, 0, 0, -0.25f}, "pixel (3,4).z = -0.25: depth outside");
  expect_bad(rgbz32f{0, -1.0f, 0, 0.5f}, "pixel (3,4).g");
  expect_bad(rgbz32f{0, 0, std::numeric_limits<float>::infinity(), 0.5f}, "colour is not a finite number");
  expect_bad(rgb8z32f{1, 2, 3, 4, 0.5f}, "pixel (3,4).unused");
  expect_bad(rgb8z32f{1, 2, 3, 0, 2.0f}, "depth outside [0, 1]");
}

TEST_CASE("depth pixels: valid_depth_pixel accepts exactly what check_depth_pixel accepts", "[zbuffer][errors]") {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const float values[] = {0.0f, -0.0f, 0.5f, 1.0f, 1.0000001f, -1e-30f, 2.0f, 1e30f, inf, -inf, nan,
                          std::numeric_limits<float>::denorm_min()};
  auto accepted = [](const auto& p) {
    try {
      dsh::check_depth_pixel(p, 0, 0, 0);
      return true;
    } catch (const dsh::error&) {
      return false;
    }
  };
  int cases = 0;
  for (const float z : values)
    for (const float c : values) {
      for (const rgbz32f p : {rgbz32f{c, 0, 0, z}, rgbz32f{0, c, 0, z}, rgbz32f{0, 0, c, z}}) {
        INFO("z = " << z << ", colour channel = " << c);
        CHECK(dsh::valid_depth_pixel(p) == accepted(p));
        ++cases;
      }
    }
  for (const float z : values)
    for (const std::uint8_t unused : {std::uint8_t(0), std::uint8_t(1), std::uint8_t(255)}) {
      const rgb8z32f p{255, 0, 7, unused, z};
      CHECK(dsh::valid_depth_pixel(p) == accepted(p));
      ++cases;
    }
  CHECK(cases == 12 * 12 * 3 + 12 * 3);
}

namespace {
// A row of far pixels with some others: active ones, bad ones, ones that
// differ from the far pixel in one byte only (-0.0, z just below 1).
template <class P>
std::vector<P> random_row(std::mt19937& rng, int n) {
  std::vector<P> row(std::size_t(n), dsh::far_pixel<P>());
  const float specials[] = {0.0f, -0.0f, 0.5f, 1.0f, std::nextafter(1.0f, 0.0f), std::nextafter(1.0f, 2.0f), -1.0f,
                            std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()};
  for (P& p : row) {
    const unsigned kind = rng() % 8;
    if (kind < 5) continue;  // far
    unsigned char bytes[sizeof(P)];
    std::memcpy(bytes, &p, sizeof(P));
    if (kind == 5) {  // one byte changed
      bytes[rng() % sizeof(P)] ^= static_cast<unsigned char>(1u << (rng() % 8));
      std::memcpy(&p, bytes, sizeof(P));
    } else {
      p.z = specials[rng() % std::size(specials)];
      if constexpr (std::is_same_v<P, rgbz32f>) p.g = specials[rng() % std::size(specials)];
      else p.g = std::uint8_t(rng());
    }
  }
  return row;
}

template <class P>
void check_row_scans(unsigned seed) {
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 4000; ++trial) {
    const int n = int(rng() % 41);
    const std::vector<P> row = random_row<P>(rng, n);
    int first = n, last = -1, invalid = n;
    for (int i = 0; i < n; ++i) {
      if (dsh::zbuffer_blend::is_active<P>(row[std::size_t(i)])) {
        first = std::min(first, i);
        last = i;
      }
      if (invalid == n && !dsh::valid_depth_pixel(row[std::size_t(i)])) invalid = i;
    }
    INFO("trial " << trial << ", n = " << n);
    REQUIRE(dsh::detail::first_active<dsh::zbuffer_blend, P>(row.data(), n) == first);
    REQUIRE(dsh::detail::last_active<dsh::zbuffer_blend, P>(row.data(), n) == last);
    REQUIRE(dsh::first_invalid_depth_pixel(row.data(), n) == invalid);
  }
}
}  // namespace

TEST_CASE("depth rows: the vector scans (active ends, first invalid pixel) equal the scalar ones", "[zbuffer][bounds]") {
  check_row_scans<rgbz32f>(1);
  check_row_scans<rgb8z32f>(2);
}
