// dsh/depth_pixel.hpp and dsh/zbuffer.hpp: the z-buffer's rule on exact
// cases (nearest wins, the tie rule, -0.0, the far pixel), its span
// kernels, and the depth pixels' input check; 24-bit depth (depth24,
// rgb8z24): every step's round trip and order, the rounding rule, the
// conversions, and messages of rgb8z24 pixels.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "dsh/bounds.hpp"
#include "dsh/convert.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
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

TEST_CASE("24-bit depth: every step reads back as a float that quantizes to it again, in order", "[zbuffer][depth24]") {
  // All 2^24 steps: distinct floats in increasing order, each the float of
  // the double q / (2^24 - 1) and quantizing back to its own step; halfway
  // between two steps goes up.
  using dsh::depth24;
  float previous = -1.0f;
  std::uint32_t bad_order = 0, bad_round_trip = 0, bad_midpoint = 0, bad_division = 0;
  for (std::uint32_t q = 0; q <= depth24::max; ++q) {
    const float z = depth24::from_q(q);
    bad_order += z > previous ? 0 : 1;
    bad_round_trip += depth24::quantize(z).q() == q ? 0 : 1;
    bad_division += z == float(double(q) / double(depth24::max)) ? 0 : 1;
    previous = z;
    if (q > 0 && q % 4099 == 0) {  // a sample of midpoints q - 1/2, where exactly a float
      const double mid = (double(q) - 0.5) / double(depth24::max);
      const float f = float(mid);
      if (double(f) == mid) bad_midpoint += depth24::quantize(f).q() == q ? 0 : 1;
    }
  }
  CHECK(bad_order == 0);
  CHECK(bad_round_trip == 0);
  CHECK(bad_midpoint == 0);
  CHECK(bad_division == 0);  // the reciprocal's product rounds as the quotient does
  CHECK(float(depth24::from_q(0)) == 0.0f);
  CHECK(float(depth24::from_q(depth24::max)) == 1.0f);
}

TEST_CASE("24-bit depth: rounding to the nearest step, the ends, and what checked input never has", "[zbuffer][depth24]") {
  using dsh::depth24;
  CHECK(depth24::quantize(0.0f).q() == 0);
  CHECK(depth24::quantize(-0.0f).q() == 0);
  CHECK(depth24::quantize(1.0f).q() == depth24::max);
  CHECK(depth24::quantize(0.5f).q() == 8388608);  // 0.5 (2^24 - 1) = 8388607.5: ties go up
  CHECK(depth24::quantize(0x1p-149f).q() == 0);
  CHECK(depth24::quantize(1.0f - 0x1p-24f).q() == depth24::max - 1);  // 16777214.000000060
  CHECK(depth24::quantize(std::numeric_limits<float>::quiet_NaN()).q() == 0);
  CHECK(depth24::quantize(-1.0f).q() == 0);
  CHECK(depth24::quantize(2.0f).q() == depth24::max);
  // The float steps against rounding the exact product (in double) on every
  // 97th float of [0, 1] (all of them were checked when this was written).
  const std::uint32_t one_bits = std::bit_cast<std::uint32_t>(1.0f);
  std::uint32_t sample_wrong = 0;
  for (std::uint32_t u = 0; u <= one_bits; u += (u + 97 > one_bits && u != one_bits) ? one_bits - u : 97) {
    const float z = std::bit_cast<float>(u);
    const double x = double(z) * double(depth24::max);
    const auto whole = std::uint32_t(x);
    sample_wrong += depth24::quantize_bits(z) == whole + (x - double(whole) >= 0.5 ? 1u : 0u) ? 0 : 1;
  }
  CHECK(sample_wrong == 0);
  // Against exact rounding in long double on random depths.
  std::mt19937 rng(7);
  int wrong = 0;
  for (int i = 0; i < 100000; ++i) {
    const float z = float(rng() >> 8) * 0x1p-24f;  // [0, 1)
    const long double x = static_cast<long double>(z) * static_cast<long double>(depth24::max);
    const auto want = static_cast<std::uint32_t>(x + 0.5L);
    wrong += depth24::quantize(z).q() == want ? 0 : 1;
  }
  CHECK(wrong == 0);
}

