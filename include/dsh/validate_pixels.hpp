// dsh/validate_pixels.hpp — checks that partial images are valid input.
//
// Compositing assumes premultiplied pixels with 0 <= r, g, b <= a <= 1, all
// finite. These checks name the rank, the pixel, the channel and the value,
// and cost one read of the pixels: rgba32f and rgba8 rows are checked 16 or
// 32 pixels at a time with AVX2 where the CPU has it (asked at run time),
// else four (SSE2), other formats pixel by pixel. The MPI compositor
// runs them on every frame by default (options.check_pixels), in the same
// row-by-row pass that finds the partial's active bounds
// (checked_active_bounds).
#pragma once

#include <cmath>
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
  for (int ch = 0; ch < 4; ++ch) {
    if (!std::isfinite(c[ch])) throw error(rank, field(ch), text(ch), "not a finite number");
    if (c[ch] < 0) throw error(rank, field(ch), text(ch), "negative channel");
  }
  if (p.a > 1) throw error(rank, field(3), text(3), "alpha > 1");
  for (int ch = 0; ch < 3; ++ch)
    if (c[ch] > p.a) throw error(rank, field(ch), text(ch), "premultiplied channel > alpha " + text(3));
}

// Whether pixel q is valid (check_pixel would not throw).
template <class Q>
[[nodiscard]] bool valid_pixel(const Q& q) noexcept {
  const rgba32f p = decode(q);
  // Every comparison is false for NaN; an infinite channel fails one of them.
  return p.a >= 0 && p.a <= 1 && p.r >= 0 && p.r <= p.a && p.g >= 0 && p.g <= p.a && p.b >= 0 && p.b <= p.a;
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

// How many leading pixels of row[0, n) are valid, counted in whole blocks
// of 16 (rgba32f) or 32 (rgba8) pixels: the block holding the first invalid
// pixel is left to the loops of first_invalid, which find that pixel. Two
// rgba32f pixels or eight rgba8 pixels per 256-bit register, else the same
// tests as the SSE2 loops below.
[[gnu::target("avx2")]] inline int valid_blocks_avx2(const rgba32f* row, int n) noexcept {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    const float* f = &row[i].r;
    __m256 all = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
    for (int k = 0; k < 8; ++k) {
      const __m256 v = _mm256_loadu_ps(f + 8 * k);
      const __m256 a = _mm256_permute_ps(v, _MM_SHUFFLE(3, 3, 3, 3));  // each pixel's alpha, in its 128-bit lane
      // 0 <= c, c <= a (for alpha: false only for NaN), a <= 1; NaN fails all (ordered compares).
      all = _mm256_and_ps(all, _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(v, zero, _CMP_GE_OQ), _mm256_cmp_ps(v, a, _CMP_LE_OQ)),
                                             _mm256_cmp_ps(a, one, _CMP_LE_OQ)));
    }
    if (_mm256_movemask_ps(all) != 0xFF) break;
  }
  return i;
}
[[gnu::target("avx2")]] inline int valid_blocks_avx2(const rgba8* row, int n) noexcept {
  const __m256i zero = _mm256_setzero_si256();
  int i = 0;
  for (; i + 32 <= n; i += 32) {
    __m256i e = zero;
    for (int k = 0; k < 4; ++k) {
      // r, g, b <= a: each byte less its pixel's alpha (saturating) is zero.
      const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + i + 8 * k));
      __m256i a = _mm256_srli_epi32(v, 24);
      a = _mm256_or_si256(a, _mm256_slli_epi32(a, 8));
      a = _mm256_or_si256(a, _mm256_slli_epi32(a, 16));
      e = _mm256_or_si256(e, _mm256_subs_epu8(v, a));
    }
    if (_mm256_movemask_epi8(_mm256_cmpeq_epi8(e, zero)) != -1) break;
  }
  return i;
}
#endif

