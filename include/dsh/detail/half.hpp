// dsh/detail/half.hpp — IEEE 754 binary16 <-> binary32 conversion, branch-free.
//
// Written without branches (masks and selects only) so that the loops in
// dsh/over.hpp that convert whole blocks of channels vectorize. Both functions
// are exact IEEE conversions: half -> float is exact; float -> half rounds to
// nearest, ties to even, overflows to infinity, and keeps subnormals. NaN
// becomes the quiet NaN 0x7e00 (sign kept); validation rejects NaN anyway.
// With F16C (x86 -mf16c) the block loops use the hardware instructions, which
// compute the same results; tests/unit/test_half_f16c.cpp checks that.
#pragma once

#include <bit>
#include <cstdint>

namespace dsh::detail {

[[nodiscard]] constexpr float half_bits_to_float(std::uint16_t h) noexcept {
  const std::uint32_t magnitude = std::uint32_t(h & 0x7fffu) << 13;  // exponent+mantissa at float position
  const std::uint32_t exponent = magnitude & 0x0f800000u;
  const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
  // Normal: rebias the exponent by 127 - 15 = 112.
  const std::uint32_t normal = magnitude + (112u << 23);
  // Inf/NaN: exponent 31 -> 255, i.e. add 224 << 23 in total.
  const std::uint32_t inf_nan = magnitude + (224u << 23);
  // Subnormal (exponent 0): m * 2^-24 computed exactly as (2^-14 + m*2^-24) - 2^-14.
  const float subnormal_value =
      std::bit_cast<float>(magnitude + (113u << 23)) - std::bit_cast<float>(113u << 23);
  const std::uint32_t subnormal = std::bit_cast<std::uint32_t>(subnormal_value);
  const std::uint32_t is_inf_nan = 0u - std::uint32_t(exponent == 0x0f800000u);
  const std::uint32_t is_subnormal = 0u - std::uint32_t(exponent == 0u);
  std::uint32_t r = (inf_nan & is_inf_nan) | (normal & ~is_inf_nan);
  r = (subnormal & is_subnormal) | (r & ~is_subnormal);
  return std::bit_cast<float>(r | sign);
}

[[nodiscard]] constexpr std::uint16_t float_to_half_bits(float x) noexcept {
  const std::uint32_t f = std::bit_cast<std::uint32_t>(x);
  const std::uint32_t sign = (f >> 16) & 0x8000u;
  const std::uint32_t a = f & 0x7fffffffu;
  // Normal range: rebias, then round the 13 dropped mantissa bits to nearest
  // even. A carry out of the mantissa correctly bumps the exponent, up to inf.
  std::uint32_t normal = a - (112u << 23);
  normal = (normal + 0x0fffu + ((normal >> 13) & 1u)) >> 13;
  normal = normal < 0x7c00u ? normal : 0x7c00u;  // overflow (and inf) -> inf
  // Below 2^-14 the result is subnormal (or zero): adding 0.5f aligns the
  // value so the float adder performs the round-to-nearest-even for us.
  const std::uint32_t subnormal =
      std::bit_cast<std::uint32_t>(std::bit_cast<float>(a) + 0.5f) - 0x3f000000u;
  const std::uint32_t is_subnormal = 0u - std::uint32_t(a < (113u << 23));
  const std::uint32_t is_nan = 0u - std::uint32_t(a > 0x7f800000u);
  std::uint32_t r = (subnormal & is_subnormal) | (normal & ~is_subnormal);
  r = (0x7e00u & is_nan) | (r & ~is_nan);
  return std::uint16_t(r | sign);
}

}  // namespace dsh::detail
