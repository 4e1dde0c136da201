// dsh/validate_pixels.hpp — checks that partial images are valid input.
//
// Compositing assumes premultiplied pixels with 0 <= r, g, b <= a <= 1, all
// finite. These checks name the rank, the pixel, the channel and the value,
// and cost one read of the pixels: rgba32f and rgba8 rows are checked 16 or
// 32 pixels at a time with AVX2 where the CPU has it (asked at run time),
// else four (SSE2), other formats pixel by pixel, and rgba32f on the bits,
// so that the verdict is the same in any floating-point mode. The MPI
// compositor runs them on every frame by default (options.check_pixels), in
// the same row-by-row pass that finds the partial's active bounds
// (checked_active_bounds): one sequential sweep of the partial, which
// measured cheaper than checking inside the frame's later reads
// (docs/benchmarks.md, "The pixel check inside the frame's reads").
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>

#include "dsh/blend.hpp"
#include "dsh/bounds.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/pixel.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
// AVX2 scans where the CPU has AVX2, chosen at run time (GCC and Clang on
// x86), so that a build for any x86-64 gets them; or always, when the build
// targets AVX2 itself.
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
#define DSH_DETAIL_AVX2_SCAN 1
#include <immintrin.h>
#endif

namespace dsh {

namespace detail {

// The checks decide on the bits of an rgba32f channel, never on float
// comparisons, so that their verdict does not depend on the caller's
// floating-point mode: under denormals-are-zero (the engines' flush_guard,
// or a renderer built with -ffast-math) a float comparison reads a negative
// subnormal as -0, which is valid. On the bits, with -0 read as +0, the
// valid channels are 0 ... 0x3F800000 (1.0f) in the integer order, which is
// the value order for them; negative values (sign bit set) and NaN and
// infinities (above 0x7F800000) are all outside it.
inline constexpr std::uint32_t one_bits = 0x3F800000u;
// The channel's bits with -0 as +0.
[[nodiscard]] inline std::uint32_t channel_bits(float c) noexcept {
  const std::uint32_t b = std::bit_cast<std::uint32_t>(c);
  return b == 0x80000000u ? 0u : b;
}

// Throws dsh::error if pixel p (at x, y) is not valid premultiplied input.
template <class Q>
void check_pixel(const Q& q, int x, int y, int rank) {
  static constexpr const char* names[4] = {"r", "g", "b", "a"};
  const rgba32f p = decode(q);
  const float c[4] = {p.r, p.g, p.b, p.a};
  auto field = [&](int ch) { return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ")." + names[ch]; };
  // A channel as stored: rgba8 as its byte, the others as their float value.
  auto text = [&](int ch) {
    if constexpr (std::is_same_v<Q, rgba8>) return std::to_string(unsigned((&q.r)[ch]));
    else return detail::to_text(c[ch]);
  };
  std::uint32_t b[4];
  for (int ch = 0; ch < 4; ++ch) b[ch] = channel_bits(c[ch]);
  for (int ch = 0; ch < 4; ++ch) {
    if ((b[ch] & 0x7F800000u) == 0x7F800000u) throw error(rank, field(ch), text(ch), "not a finite number");
    if (b[ch] & 0x80000000u) throw error(rank, field(ch), text(ch), "negative channel");
  }
  if (b[3] > one_bits) throw error(rank, field(3), text(3), "alpha > 1");
  for (int ch = 0; ch < 3; ++ch)
    if (b[ch] > b[3]) throw error(rank, field(ch), text(ch), "premultiplied channel > alpha " + text(3));
}

// Whether pixel q is valid (check_pixel would not throw).
template <class Q>
[[nodiscard]] bool valid_pixel(const Q& q) noexcept {
  if constexpr (std::is_same_v<Q, rgba8>) {
    return q.r <= q.a && q.g <= q.a && q.b <= q.a;  // bytes: what c / 255 <= a / 255 is, without decoding
  } else {
    const rgba32f p = decode(q);
    const std::uint32_t a = channel_bits(p.a);
    return a <= one_bits && channel_bits(p.r) <= a && channel_bits(p.g) <= a && channel_bits(p.b) <= a;
  }
}

#if defined(DSH_DETAIL_AVX2_SCAN)
// Whether the scans may use AVX2 (asked of the CPU once).
[[nodiscard]] inline bool avx2_scan() noexcept {
#if defined(__AVX2__)
  return true;
#else
  static const bool has = __builtin_cpu_supports("avx2") != 0;
  return has;
#endif
}

// Whether the 16 rgba32f (32 rgba8) pixels from p are all valid: two (eight)
// pixels a 256-bit register. rgba32f, on the bits (channel_bits): -0 made
// +0, then every channel <= 1.0f unsigned (which also rules out negative
// values, NaN and infinities) and each colour channel <= its alpha (signed,
// which is the value order once the first test holds). rgba8: each colour
// byte less its alpha (saturating) is zero.
[[gnu::target("avx2")]] inline bool valid_block_avx2(const rgba32f* p) noexcept {
  const __m256i sign = _mm256_set1_epi32(int(0x80000000u));
  __m256i most = _mm256_setzero_si256(), above = _mm256_setzero_si256();
  const auto* v = reinterpret_cast<const __m256i*>(p);
  for (int k = 0; k < 8; ++k) {
    const __m256i x = _mm256_loadu_si256(v + k);
    const __m256i y = _mm256_andnot_si256(_mm256_cmpeq_epi32(x, sign), x);  // -0 -> +0
    most = _mm256_max_epu32(most, y);
    above = _mm256_or_si256(above, _mm256_cmpgt_epi32(y, _mm256_shuffle_epi32(y, _MM_SHUFFLE(3, 3, 3, 3))));
  }
  const __m256i one = _mm256_set1_epi32(int(one_bits));
  const __m256i out_of_range = _mm256_xor_si256(_mm256_max_epu32(most, one), one);  // not 0 where most > 1.0f
  return _mm256_testz_si256(_mm256_or_si256(out_of_range, above), _mm256_set1_epi32(-1)) != 0;
}
[[gnu::target("avx2")]] inline bool valid_block_avx2(const rgba8* p) noexcept {
  // Each pixel's alpha byte in all four of its bytes (one shuffle), the
  // alpha lane against itself: 0.
  const __m256i alpha = _mm256_setr_epi8(3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15, 3, 3, 3, 3, 7, 7, 7, 7,
                                         11, 11, 11, 11, 15, 15, 15, 15);
  __m256i e = _mm256_setzero_si256();
  const auto* v = reinterpret_cast<const __m256i*>(p);
  for (int k = 0; k < 4; ++k) {
    const __m256i x = _mm256_loadu_si256(v + k);
    e = _mm256_or_si256(e, _mm256_subs_epu8(x, _mm256_shuffle_epi8(x, alpha)));
  }
  return _mm256_testz_si256(e, e) != 0;
}
// Whether every pixel of row[0, n) is valid, n >= the block: blocks, the
// last one overlapping the one before instead of a tail loop.
template <class Q>
[[gnu::target("avx2")]] inline bool all_valid_avx2(const Q* row, int n) noexcept {
  constexpr int block = std::is_same_v<Q, rgba32f> ? 16 : 32;
  for (int i = 0;; i += block) {
    if (!valid_block_avx2(row + (i + block <= n ? i : n - block))) return false;
    if (i + block >= n) return true;
  }
}
#endif

#if defined(__SSE2__)
// Whether the four pixels from p are all valid, as valid_block_avx2 (SSE2
// has neither the unsigned maximum nor the byte shuffle: signed compares
// and shifts instead).
inline bool valid_4_sse2(const rgba32f* p) noexcept {
  const __m128i sign = _mm_set1_epi32(int(0x80000000u)), one = _mm_set1_epi32(int(one_bits)), zero = _mm_setzero_si128();
  __m128i bad = zero;
  const auto* v = reinterpret_cast<const __m128i*>(p);
  for (int k = 0; k < 4; ++k) {
    const __m128i x = _mm_loadu_si128(v + k);
    const __m128i y = _mm_andnot_si128(_mm_cmpeq_epi32(x, sign), x);
    // Signed: negative (sign set) below 0, NaN and infinities above 1.0f.
    bad = _mm_or_si128(bad, _mm_or_si128(_mm_or_si128(_mm_cmpgt_epi32(zero, y), _mm_cmpgt_epi32(y, one)),
                                         _mm_cmpgt_epi32(y, _mm_shuffle_epi32(y, _MM_SHUFFLE(3, 3, 3, 3)))));
  }
  return _mm_movemask_epi8(bad) == 0;
}
inline bool valid_4_sse2(const rgba8* p) noexcept {
  const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  __m128i a = _mm_srli_epi32(v, 24);
  a = _mm_or_si128(a, _mm_slli_epi32(a, 8));
  a = _mm_or_si128(a, _mm_slli_epi32(a, 16));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_subs_epu8(v, a), _mm_setzero_si128())) == 0xFFFF;
}
#endif

