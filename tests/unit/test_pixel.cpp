// Pixel formats (dsh/pixel.hpp): conversions, rounding and documented bounds.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <limits>
#include <cstring>
#include <random>
#include <vector>

#include "dsh/convert.hpp"
#include "dsh/pixel.hpp"
#include "support/exact.hpp"

static_assert(dsh::pixel_format<dsh::rgba32f>);
static_assert(dsh::pixel_format<dsh::rgba16f>);
static_assert(dsh::pixel_format<dsh::rgba8>);
static_assert(!dsh::pixel_format<int>);
static_assert(sizeof(dsh::rgba32f) == 16 && sizeof(dsh::rgba16f) == 8 && sizeof(dsh::rgba8) == 4);

TEST_CASE("rgba8 decodes to the correctly rounded v/255", "[pixel]") {
  for (int v = 0; v < 256; ++v) {
    const float d = dsh::pixel_traits<dsh::rgba8>::decode(std::uint8_t(v));
    REQUIRE(d == float(double(v) / 255.0));
    REQUIRE(dsh::pixel_traits<dsh::rgba8>::encode(d) == v);  // round trip
  }
}

TEST_CASE("rgba8 encodes by rounding to nearest, not truncating", "[pixel]") {
  using T = dsh::pixel_traits<dsh::rgba8>;
  CHECK(T::encode(0.0f) == 0);
  CHECK(T::encode(1.0f) == 255);
  CHECK(T::encode(0.6f / 255.0f) == 1);    // truncation would give 0
  CHECK(T::encode(254.6f / 255.0f) == 255);
  CHECK(T::encode(0.4f / 255.0f) == 0);
  CHECK(T::encode(-0.5f) == 0);            // clamped
  CHECK(T::encode(7.0f) == 255);
  CHECK(T::encode(-std::numeric_limits<float>::infinity()) == 0);
  CHECK(T::encode(std::numeric_limits<float>::infinity()) == 255);
  CHECK(T::encode(std::numeric_limits<float>::quiet_NaN()) == 255);
  CHECK(T::encode(-std::numeric_limits<float>::quiet_NaN()) == 255);  // NaN of either sign -> 1
  // encode(x) == nearbyint(x * 255.f): round to nearest, ties to even, of the float product.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 200000; ++i) {
    const float x = u(rng);
    REQUIRE(T::encode(x) == int(std::nearbyint(x * 255.0f)));
  }
}

template <dsh::pixel_format P>
void check_encode_bound() {
  using T = dsh::pixel_traits<P>;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  double worst = 0;
  for (int i = 0; i < 300000; ++i) {
    float x = u(rng);
    if (i % 3 == 0) x = std::ldexp(x, -(i % 40));  // small values and subnormal halves
    const mpq_class exact{double(x)};
    const mpq_class stored = dsh_test::exact_value<P>(T::encode(x));
    const mpq_class err = abs(stored - exact);
    const mpq_class bound = mpq_class(T::encode_rel) * exact + mpq_class(T::encode_abs);
    const mpq_class ratio = err / (bound > 0 ? bound : mpq_class(1));
    worst = std::max(worst, ratio.get_d());
    if (err > bound) {
      INFO(T::name << ": x = " << x << " err " << err.get_d() << " bound " << bound.get_d());
      REQUIRE(err <= bound);
    }
  }
  INFO(T::name << " worst error / bound = " << worst);
  CHECK(worst <= 1.0);
}

TEST_CASE("one encode stays within the documented bound", "[pixel]") {
  check_encode_bound<dsh::rgba32f>();
  check_encode_bound<dsh::rgba16f>();
  check_encode_bound<dsh::rgba8>();
}

TEST_CASE("format names, parsing and sizes", "[pixel]") {
  CHECK(dsh::parse_format("rgba16f") == dsh::format::rgba16f);
  CHECK(dsh::to_string(dsh::format::rgba8) == "rgba8");
  CHECK(dsh::bytes_per_pixel(dsh::format::rgba32f) == 16);
  CHECK(dsh::format_of<dsh::rgba16f>() == dsh::format::rgba16f);
  try {
    (void)dsh::parse_format("rgb24", "--wire");
    FAIL("expected an error");
  } catch (const dsh::error& e) {
    CHECK(e.field() == "--wire");
    CHECK(e.value() == "rgb24");
    CHECK(std::string(e.what()).find("unknown pixel format") != std::string::npos);
  }
  int seen = 0;
  dsh::visit_format(dsh::format::rgba8, [&]<class P>() { seen = int(sizeof(P)); });
  CHECK(seen == 4);
}

TEST_CASE("is_active tests alpha > 0 in every format", "[pixel]") {
  CHECK_FALSE(dsh::over_blend::is_active(dsh::rgba32f{}));
  CHECK(dsh::over_blend::is_active(dsh::rgba32f{0, 0, 0, 0x1p-149f}));
  CHECK(dsh::over_blend::is_active(dsh::encode<dsh::rgba16f>({0, 0, 0, 0x1p-24f})));
  CHECK_FALSE(dsh::over_blend::is_active(dsh::encode<dsh::rgba16f>({0, 0, 0, 0x1p-26f})));
  CHECK(dsh::over_blend::is_active(dsh::rgba8{0, 0, 0, 1}));
  CHECK_FALSE(dsh::over_blend::is_active(dsh::rgba8{}));
}

// The span conversion (dsh/convert.hpp: an SSE2 kernel for rgba8 on x86,
// the vectorized scalar loop elsewhere) gives exactly the scalar encode, on
// a stride through every float bit pattern (NaN, infinities, negatives and
// subnormals included), every rounding midpoint (k + 1/2) / 255 and its
// neighbours, and ragged lengths (the padded tail).
TEST_CASE("the rgba8 span encode equals the scalar encode on every kind of float", "[pixel]") {
  std::vector<float> x;
  for (std::uint64_t b = 0; b < (1ull << 32); b += 4093) x.push_back(std::bit_cast<float>(std::uint32_t(b)));
  for (int k = 0; k < 256; ++k) {
    const float mid = float((k + 0.5) / 255.0);
    for (int d = -40; d <= 40; ++d) x.push_back(std::bit_cast<float>(std::bit_cast<std::uint32_t>(mid) + std::uint32_t(d)));
    x.push_back(float(k) / 255.0f);
  }
  for (const float s : {0.0f, -0.0f, 1.0f, std::nextafter(1.0f, 2.0f), std::nextafter(1.0f, 0.0f), 0x1p-149f,
                        -0x1p-149f, std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                        std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN()})
    x.push_back(s);
  while (x.size() % 4 != 0) x.push_back(0.5f);
  for (const std::size_t drop : {0u, 4u, 4u * 63u}) {  // whole blocks, then tails of several lengths
    const std::size_t n = x.size() / 4 - drop / 4;
    std::vector<dsh::rgba32f> src(n);
    for (std::size_t i = 0; i < n; ++i) src[i] = {x[4 * i], x[4 * i + 1], x[4 * i + 2], x[4 * i + 3]};
    std::vector<dsh::rgba8> dst(n);
    dsh::convert<dsh::rgba8, dsh::rgba32f>(src, dst);
    for (std::size_t i = 0; i < n; ++i) {
      const dsh::rgba8 want = dsh::encode<dsh::rgba8>(src[i]);
      if (!(dst[i] == want)) {
        INFO("pixel " << i << " of " << n << ": r bits " << std::bit_cast<std::uint32_t>(src[i].r));
        REQUIRE(dst[i] == want);
      }
    }
  }
}
