// dsh/zbuffer.hpp — the z-buffer operator: of two colour + depth pixels
// (dsh/depth_pixel.hpp), the nearer one wins.
//
// The rule orders pixels by their bits alone, so that the operator is
// commutative and associative bit for bit and no visibility order (or
// origin rank) is needed — any pairing of the ranks composites the same
// image:
//   1. the smaller depth wins (depth_order_bits: the floats' order, with
//      -0.0 before +0.0);
//   2. at equal depth, the larger colour wins, compared as the tuple of the
//      channels' bit patterns (r, then g, then b; for rgb8z32f then the zero
//      byte), which for valid non-negative colours is their numeric order:
//      the brighter red, then green, then blue.
// Two pixels equal under both rules are the same bits, so the winner is
// unique. The far pixel (colour 0, z = 1) loses to every other valid pixel:
// it is the identity. Any other pixel is active, including a coloured one at
// z = 1 exactly (it beats the far pixel, so dropping it would change the
// image).
//
// zbuffer_blend is a blend policy (dsh/blend.hpp) for depth formats, which
// the engines run as they run over_blend (serial::run<P, P, P, zbuffer_blend>,
// mpi::exchange<P, P, zbuffer_blend>); ordered = false says that a schedule
// for it may pair any ranks (validate()'s unordered rule). Its span kernels
// (zmin_into) run four rgb8z32f or rgbz32f pixels at a time with SSE2, the
// rule's bit comparisons as signed integer compares, with the scalar rule's
// bits (tests/unit/test_zbuffer.cpp compares them on the hard cases).
#pragma once

#include <cstddef>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>

#include "dsh/blend.hpp"
#include "dsh/depth_pixel.hpp"

