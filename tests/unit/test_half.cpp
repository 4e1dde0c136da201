// IEEE binary16 conversions (dsh/detail/half.hpp) against an independent oracle.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "dsh/detail/half.hpp"

namespace {

// Value of half bits computed from the IEEE 754 definition.
double half_value(std::uint16_t h) {
  const int sign = (h >> 15) ? -1 : 1;
  const int e = (h >> 10) & 0x1f;
  const int m = h & 0x3ff;
  if (e == 0) return sign * std::ldexp(double(m), -24);
  if (e == 31) return m ? std::numeric_limits<double>::quiet_NaN() : sign * std::numeric_limits<double>::infinity();
  return sign * std::ldexp(1024.0 + m, e - 25);
}

// Round-to-nearest-even of x to binary16, computed in double: scale by the
// half spacing at x's binade, round the integer, scale back, overflow to inf.
double round_to_half(float xf) {
  const double x = xf;
  if (std::isnan(x)) return x;
  if (std::isinf(x)) return x;
  const double ax = std::fabs(x);
  const int exponent = ax > 0 ? std::max(int(std::floor(std::log2(ax))), -14) : -14;
  double ulp = std::ldexp(1.0, exponent - 10);
  // log2 can be off by one right at powers of two; fix the binade.
  if (ax >= std::ldexp(1.0, exponent + 1)) ulp *= 2;
  if (exponent > -14 && ax < std::ldexp(1.0, exponent)) ulp /= 2;
  const double v = std::nearbyint(ax / ulp) * ulp;
  const double r = v > 65504.0 ? std::numeric_limits<double>::infinity() : v;
  return std::signbit(x) ? -r : r;
}

void check_float(float x) {
  const std::uint16_t h = dsh::detail::float_to_half_bits(x);
  const double got = half_value(h);
  const double want = round_to_half(x);
  if (std::isnan(want)) {
    REQUIRE(std::isnan(got));
    return;
  }
  if (got != want || std::signbit(got) != std::signbit(want)) {
    INFO("x = " << x << " (bits " << std::hex << std::bit_cast<std::uint32_t>(x) << "), half bits " << h);
    REQUIRE(got == want);
  }
}

}  // namespace

TEST_CASE("half to float is exact for all 65536 bit patterns", "[half]") {
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const float f = dsh::detail::half_bits_to_float(std::uint16_t(h));
    const double want = half_value(std::uint16_t(h));
    if (std::isnan(want)) {
      REQUIRE(std::isnan(f));
    } else {
      REQUIRE(double(f) == want);
      REQUIRE(std::signbit(f) == std::signbit(want));
    }
  }
}

TEST_CASE("float to half round-trips every half and rounds midpoints to even", "[half]") {
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const std::uint16_t bits = std::uint16_t(h);
    if (((bits >> 10) & 0x1f) == 31 && (bits & 0x3ff)) continue;  // NaN payloads are not kept
    REQUIRE(dsh::detail::float_to_half_bits(dsh::detail::half_bits_to_float(bits)) == bits);
    // Midpoint between this half and the next one up (same sign), if finite.
    if ((bits & 0x7fff) < 0x7bff) {
      const double lo = half_value(bits), hi = half_value(std::uint16_t(bits + 1));
      const float mid = float((lo + hi) / 2);  // exact: halves have 11 significant bits
      REQUIRE(double(mid) == (lo + hi) / 2);
      const std::uint16_t even = (bits & 1) ? std::uint16_t(bits + 1) : bits;
      REQUIRE(dsh::detail::float_to_half_bits(mid) == even);
    }
  }
}

TEST_CASE("float to half matches round-to-nearest-even on a stride through all floats", "[half]") {
  // Every 251st bit pattern (17 million floats, all binades, both signs).
  for (std::uint64_t b = 0; b < (1ull << 32); b += 251) check_float(std::bit_cast<float>(std::uint32_t(b)));
  // Densely where halves become subnormal or overflow.
  for (std::uint32_t b = std::bit_cast<std::uint32_t>(0x1p-26f); b < std::bit_cast<std::uint32_t>(0x1p-13f); b += 7)
    check_float(std::bit_cast<float>(b));
  for (std::uint32_t b = std::bit_cast<std::uint32_t>(65000.0f); b < std::bit_cast<std::uint32_t>(70000.0f); ++b)
    check_float(std::bit_cast<float>(b));
}

TEST_CASE("float to half special values", "[half]") {
  using dsh::detail::float_to_half_bits;
  CHECK(float_to_half_bits(0.0f) == 0x0000);
  CHECK(float_to_half_bits(-0.0f) == 0x8000);
  CHECK(float_to_half_bits(1.0f) == 0x3c00);
  CHECK(float_to_half_bits(65504.0f) == 0x7bff);
  CHECK(float_to_half_bits(65520.0f) == 0x7c00);  // halfway to the next binade: rounds to inf
  CHECK(float_to_half_bits(std::numeric_limits<float>::infinity()) == 0x7c00);
  CHECK(float_to_half_bits(-std::numeric_limits<float>::infinity()) == 0xfc00);
  CHECK(float_to_half_bits(0x1p-24f) == 0x0001);  // smallest subnormal
  CHECK(float_to_half_bits(0x1p-25f) == 0x0000);  // tie -> even (zero)
  CHECK(float_to_half_bits(0x1.8p-25f) == 0x0001);
  CHECK(float_to_half_bits(0x1p-14f) == 0x0400);  // smallest normal
  CHECK((float_to_half_bits(std::numeric_limits<float>::quiet_NaN()) & 0x7fff) == 0x7e00);
  CHECK(float_to_half_bits(0x1p-149f) == 0x0000);  // float subnormals vanish
}

#if defined(__GNUC__) || defined(__clang__)
// The four-lane versions (one pixel, used by the span kernels' tails) give
// the scalar functions' bits: every half, and a stride through all floats
// plus every half's neighbours and midpoints.
TEST_CASE("four-lane half conversions equal the scalar ones bit for bit", "[half]") {
  using dsh::detail::u32x4_vector;
  for (std::uint32_t h = 0; h < 65536; h += 4) {
    const u32x4_vector v = {h, h + 1, h + 2, h + 3};
    const auto f = dsh::detail::half_bits_to_float4(v);
    for (int k = 0; k < 4; ++k)
      REQUIRE(std::bit_cast<std::uint32_t>(f[k]) ==
              std::bit_cast<std::uint32_t>(dsh::detail::half_bits_to_float(std::uint16_t(h + std::uint32_t(k)))));
  }
  auto check = [](std::uint32_t bits) {
    const float x = std::bit_cast<float>(bits);
    const dsh::detail::f32x4_vector v = {x, -x, x, x};
    const u32x4_vector h = dsh::detail::float4_to_half_bits(v);
    REQUIRE(h[0] == dsh::detail::float_to_half_bits(x));
    REQUIRE(h[1] == dsh::detail::float_to_half_bits(-x));
  };
  for (std::uint64_t bits = 0; bits <= 0xffffffffull; bits += 4099) check(std::uint32_t(bits));
  for (std::uint32_t h = 0; h < 0x8000; ++h) {
    const std::uint32_t f = std::bit_cast<std::uint32_t>(dsh::detail::half_bits_to_float(std::uint16_t(h)));
    for (std::uint32_t d : {0u, 1u, 0xfffu, 0x1000u, 0x1001u}) {
      check(f + d);
      if (f >= d) check(f - d);
    }
  }
}
#endif