// The first invalid pixel of row[0, n), or n when all are valid. rgba32f and
// rgba8 rows go sixteen or thirty-two pixels at a time with AVX2 where the
// CPU has it, then four at a time (SSE2); the same answer as the scalar loop
// for every input.
template <class Q>
[[nodiscard]] int first_invalid(const Q* row, int n) noexcept {
  int i = 0;
#if defined(DSH_DETAIL_AVX2_SCAN)
  if constexpr (std::is_same_v<Q, rgba32f> || std::is_same_v<Q, rgba8>) {
    if (avx2_scan()) i = valid_blocks_avx2(row, n);
  }
#endif
#if defined(__SSE2__)
  if constexpr (std::is_same_v<Q, rgba32f>) {
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    auto ok = [&](const float* f) {
      const __m128 v = _mm_loadu_ps(f);
      const __m128 a = _mm_shuffle_ps(v, v, _MM_SHUFFLE(3, 3, 3, 3));
      // 0 <= c, c <= a (a <= a for alpha: false only for NaN), a <= 1.
      return _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(v, zero), _mm_cmple_ps(v, a)), _mm_cmple_ps(a, one));
    };
    for (; i + 8 <= n; i += 8) {  // eight pixels a step, their verdicts AND-ed into one test
      const float* f = &row[i].r;
      const __m128 all = _mm_and_ps(_mm_and_ps(_mm_and_ps(ok(f), ok(f + 4)), _mm_and_ps(ok(f + 8), ok(f + 12))),
                                    _mm_and_ps(_mm_and_ps(ok(f + 16), ok(f + 20)), _mm_and_ps(ok(f + 24), ok(f + 28))));
      if (_mm_movemask_ps(all) != 0xF) break;  // the loops below find which
    }
    for (; i + 4 <= n; i += 4) {
      const float* f = &row[i].r;
      const __m128 all = _mm_and_ps(_mm_and_ps(ok(f), ok(f + 4)), _mm_and_ps(ok(f + 8), ok(f + 12)));
      if (_mm_movemask_ps(all) != 0xF) break;
    }
  } else if constexpr (std::is_same_v<Q, rgba8>) {
    // r, g, b <= a: each byte less its pixel's alpha (saturating) is zero;
    // sixteen pixels a step, their excesses OR-ed into one test.
    const __m128i zero = _mm_setzero_si128();
    auto excess = [](const rgba8* p) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      __m128i a = _mm_srli_epi32(v, 24);
      a = _mm_or_si128(a, _mm_slli_epi32(a, 8));
      a = _mm_or_si128(a, _mm_slli_epi32(a, 16));
      return _mm_subs_epu8(v, a);
    };
    for (; i + 16 <= n; i += 16) {
      const __m128i e = _mm_or_si128(_mm_or_si128(excess(row + i), excess(row + i + 4)),
                                     _mm_or_si128(excess(row + i + 8), excess(row + i + 12)));
      if (_mm_movemask_epi8(_mm_cmpeq_epi8(e, zero)) != 0xFFFF) break;
    }
    for (; i + 4 <= n; i += 4)
      if (_mm_movemask_epi8(_mm_cmpeq_epi8(excess(row + i), zero)) != 0xFFFF) break;
  }
#endif
  for (; i < n; ++i)
    if (!valid_pixel(row[i])) return i;
  return n;
}

}  // namespace detail

// Throws dsh::error for the first pixel with NaN/Inf, a negative channel,
// alpha > 1, or a colour channel > alpha.
template <class P>
void validate_pixels(image_view<P> v, int rank = -1) {
  using Q = std::remove_const_t<P>;
  const rect b = v.bounds();
  for (int y = b.y0; y < b.y1; ++y) {
    const auto row = v.row(y);
    const int bad = detail::first_invalid<Q>(row.data(), int(row.size()));
    if (bad < int(row.size())) detail::check_pixel(row[std::size_t(bad)], b.x0 + bad, y, rank);
  }
}

// active_bounds<Blend>(v) and validate_pixels(v, rank) in one pass, row by
// row: each row is checked in full, then scanned in from both ends for its
// first and last active pixel while it is still in cache.
template <blend_policy Blend = over_blend, class P>
[[nodiscard]] rect checked_active_bounds(image_view<P> v, int rank = -1) {
  using Q = std::remove_const_t<P>;
  const int x0 = v.bounds().x0;
  return detail::active_bounds_with<Blend>(v, [&](const auto& row, int y) {
    const int count = int(row.size());
    const int bad = detail::first_invalid<Q>(row.data(), count);
    if (bad < count) detail::check_pixel(row[std::size_t(bad)], x0 + bad, y, rank);
  });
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
