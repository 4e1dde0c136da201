// dsh/bounds.hpp — tight bounds of the active pixels of a view (the blend
// policy's is_active: alpha > 0 for over_blend, not the far pixel for
// zbuffer_blend).
//
// A renderer calls these on its partial image to fill a layout: the global
// bounding rect, and optionally one tight rect per tile (the DSH paper's
// B_q^d), which lets planners skip the transparent parts of each tile.
#pragma once

#include <algorithm>
#include <bit>
#include <climits>
#include <type_traits>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/depth_pixel.hpp"
#include "dsh/image.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"
#include "dsh/tiling.hpp"
#include "dsh/zbuffer.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dsh {

namespace detail {
#if defined(__SSE2__)
// Bit k set where pixel k of p[0, 4) has alpha > 0 (false for NaN).
inline unsigned positive_alphas(const rgba32f* p) noexcept {
  const float* f = &p[0].r;
  const __m128 a01 = _mm_shuffle_ps(_mm_loadu_ps(f), _mm_loadu_ps(f + 4), _MM_SHUFFLE(3, 3, 3, 3));
  const __m128 a23 = _mm_shuffle_ps(_mm_loadu_ps(f + 8), _mm_loadu_ps(f + 12), _MM_SHUFFLE(3, 3, 3, 3));
  const __m128 a = _mm_shuffle_ps(a01, a23, _MM_SHUFFLE(2, 0, 2, 0));
  return unsigned(_mm_movemask_ps(_mm_cmpgt_ps(a, _mm_setzero_ps())));
}

// The z-buffer's far pixel (colour 0, z = 1.0f) in 16 bytes: two rgb8z32f
// (lanes colour, z, colour, z) or one rgbz32f (r, g, b, z). A pixel is
// active where any of its 32-bit lanes differs (is_identity compares bytes).
template <class Q>
inline constexpr bool far_vector_format_v = std::is_same_v<Q, rgb8z32f> || std::is_same_v<Q, rgbz32f>;
template <class Q>
inline constexpr int far_lanes_v = int(sizeof(Q)) / 4;  // lanes (bits below) per pixel
// 16 lanes (four vectors) from p on: bit k = lane k differs from the far pixel's.
template <class Q>
inline unsigned differs_from_far_16(const Q* p) noexcept {
  const __m128i far = std::is_same_v<Q, rgb8z32f> ? _mm_set_epi32(0x3F800000, 0, 0x3F800000, 0)
                                                  : _mm_set_epi32(0x3F800000, 0, 0, 0);
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  auto lanes = [&](int at) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + at));
    return ~unsigned(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(v, far)))) & 0xFu;
  };
  return lanes(0) | lanes(16) << 4 | lanes(32) << 8 | lanes(48) << 12;
}
#endif

// The first active pixel of row[0, n) (n: none) and the last (-1: none).
// With over_blend, rgba8 and rgba32f rows are scanned four pixels at a time
// (SSE2: alpha bytes against zero, alphas > 0.0f, which is false for NaN as
// is_active is); the same answer as the scalar loop for every input.
template <blend_policy Blend, class Q>
[[nodiscard]] int first_active(const Q* row, int n) noexcept {
  int i = 0;
#if defined(__SSE2__)
  if constexpr (std::is_same_v<Blend, over_blend> && std::is_same_v<Q, rgba8>) {
    const __m128i zero = _mm_setzero_si128();
    for (; i + 4 <= n; i += 4) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + i));
      const unsigned alive = ~unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(v, zero))) & 0x8888u;
      if (alive) return i + std::countr_zero(alive) / 4;
    }
  } else if constexpr (std::is_same_v<Blend, over_blend> && std::is_same_v<Q, rgba32f>) {
    for (; i + 4 <= n; i += 4) {
      const unsigned alive = positive_alphas(row + i);
      if (alive) return i + std::countr_zero(alive);
    }
  } else if constexpr (std::is_same_v<Blend, zbuffer_blend> && far_vector_format_v<Q>) {
    constexpr int per = 16 / far_lanes_v<Q>;  // pixels per four vectors
    for (; i + per <= n; i += per) {
      const unsigned alive = differs_from_far_16(row + i);
      if (alive) return i + std::countr_zero(alive) / far_lanes_v<Q>;
    }
  }