// Whether every pixel of row[0, n) is valid (first_invalid(row, n) == n):
// rgba32f and rgba8 rows in blocks of 16 or 32 pixels with AVX2 where the
// CPU has it, else of four (SSE2), the last block overlapping the one
// before, so a row of four pixels or more has no tail loop. The check of a
// row that is read anyway (check_row) asks this first.
template <class Q>
[[nodiscard]] bool row_valid(const Q* row, int n) noexcept {
  if constexpr (std::is_same_v<Q, rgba32f> || std::is_same_v<Q, rgba8>) {
#if defined(DSH_DETAIL_AVX2_SCAN)
    if (n >= (std::is_same_v<Q, rgba32f> ? 16 : 32) && avx2_scan()) return all_valid_avx2(row, n);
#endif
#if defined(__SSE2__)
    if (n >= 4) {
      for (int i = 0;; i += 4) {
        if (!valid_4_sse2(row + (i + 4 <= n ? i : n - 4))) return false;
        if (i + 4 >= n) return true;
      }
    }
#endif
  }
  for (int i = 0; i < n; ++i)
    if (!valid_pixel(row[i])) return false;
  return true;
}

// The first invalid pixel of row[0, n), or n when all are valid: whole
// blocks of row_valid's tests up to the one holding it, then pixel by
// pixel; the same answer as the scalar loop for every input.
template <class Q>
[[nodiscard]] int first_invalid(const Q* row, int n) noexcept {
  int i = 0;
  if constexpr (std::is_same_v<Q, rgba32f> || std::is_same_v<Q, rgba8>) {
#if defined(DSH_DETAIL_AVX2_SCAN)
    constexpr int block = std::is_same_v<Q, rgba32f> ? 16 : 32;
    if (avx2_scan())
      while (i + block <= n && valid_block_avx2(row + i)) i += block;
#endif
#if defined(__SSE2__)
    while (i + 4 <= n && valid_4_sse2(row + i)) i += 4;
#endif
  }
  for (; i < n; ++i)
    if (!valid_pixel(row[i])) return i;
  return n;
}

}  // namespace detail

