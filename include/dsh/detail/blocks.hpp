// dsh/detail/blocks.hpp — the span kernels' building blocks: fixed-size
// pixel blocks, and single pixels for what is left over.
//
// A span is worked on in blocks of block_pixels pixels: decode a block of any
// format into float, composite, encode back. Loops with a compile-time trip
// count vectorize at -O2 (GCC's "very cheap" cost model refuses loops whose
// count is unknown) as well as at -O3. The pixels after the last whole block
// go through decode_pixel / encode_pixel one at a time, which compute the
// block code's bits (the same IEEE operations, lane for lane), so a span of
// any length gets bit-identical results without being padded into a block
// (copying a short span into a zeroed block cost ~100 ns a span).
// tests/vectorize checks the compiler's vectorization report for these loops.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#if defined(__F16C__) || defined(__AVX2__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dsh/detail/half.hpp"
#include "dsh/pixel.hpp"

namespace dsh::detail {

inline constexpr std::size_t block_pixels = 64;

#if defined(__SSE2__)
// rgba8 <-> one pixel as four float lanes: the block loops' operations.
inline __m128 rgba8_to_ps(const rgba8& p) noexcept {
  const std::int32_t bits = std::bit_cast<std::int32_t>(p);
  const __m128i zero = _mm_setzero_si128();
  const __m128i v = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(bits), zero), zero);
  return _mm_div_ps(_mm_cvtepi32_ps(v), _mm_set1_ps(255.0f));  // correctly rounded, as float(c) / 255.0f
}

// The SSE2 encode's steps for one pixel (see encode_block).
inline __m128i ps_to_rgba8_lanes(__m128 x) noexcept {
  x = _mm_max_ps(_mm_min_ps(x, _mm_set1_ps(1.0f)), _mm_setzero_ps());
  return _mm_cvtps_epi32(_mm_mul_ps(x, _mm_set1_ps(255.0f)));
}
#endif

// dst[j] = decode(src[j]) for one block.
template <pixel_format P>
inline void decode_block(const P* __restrict src, rgba32f* __restrict dst) noexcept {
  using T = pixel_traits<P>;
#if defined(__F16C__)
  if constexpr (std::is_same_v<P, rgba16f>) {
    for (std::size_t j = 0; j < block_pixels; j += 2) {  // dsh-vectorize: decode-f16c
      const __m256 v = _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + j)));
      _mm256_storeu_ps(reinterpret_cast<float*>(dst + j), v);
    }
    return;
  }
#endif
  for (std::size_t j = 0; j < block_pixels; ++j) {  // dsh-vectorize: decode
    dst[j].r = T::decode(src[j].r);
    dst[j].g = T::decode(src[j].g);
    dst[j].b = T::decode(src[j].b);
    dst[j].a = T::decode(src[j].a);
  }
}

// dst[j] = encode(src[j]) for one block.
template <pixel_format P>
inline void encode_block(const rgba32f* __restrict src, P* __restrict dst) noexcept {
  using T = pixel_traits<P>;
#if defined(__F16C__)
  if constexpr (std::is_same_v<P, rgba16f>) {
    for (std::size_t j = 0; j < block_pixels; j += 2) {  // dsh-vectorize: encode-f16c
      const __m256 v = _mm256_loadu_ps(reinterpret_cast<const float*>(src + j));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + j),
                       _mm256_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
    }
    return;
  }
#endif
#if defined(__SSE2__)
  // rgba8: four pixels per step, with the scalar encode's exact semantics:
  // minps(x, 1) returns 1 when x is NaN, as the scalar's x < 1 ? x : 1 does,
  // then maxps(., 0); the multiply by 255 and the conversion rounding to
  // nearest even; packs with saturation, which the clamp makes exact. GCC
  // vectorizes the scalar loop too, but its byte shuffles cost 2x this.
  if constexpr (std::is_same_v<P, rgba8>) {
    const float* f = reinterpret_cast<const float*>(src);
    auto one_pixel = [&](std::size_t j) { return ps_to_rgba8_lanes(_mm_loadu_ps(f + 4 * j)); };
    for (std::size_t j = 0; j < block_pixels; j += 4) {  // dsh-sse2: encode-rgba8
      const __m128i lo = _mm_packs_epi32(one_pixel(j), one_pixel(j + 1));
      const __m128i hi = _mm_packs_epi32(one_pixel(j + 2), one_pixel(j + 3));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + j), _mm_packus_epi16(lo, hi));
    }
    return;
  }