#endif
  for (; i < n; ++i)
    if (Blend::template is_active<Q>(row[i])) return i;
  return n;
}
template <blend_policy Blend, class Q>
[[nodiscard]] int last_active(const Q* row, int n) noexcept {
  int i = n;
#if defined(__SSE2__)
  if constexpr (std::is_same_v<Blend, over_blend> && std::is_same_v<Q, rgba8>) {
    const __m128i zero = _mm_setzero_si128();
    for (; i >= 4; i -= 4) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + i - 4));
      const unsigned alive = ~unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(v, zero))) & 0x8888u;
      if (alive) return i - 4 + (31 - std::countl_zero(alive)) / 4;
    }
  } else if constexpr (std::is_same_v<Blend, over_blend> && std::is_same_v<Q, rgba32f>) {
    for (; i >= 4; i -= 4) {
      const unsigned alive = positive_alphas(row + i - 4);
      if (alive) return i - 4 + (31 - std::countl_zero(alive));
    }
  } else if constexpr (std::is_same_v<Blend, zbuffer_blend> && far_vector_format_v<Q>) {
    constexpr int per = 16 / far_lanes_v<Q>;
    for (; i >= per; i -= per) {
      const unsigned alive = differs_from_far_16(row + i - per);
      if (alive) return i - per + (31 - std::countl_zero(alive)) / far_lanes_v<Q>;
    }
  }
#endif
  while (i-- > 0)
    if (Blend::template is_active<Q>(row[i])) return i;
  return -1;
}
}  // namespace detail

namespace detail {
// Does nothing: active_bounds_with's default each_span.
struct no_span {
  template <class Span>
  void operator()(int, int, Span) const noexcept {}
};

// active_bounds, calling each_row(row, y) on every row before scanning it
// (dsh/validate_pixels.hpp's checked_active_bounds checks it there), and
// each_span(y, x, pixels) on every row with an active pixel, pixels being
// the row from its first active pixel (at column x) to its last, while the
// row is still in cache (the compositor rounds float partials there).
template <blend_policy Blend, class P, class EachRow, class EachSpan = no_span>
[[nodiscard]] rect active_bounds_with(image_view<P> v, EachRow&& each_row, EachSpan&& each_span = {}) {
  using Q = std::remove_const_t<P>;
  const rect b = v.bounds();
  int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;
  for (int y = b.y0; y < b.y1; ++y) {
    const auto row = v.row(y);
    each_row(row, y);
    const int count = int(row.size());
    const int first = detail::first_active<Blend, Q>(row.data(), count);
    if (first == count) continue;
    const int last = first + detail::last_active<Blend, Q>(row.data() + first, count - first);
    each_span(y, b.x0 + first, row.subspan(std::size_t(first), std::size_t(last - first + 1)));
    x0 = std::min(x0, b.x0 + first);
    x1 = std::max(x1, b.x0 + last + 1);
    y0 = std::min(y0, y);
    y1 = y + 1;
  }
  return x0 == INT_MAX ? rect{} : rect{x0, y0, x1, y1};
}
}  // namespace detail

// The smallest rect holding every active pixel of v (empty if none); with
// each_span, each_span(y, x, pixels) on each row's first-to-last active
// pixels (detail::active_bounds_with) as they are found.
template <blend_policy Blend = over_blend, class P, class EachSpan = detail::no_span>
[[nodiscard]] rect active_bounds(image_view<P> v, EachSpan&& each_span = {}) {
  return detail::active_bounds_with<Blend>(v, [](const auto&, int) {}, each_span);
}

// Tight active bounds of v within each tile of t that it touches, as
// (tile, rect) pairs in ascending tile order, non-empty ones only — the form
// layout::tight takes. v's bounds must lie on t's screen.
template <blend_policy Blend = over_blend, class P>
[[nodiscard]] std::vector<tile_rect> active_bounds_per_tile(image_view<P> v, const tiling& t) {
  using Q = std::remove_const_t<P>;
  const rect b = intersect(v.bounds(), t.screen());
  std::vector<tile_rect> out;
  if (b.empty()) return out;
  const tile_range tr = t.overlapping(b);
  const int columns = tr.i1 - tr.i0;
  std::vector<rect> acc(std::size_t(columns) * std::size_t(tr.j1 - tr.j0));
  for (int y = b.y0; y < b.y1; ++y) {
    const int j = t.row_of(y) - tr.j0;
    for (int i = 0; i < columns; ++i) {
      // This row's part of tile column i: only the first and the last active
      // pixel matter, so scan in from both ends.
      const int x0 = std::max(b.x0, t.column_edge(tr.i0 + i)), x1 = std::min(b.x1, t.column_edge(tr.i0 + i + 1));
      const auto seg = v.row(y, x0, x1);
      const int count = int(seg.size());
      const int first = detail::first_active<Blend, Q>(seg.data(), count);
      if (first == count) continue;
      const int last = first + detail::last_active<Blend, Q>(seg.data() + first, count - first);
      rect& r = acc[std::size_t(j * columns + i)];
      const rect hit{x0 + first, y, x0 + last + 1, y + 1};
      r = unite(r, hit);
    }
  }
  for (int j = 0; j < tr.j1 - tr.j0; ++j)
    for (int i = 0; i < columns; ++i) {
      const rect& r = acc[std::size_t(j * columns + i)];
      if (!r.empty()) out.push_back(tile_rect{t.index(tr.i0 + i, tr.j0 + j), r});
    }
  return out;
}

}  // namespace dsh
