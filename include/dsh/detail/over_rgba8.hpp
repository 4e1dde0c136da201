// dsh/detail/over_rgba8.hpp — over on rgba8 spans in integer arithmetic.
//
// For 8-bit channels the over of the stored values, exactly, is
//   c = f + (255 - a_f) * b / 255          (in units of 1/255)
// and rounding it to the nearest integer is f + round((255 - a_f) * b / 255).
// That quotient is never a tie (2 (255 - a_f) b is even, 255 (2k + 1) odd),
// and round(x / 255) = (y + (y >> 8)) >> 8 with y = x + 128 for 0 <= x <= 255²,
// so every channel costs a 16-bit multiply, an add and a high multiply (the
// vector kernels; IceT's 8-bit blend truncates the quotient instead). The sum
// saturates at 255, as the float path's encode clamps. Those float steps are off the exact value by
// less than 2^-16 and a channel's exact value is at least 1/510 from a
// rounding boundary, so the float path rounds to the same integer: these
// kernels return the float path's bits for every input (a test checks all
// 2^24 channel triples), and its error bounds apply unchanged.
//
// SSE2 works on four pixels at a time, AVX2 (where the compiler targets it)
// on eight, and the pixels left over take the same steps one at a time, so
// every path and every span length gives the same bits.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>

#if defined(__AVX2__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dsh/pixel.hpp"

namespace dsh::detail {

// One channel: round(f + (255 - front_alpha) * b / 255), saturated at 255.
[[nodiscard]] constexpr std::uint8_t over_channel_u8(std::uint8_t f, std::uint8_t front_alpha, std::uint8_t b) noexcept {
  const unsigned y = (255u - front_alpha) * b + 128u;
  const unsigned s = unsigned(f) + ((y + (y >> 8)) >> 8);
  return std::uint8_t(s < 255u ? s : 255u);
}

[[nodiscard]] constexpr rgba8 over_u8(const rgba8& f, const rgba8& b) noexcept {
  return {over_channel_u8(f.r, f.a, b.r), over_channel_u8(f.g, f.a, b.g), over_channel_u8(f.b, f.a, b.b),
          over_channel_u8(f.a, f.a, b.a)};
}

#if defined(__SSE2__)
// (255 - a_f) * b / 255, rounded, for two pixels widened to 16-bit lanes
// (na16: 255 - a_f in each channel's lane): y = (255 - a_f) b + 128 and
// (y + (y >> 8)) >> 8, which is (257 y) >> 16 for every y < 2^16 (y + y/256
// and y + floor(y/256) have the same floor after dividing by 256), one
// unsigned high multiply.
inline __m128i over_quotient_epi16(__m128i na16, __m128i b16) noexcept {
  const __m128i y = _mm_add_epi16(_mm_mullo_epi16(na16, b16), _mm_set1_epi16(128));
  return _mm_mulhi_epu16(y, _mm_set1_epi16(257));
}

// front over back for the four pixels in f and b. Only front's alpha is
// widened: 255 - a_f in both 16-bit halves of each pixel's 32 bits (a shift
// brings alpha down, a second copies it up, an xor with 255 subtracts it
// from 255 as a_f <= 255), then each pixel's two halves to its four lanes.
inline __m128i over_epu8(__m128i f, __m128i b) noexcept {
  const __m128i zero = _mm_setzero_si128();
  const __m128i a = _mm_srli_epi32(f, 24);
  const __m128i na = _mm_xor_si128(_mm_or_si128(a, _mm_slli_epi32(a, 16)), _mm_set1_epi16(255));
  const __m128i lo = over_quotient_epi16(_mm_unpacklo_epi32(na, na), _mm_unpacklo_epi8(b, zero));
  const __m128i hi = over_quotient_epi16(_mm_unpackhi_epi32(na, na), _mm_unpackhi_epi8(b, zero));
  return _mm_adds_epu8(f, _mm_packus_epi16(lo, hi));
}
#endif

#if defined(__AVX2__)
// The same steps on eight pixels (unpacks and packs stay within 128-bit
// lanes); 255 - a_f comes from one byte shuffle of front's alphas.
inline __m256i over_epu8(__m256i f, __m256i b) noexcept {
  const __m256i zero = _mm256_setzero_si256();
  const __m256i alphas = _mm256_setr_epi8(3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15,  //
                                          3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15);
  const __m256i na = _mm256_xor_si256(_mm256_shuffle_epi8(f, alphas), _mm256_set1_epi8(-1));
  auto quotient = [](__m256i na16, __m256i b16) {
    const __m256i y = _mm256_add_epi16(_mm256_mullo_epi16(na16, b16), _mm256_set1_epi16(128));
    return _mm256_mulhi_epu16(y, _mm256_set1_epi16(257));
  };
  const __m256i lo = quotient(_mm256_unpacklo_epi8(na, zero), _mm256_unpacklo_epi8(b, zero));
  const __m256i hi = quotient(_mm256_unpackhi_epi8(na, zero), _mm256_unpackhi_epi8(b, zero));
  return _mm256_adds_epu8(f, _mm256_packus_epi16(lo, hi));
}
#endif

// out[i] = over(front[i], back[i]) for n pixels; out may be front or back
// (each pixel is read before it is written), but must not overlap otherwise.
inline void over_span_u8(const rgba8* front, const rgba8* back, rgba8* out, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(__AVX2__)
  for (; i + 8 <= n; i += 8) {  // dsh-simd: over-rgba8-avx2
    const __m256i f = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(front + i));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(back + i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), over_epu8(f, b));
  }
#endif
#if defined(__SSE2__)
  for (; i + 4 <= n; i += 4) {  // dsh-simd: over-rgba8-sse2
    const __m128i f = _mm_loadu_si128(reinterpret_cast<const __m128i*>(front + i));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(back + i));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), over_epu8(f, b));
  }
  for (; i < n; ++i) {  // the same steps on one pixel in the low lanes
    const __m128i f = _mm_cvtsi32_si128(std::bit_cast<std::int32_t>(front[i]));
    const __m128i b = _mm_cvtsi32_si128(std::bit_cast<std::int32_t>(back[i]));
    out[i] = std::bit_cast<rgba8>(_mm_cvtsi128_si32(over_epu8(f, b)));
  }
#else
  for (; i < n; ++i) out[i] = over_u8(front[i], back[i]);
#endif
}

}  // namespace dsh::detail