TEST_CASE("24-bit depth: rgb8z24 is a depth format whose far pixel and order follow its steps", "[zbuffer][depth24]") {
  using dsh::rgb8z24;
  static_assert(dsh::depth_pixel_format<rgb8z24> && dsh::convertible_pixels_v<rgb8z24, rgb8z32f> &&
                dsh::convertible_pixels_v<rgb8z32f, rgb8z24> && !dsh::convertible_pixels_v<rgb8z24, rgbz32f>);
  const rgb8z24 far = dsh::far_pixel<rgb8z24>();
  CHECK(far.z.q() == dsh::depth24::max);
  CHECK(dsh::depth_cast<rgb8z24>(dsh::far_pixel<rgb8z32f>()) == far);
  CHECK(dsh::depth_cast<rgb8z32f>(far) == dsh::far_pixel<rgb8z32f>());
  CHECK_FALSE(dsh::zbuffer_blend::is_active(far));
  const rgb8z24 near{10, 20, 30, dsh::depth24::from_q(5)}, farther{200, 0, 0, dsh::depth24::from_q(6)};
  CHECK(dsh::zmin(near, farther) == near);
  CHECK(dsh::zmin(farther, near) == near);
  const rgb8z24 tie{10, 20, 31, dsh::depth24::from_q(5)};  // same step: the larger colour
  CHECK(dsh::zmin(near, tie) == tie);
  CHECK(dsh::zmin(tie, near) == tie);
  // Depths closer than a step become a tie once quantized.
  const rgb8z32f a{1, 2, 3, 0, 0.375f}, b{9, 2, 3, 0, 0.375f + 0x1p-25f};
  CHECK(dsh::zmin(a, b) == a);
  CHECK(dsh::depth_cast<rgb8z32f>(dsh::zmin(dsh::depth_cast<rgb8z24>(a), dsh::depth_cast<rgb8z24>(b))).r == 9);
  // convert() of a span, both ways.
  const std::vector<rgb8z32f> in{a, b, dsh::far_pixel<rgb8z32f>(), rgb8z32f{255, 255, 255, 0, 0.0f}};
  std::vector<rgb8z24> wire(in.size());
  std::vector<rgb8z32f> back(in.size());
  dsh::convert<rgb8z24, rgb8z32f>(in, wire);
  dsh::convert<rgb8z32f, rgb8z24>(wire, back);
  for (std::size_t i = 0; i < in.size(); ++i) {
    CHECK(wire[i] == dsh::depth_cast<rgb8z24>(in[i]));
    CHECK(back[i].r == in[i].r);
    CHECK(std::abs(double(back[i].z) - double(in[i].z)) <= 0.5 / double(dsh::depth24::max) + 0x1p-25);
  }
}

TEST_CASE("24-bit depth: quantize_depths and read_back_depths (four pixels at a time) equal depth_cast pixel by pixel",
          "[zbuffer][depth24]") {
  std::mt19937 rng(5);
  const float hard[] = {0.0f, -0.0f, 1.0f, 0.5f, 0x1p-149f, 0x1p-25f, 1.0f - 0x1p-24f, 0.375f + 0x1p-25f,
                        (8388607.5f) / 16777215.0f, std::numeric_limits<float>::quiet_NaN(), -1.0f, 2.0f};
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = rng() % 23;
    std::vector<rgb8z32f> in(n);
    for (rgb8z32f& p : in) {
      p = rgb8z32f{std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng()), 0,
                   rng() % 3 == 0 ? hard[rng() % (sizeof hard / sizeof hard[0])] : float(rng() >> 8) * 0x1p-24f};
    }
    std::vector<dsh::rgb8z24> fast(n), slow(n);
    dsh::quantize_depths(in.data(), fast.data(), n);
    for (std::size_t i = 0; i < n; ++i) slow[i] = dsh::depth_cast<dsh::rgb8z24>(in[i]);
    CHECK((n == 0 || std::memcmp(fast.data(), slow.data(), n * sizeof(dsh::rgb8z24)) == 0));  // n = 0: data() may be null
    std::vector<rgb8z32f> back_fast(n), back_slow(n);
    dsh::read_back_depths(fast.data(), back_fast.data(), n);
    for (std::size_t i = 0; i < n; ++i) back_slow[i] = dsh::depth_cast<rgb8z32f>(fast[i]);
    CHECK((n == 0 || std::memcmp(back_fast.data(), back_slow.data(), n * sizeof(rgb8z32f)) == 0));
  }
}

