// dsh/detail/blocks.hpp — fixed-size pixel blocks for the span kernels.
//
// The span kernels work on blocks of block_pixels pixels: decode a block of
// any format into float, composite, encode back. Loops with a compile-time
// trip count vectorize at -O2 (GCC's "very cheap" cost model refuses loops
// whose count is unknown) as well as at -O3; tails go through the same
// block code via a zero-padded copy, so every pixel gets bit-identical math.
// tests/vectorize checks the compiler's vectorization report for these loops.
#pragma once

#include <cstddef>
#include <cstring>
#include <type_traits>

#if defined(__F16C__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dsh/pixel.hpp"

namespace dsh::detail {

inline constexpr std::size_t block_pixels = 64;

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
    const __m128 one = _mm_set1_ps(1.0f);
    const __m128 zero = _mm_setzero_ps();
    const __m128 scale = _mm_set1_ps(255.0f);
    const float* f = reinterpret_cast<const float*>(src);
    auto one_pixel = [&](std::size_t j) {
      const __m128 x = _mm_max_ps(_mm_min_ps(_mm_loadu_ps(f + 4 * j), one), zero);
      return _mm_cvtps_epi32(_mm_mul_ps(x, scale));
    };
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

// Runs block_fn(const From*, To*) over n pixels in whole blocks; the tail is
// padded with transparent pixels so it takes exactly the same code path.
template <class From, class To, class BlockFn>
inline void for_each_block(const From* src, To* dst, std::size_t n, BlockFn&& block_fn) noexcept {
  std::size_t i = 0;
  for (; i + block_pixels <= n; i += block_pixels) block_fn(src + i, dst + i);
  if (i < n) {
    const std::size_t m = n - i;
    From src_tail[block_pixels] = {};
    To dst_tail[block_pixels] = {};
    std::memcpy(src_tail, src + i, m * sizeof(From));
    std::memcpy(dst_tail, dst + i, m * sizeof(To));
    block_fn(src_tail, dst_tail);
    std::memcpy(dst + i, dst_tail, m * sizeof(To));
  }
}

}  // namespace dsh::detail