namespace dsh {

// Whether a wins over b under the z-buffer's rule (false when a == b).
template <depth_pixel_format P>
[[nodiscard]] constexpr bool nearer(const P& a, const P& b) noexcept {
  const std::uint32_t za = depth_order_bits(a.z), zb = depth_order_bits(b.z);
  if (za != zb) return za < zb;
  return depth_traits<P>::colour_bits(a) > depth_traits<P>::colour_bits(b);
}

// The winner of a and b.
template <depth_pixel_format P>
[[nodiscard]] constexpr P zmin(const P& a, const P& b) noexcept {
  return nearer(b, a) ? b : a;
}

namespace detail {

#if defined(__SSE2__)
// The z rule's keys as signed 32-bit lanes: a float's depth_order_bits and
// an unsigned colour key, each xor 2^31, compare as signed integers in the
// order the scalar rule compares them unsigned.
inline __m128i signed_depth_key(__m128i z) noexcept {
  const __m128i negative = _mm_srai_epi32(z, 31);  // all ones where the sign bit is set
  return _mm_xor_si128(z, _mm_and_si128(negative, _mm_set1_epi32(0x7fffffff)));
}
inline __m128i signed_unsigned_key(__m128i u) noexcept { return _mm_xor_si128(u, _mm_set1_epi32(int(0x80000000u))); }
// a > b or (a == b and then), lane by lane.
inline __m128i greater_or_tied(__m128i a, __m128i b, __m128i then) noexcept {
  return _mm_or_si128(_mm_cmpgt_epi32(a, b), _mm_and_si128(_mm_cmpeq_epi32(a, b), then));
}
#endif

}  // namespace detail

// dst[i] = zmin(src[i], dst[i]) for i < n.
template <depth_pixel_format P>
void zmin_into(const P* src, P* dst, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(__SSE2__)
  if constexpr (std::is_same_v<P, rgb8z32f>) {
    // Four pixels: lanes [c0 z0 c1 z1] [c2 z2 c3 z3]; the colour key is
    // the bytes r g b unused as one big-endian number (colour_bits).
    auto keys = [](__m128i lo, __m128i hi, __m128i& z, __m128i& c) {
      z = _mm_castps_si128(_mm_shuffle_ps(_mm_castsi128_ps(lo), _mm_castsi128_ps(hi), _MM_SHUFFLE(3, 1, 3, 1)));
      const __m128i w = _mm_castps_si128(_mm_shuffle_ps(_mm_castsi128_ps(lo), _mm_castsi128_ps(hi), _MM_SHUFFLE(2, 0, 2, 0)));
      const __m128i bytes = _mm_set1_epi32(0xff);
      const __m128i swapped = _mm_or_si128(
          _mm_or_si128(_mm_slli_epi32(_mm_and_si128(w, bytes), 24), _mm_slli_epi32(_mm_and_si128(_mm_srli_epi32(w, 8), bytes), 16)),
          _mm_or_si128(_mm_slli_epi32(_mm_and_si128(_mm_srli_epi32(w, 16), bytes), 8), _mm_srli_epi32(w, 24)));
      z = detail::signed_depth_key(z);
      c = detail::signed_unsigned_key(swapped);
    };
    for (; i + 4 <= n; i += 4) {
      const __m128i s0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i));
      const __m128i s1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i + 2));
      const __m128i d0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(dst + i));
      const __m128i d1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(dst + i + 2));
      __m128i sz, sc, dz, dc;
      keys(s0, s1, sz, sc);
      keys(d0, d1, dz, dc);
      // src wins: its depth smaller, or equal and its colour larger.
      const __m128i wins = detail::greater_or_tied(dz, sz, _mm_cmpgt_epi32(sc, dc));
      const __m128i w0 = _mm_unpacklo_epi32(wins, wins), w1 = _mm_unpackhi_epi32(wins, wins);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i), _mm_or_si128(_mm_and_si128(w0, s0), _mm_andnot_si128(w0, d0)));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i + 2), _mm_or_si128(_mm_and_si128(w1, s1), _mm_andnot_si128(w1, d1)));
    }
  } else if constexpr (std::is_same_v<P, rgbz32f>) {
    // Four pixels transposed to lanes r, g, b, z; the colour compared as
    // the tuple of the channels' bits, r first.
    for (; i + 4 <= n; i += 4) {
      __m128 s[4], d[4];
      for (int k = 0; k < 4; ++k) {
        s[k] = _mm_loadu_ps(&src[i + std::size_t(k)].r);
        d[k] = _mm_loadu_ps(&dst[i + std::size_t(k)].r);
      }
      __m128 sr = s[0], sg = s[1], sb = s[2], sz = s[3], dr = d[0], dg = d[1], db = d[2], dz = d[3];
      _MM_TRANSPOSE4_PS(sr, sg, sb, sz);
      _MM_TRANSPOSE4_PS(dr, dg, db, dz);
      auto key = [](__m128 v) { return detail::signed_unsigned_key(_mm_castps_si128(v)); };
      const __m128i colour_wins = detail::greater_or_tied(
          key(sr), key(dr), detail::greater_or_tied(key(sg), key(dg), _mm_cmpgt_epi32(key(sb), key(db))));
      const __m128i wins = detail::greater_or_tied(detail::signed_depth_key(_mm_castps_si128(dz)),
                                                   detail::signed_depth_key(_mm_castps_si128(sz)), colour_wins);
      const __m128i lane[4] = {_mm_shuffle_epi32(wins, 0x00), _mm_shuffle_epi32(wins, 0x55), _mm_shuffle_epi32(wins, 0xAA),
                               _mm_shuffle_epi32(wins, 0xFF)};
      for (int k = 0; k < 4; ++k) {
        const __m128i sv = _mm_castps_si128(s[k]), dv = _mm_castps_si128(d[k]);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(&dst[i + std::size_t(k)].r),
                         _mm_or_si128(_mm_and_si128(lane[k], sv), _mm_andnot_si128(lane[k], dv)));
      }
    }
  }
#endif
  for (; i < n; ++i)
    if (nearer(src[i], dst[i])) dst[i] = src[i];
}

struct zbuffer_blend {
  static constexpr std::string_view name = "zbuffer";
  static constexpr bool ordered = false;  // commutative: any pairing is valid

  template <depth_pixel_format P>
  [[nodiscard]] static bool is_identity(const P& p) noexcept {
    static constexpr P far = far_pixel<P>();
    return std::memcmp(&p, &far, sizeof(P)) == 0;
  }

  template <depth_pixel_format P>
  [[nodiscard]] static bool is_active(const P& p) noexcept {
    return !is_identity(p);
  }

  template <depth_pixel_format P>
  [[nodiscard]] static constexpr P identity() noexcept {
    return far_pixel<P>();
  }

  // back[i] = zmin(front[i], back[i]); front and back have the same length
  // (the operator is commutative, so the two members differ only in the
  // span written).
  template <depth_pixel_format Front, depth_pixel_format Back = Front>
    requires std::is_same_v<Front, Back>
  static void into_back(std::span<const Front> front, std::span<Back> back) noexcept {
    zmin_into(front.data(), back.data(), back.size() < front.size() ? back.size() : front.size());
  }

  template <depth_pixel_format Front, depth_pixel_format Back = Front>
    requires std::is_same_v<Front, Back>
  static void into_front(std::span<Front> front, std::span<const Back> back) noexcept {
    zmin_into(back.data(), front.data(), back.size() < front.size() ? back.size() : front.size());
  }
};

static_assert(blend_policy<zbuffer_blend> && !ordered_blend_v<zbuffer_blend>);

}  // namespace dsh
