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

#if defined(__GNUC__) || defined(__clang__)
// The same two conversions on four lanes (one pixel) with GCC/Clang vector
// types: the scalar functions' operations lane for lane, so the same bits,
// for a single pixel without a vectorizing loop (the span kernels' tails).
using u32x4_vector = std::uint32_t __attribute__((vector_size(16)));
using f32x4_vector = float __attribute__((vector_size(16)));

[[nodiscard]] inline f32x4_vector half_bits_to_float4(u32x4_vector h) noexcept {
  const u32x4_vector magnitude = (h & 0x7fffu) << 13;
  const u32x4_vector exponent = magnitude & 0x0f800000u;
  const u32x4_vector sign = (h & 0x8000u) << 16;
  const u32x4_vector normal = magnitude + (112u << 23);
  const u32x4_vector inf_nan = magnitude + (224u << 23);
  const u32x4_vector bias = {113u << 23, 113u << 23, 113u << 23, 113u << 23};
  const f32x4_vector subnormal_value =
      reinterpret_cast<f32x4_vector>(magnitude + (113u << 23)) - reinterpret_cast<f32x4_vector>(bias);
  const u32x4_vector subnormal = reinterpret_cast<u32x4_vector>(subnormal_value);
  const u32x4_vector is_inf_nan = reinterpret_cast<u32x4_vector>(exponent == 0x0f800000u);
  const u32x4_vector is_subnormal = reinterpret_cast<u32x4_vector>(exponent == 0u);
  u32x4_vector r = (inf_nan & is_inf_nan) | (normal & ~is_inf_nan);
  r = (subnormal & is_subnormal) | (r & ~is_subnormal);
  return reinterpret_cast<f32x4_vector>(r | sign);
}

[[nodiscard]] inline u32x4_vector float4_to_half_bits(f32x4_vector x) noexcept {
  const u32x4_vector f = reinterpret_cast<u32x4_vector>(x);
  const u32x4_vector sign = (f >> 16) & 0x8000u;
  const u32x4_vector a = f & 0x7fffffffu;
  u32x4_vector normal = a - (112u << 23);
  normal = (normal + 0x0fffu + ((normal >> 13) & 1u)) >> 13;
  const u32x4_vector finite = reinterpret_cast<u32x4_vector>(normal < 0x7c00u);
  normal = (normal & finite) | (0x7c00u & ~finite);
  const u32x4_vector subnormal = reinterpret_cast<u32x4_vector>(reinterpret_cast<f32x4_vector>(a) + 0.5f) - 0x3f000000u;
  const u32x4_vector is_subnormal = reinterpret_cast<u32x4_vector>(a < (113u << 23));
  const u32x4_vector is_nan = reinterpret_cast<u32x4_vector>(a > 0x7f800000u);
  u32x4_vector r = (subnormal & is_subnormal) | (normal & ~is_subnormal);
  r = (0x7e00u & is_nan) | (r & ~is_nan);
  return r | sign;
}
#endif

}  // namespace dsh::detail