TEST_CASE("24-bit depth: rgb8z24 messages round-trip, as active runs and raw", "[zbuffer][depth24][wire]") {
  using dsh::rgb8z24;
  dsh::image<rgb8z24> img(dsh::rect{3, 2, 17, 9});
  std::mt19937 rng(11);
  for (rgb8z24& p : img.pixels())
    if (rng() % 3 != 0) p = rgb8z24{std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng()), dsh::depth24::from_q(std::uint32_t(rng() % dsh::depth24::max))};
  const std::vector<dsh::rect> regions{dsh::rect{3, 2, 17, 5}, dsh::rect{5, 5, 12, 9}};
  for (const dsh::encoding e : {dsh::encoding::active_runs, dsh::encoding::raw}) {
    dsh::byte_buffer msg;
    std::vector<rgb8z24> scratch;
    dsh::build_message<rgb8z24, rgb8z24, dsh::zbuffer_blend>(msg, img.const_view(), regions, e, scratch);
    std::vector<dsh::piece_view> pieces;
    dsh::parse_message_into<rgb8z24>(pieces, std::span<const std::byte>(msg.data(), msg.size()), regions, 0);
    REQUIRE(pieces.size() == regions.size());
    dsh::image<rgb8z32f> out(img.bounds());
    for (const dsh::piece_view& p : pieces) dsh::copy_piece<rgb8z32f, rgb8z24, dsh::zbuffer_blend>(out.view(), p);
    int wrong = 0;
    for (const dsh::rect& r : regions)
      for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x) wrong += out.at(x, y) == dsh::depth_cast<rgb8z32f>(img.at(x, y)) ? 0 : 1;
    CHECK(wrong == 0);
    if (e == dsh::encoding::raw) CHECK(msg.size() == std::size_t(dsh::raw_message_bytes(2, 14 * 3 + 7 * 4, 6)));
  }
}

TEST_CASE("z-buffer: zmin_into (four pixels at a time) equals the scalar rule on ties, signed zeros and far pixels",
          "[zbuffer]") {
  std::mt19937 rng(3);
  const float depths[] = {0.0f, -0.0f, 1.0f, 0.5f, 0.25f, 0x1p-149f, 1.0f - 0x1p-24f};
  auto z = [&] { return rng() % 2 ? depths[rng() % 7] : float(rng() % 8) / 8.0f; };
  auto check = [&]<class P>(auto make) {
    for (int trial = 0; trial < 400; ++trial) {
      const std::size_t n = rng() % 19;
      std::vector<P> src(n), dst(n);
      for (std::size_t i = 0; i < n; ++i) {
        src[i] = rng() % 5 == 0 ? dsh::far_pixel<P>() : make();
        dst[i] = rng() % 5 == 0 ? dsh::far_pixel<P>() : rng() % 4 == 0 ? src[i] : make();
        if (rng() % 3 == 0) dst[i].z = src[i].z;  // equal depths: the colour decides
      }
      std::vector<P> want = dst;
      for (std::size_t i = 0; i < n; ++i) want[i] = dsh::zmin(src[i], dst[i]);
      dsh::zmin_into(src.data(), dst.data(), n);
      CHECK((n == 0 || std::memcmp(want.data(), dst.data(), n * sizeof(P)) == 0));  // n = 0: data() may be null
    }
  };
  check.operator()<rgb8z32f>([&] {
    const std::uint8_t levels[] = {0, 1, 128, 255};
    return rgb8z32f{levels[rng() % 4], levels[rng() % 4], std::uint8_t(rng()), 0, z()};
  });
  check.operator()<rgbz32f>([&] {
    const float levels[] = {0.0f, -0.0f, 1.0f, 0.5f, 2.0f, 0x1p-149f};
    return rgbz32f{levels[rng() % 6], levels[rng() % 6], levels[rng() % 6], z()};
  });
}