#endif
  for (std::size_t j = 0; j < block_pixels; ++j) {  // dsh-vectorize: encode
    dst[j].r = T::encode(src[j].r);
    dst[j].g = T::encode(src[j].g);
    dst[j].b = T::encode(src[j].b);
    dst[j].a = T::encode(src[j].a);
  }
}

// decode(p) with exactly the bits decode_block gives that pixel.
template <pixel_format P>
[[nodiscard]] inline rgba32f decode_pixel(const P& p) noexcept {
  if constexpr (std::is_same_v<P, rgba32f>) {
    return p;
  } else {
    rgba32f out;
#if defined(__F16C__)
    if constexpr (std::is_same_v<P, rgba16f>) {
      _mm_storeu_ps(reinterpret_cast<float*>(&out), _mm_cvtph_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(&p))));
      return out;
    }
#endif
#if defined(__SSE2__)
    if constexpr (std::is_same_v<P, rgba8>) {
      _mm_storeu_ps(reinterpret_cast<float*>(&out), rgba8_to_ps(p));
      return out;
    }
#endif
#if defined(__GNUC__) || defined(__clang__)
    if constexpr (std::is_same_v<P, rgba16f>) {
      const u32x4_vector h = {p.r, p.g, p.b, p.a};
      return std::bit_cast<rgba32f>(half_bits_to_float4(h));
    }
#endif
    return decode(p);
  }
}

// encode<P>(v) with exactly the bits encode_block gives that pixel.
template <pixel_format P>
[[nodiscard]] inline P encode_pixel(const rgba32f& v) noexcept {
  if constexpr (std::is_same_v<P, rgba32f>) {
    return v;
  } else {
    P out;
#if defined(__F16C__)
    if constexpr (std::is_same_v<P, rgba16f>) {
      const __m128i h = _mm_cvtps_ph(_mm_loadu_ps(reinterpret_cast<const float*>(&v)),
                                     _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(&out), h);
      return out;
    }
#endif
#if defined(__SSE2__)
    if constexpr (std::is_same_v<P, rgba8>) {
      __m128i w = ps_to_rgba8_lanes(_mm_loadu_ps(reinterpret_cast<const float*>(&v)));
      w = _mm_packus_epi16(_mm_packs_epi32(w, w), w);
      return std::bit_cast<rgba8>(_mm_cvtsi128_si32(w));
    }
#endif
#if defined(__GNUC__) || defined(__clang__)
    if constexpr (std::is_same_v<P, rgba16f>) {
      const u32x4_vector h = float4_to_half_bits(std::bit_cast<f32x4_vector>(v));
      return {std::uint16_t(h[0]), std::uint16_t(h[1]), std::uint16_t(h[2]), std::uint16_t(h[3])};
    }
#endif
    return encode<P>(v);
  }
}

// Runs block_fn(const From*, To*) over n pixels in whole blocks and
// pixel_fn(const From&, To&) on each pixel after the last whole block;
// the two must compute the same bits for a pixel.
template <class From, class To, class BlockFn, class PixelFn>
inline void for_each_block(const From* src, To* dst, std::size_t n, BlockFn&& block_fn, PixelFn&& pixel_fn) noexcept {
  std::size_t i = 0;
  for (; i + block_pixels <= n; i += block_pixels) block_fn(src + i, dst + i);
  for (; i < n; ++i) pixel_fn(src[i], dst[i]);
}

}  // namespace dsh::detail