// Throws check_pixel's error for the first invalid pixel of row y's part
// [x0, x0 + n) (the pixels at row[0, n)), if any: row_valid first, the
// scalar loop only to find which pixel.
template <class Q>
void check_row(const Q* row, int n, int x0, int y, int rank) {
  if (detail::row_valid<Q>(row, n)) return;
  const int bad = detail::first_invalid<Q>(row, n);
  if (bad < n) detail::check_pixel(row[bad], x0 + bad, y, rank);
}

// Throws dsh::error for the first pixel with NaN/Inf, a negative channel,
// alpha > 1, or a colour channel > alpha.
template <class P>
void validate_pixels(image_view<P> v, int rank = -1) {
  using Q = std::remove_const_t<P>;
  const rect b = v.bounds();
  for (int y = b.y0; y < b.y1; ++y) {
    const auto row = v.row(y);
    check_row<Q>(row.data(), int(row.size()), b.x0, y, rank);
  }
}

// active_bounds<Blend>(v) and validate_pixels(v, rank) in one pass, row by
// row: each row is checked in full, then scanned in from both ends for its
// first and last active pixel while it is still in cache (and with
// each_span, active_bounds' each_span called on them there).
template <blend_policy Blend = over_blend, class P, class EachSpan = detail::no_span>
[[nodiscard]] rect checked_active_bounds(image_view<P> v, int rank = -1, EachSpan&& each_span = {}) {
  using Q = std::remove_const_t<P>;
  const int x0 = v.bounds().x0;
  return detail::active_bounds_with<Blend>(
      v, [&](const auto& row, int y) { check_row<Q>(row.data(), int(row.size()), x0, y, rank); }, each_span);
}

// Checks rank q's partial image against the layout: the view covers the
// rank's rect, its pixels are valid, and it has no active pixel outside the
// rect (or outside its tight per-tile rects) — pixels a plan would ignore.
template <blend_policy Blend = over_blend, class P>
void validate_partial(const layout& l, int q, image_view<P> v) {
  using Q = std::remove_const_t<P>;
  const rect& r = l.rects[std::size_t(q)];
  const std::string field = "partials[" + std::to_string(q) + "]";
  if (!v.bounds().contains(r))
    throw error(q, field + ".bounds", to_string(v.bounds()), "does not cover the rank's rect " + to_string(r));
  validate_pixels(v, q);
  const rect b = v.bounds();
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x) {
      if (!Blend::template is_active<Q>(v.at(x, y))) continue;
      bool declared = r.contains(x, y);
      if (declared && l.has_tight()) {
        declared = false;
        for (const tile_rect& tr : l.tight[std::size_t(q)]) declared = declared || tr.bounds.contains(x, y);
      }
      if (!declared)
        throw error(q, field + " pixel (" + std::to_string(x) + "," + std::to_string(y) + ")", "",
                    "active pixel outside the rank's declared rect " + to_string(r) +
                        (l.has_tight() ? " / tight tile rects" : ""));
    }
}

}  // namespace dsh
