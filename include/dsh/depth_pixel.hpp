// dsh/depth_pixel.hpp — colour + depth pixel formats, for opaque geometry
// composited by depth (dsh/zbuffer.hpp) instead of blended in visibility order.
//
// A depth-composited scene needs colour and depth, not alpha ("model only
// what a scene needs"): a pixel is an rgb colour and a 32-bit float depth z
// in [0, 1], 0 nearest, 1 the far plane (OpenGL's window depth range). The
// far pixel — colour all zero, z = 1 — is where no geometry was drawn; it is
// the z-buffer's identity and what buffers start from.
//
//   rgbz32f   float r, g, b, z              16 bytes (an exact shaded colour)
//   rgb8z32f  8-bit r, g, b, a zero byte, float z   8 bytes (a GL readback:
//             colour bytes as drawn, depth as GL_FLOAT)
//   rgb8z24   8-bit r, g, b, depth as 24-bit fixed point (depth24)   6 bytes:
//             rgb8z32f's wire and working format when depth may be rounded
//             to 2^24 - 1 steps, as GL's DEPTH_COMPONENT24 (a quarter fewer
//             bytes; dsh::mpi::zbuffer_compositor<rgb8z32f, rgb8z24>). Float
//             colour has no 24-bit twin: rgb32f + 24-bit depth would save 1
//             of 16 bytes and need unaligned floats.
//
// Valid input: z finite and 0 <= z <= 1 (-0.0 included: it orders before
// +0.0), float colour finite and >= 0 (not clamped to 1: HDR shading is
// allowed), rgb8z32f's fourth byte 0. check_depth_pixel() names the first
// field that is not.
//
// A depth format is a type P with a member float z and three colour
// channels r, g, b, plus a specialization of depth_traits<P>; the pixel's
// every byte is one of them (no padding the compiler adds), so that the
// z-buffer's rule can order pixels by their bits alone.
#pragma once

#include <bit>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

#include "dsh/error.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dsh {

struct rgbz32f {
  float r = 0, g = 0, b = 0, z = 1;
  friend constexpr bool operator==(const rgbz32f&, const rgbz32f&) = default;
};

struct rgb8z32f {
  std::uint8_t r = 0, g = 0, b = 0;
  std::uint8_t unused = 0;  // always 0 (checked): keeps z 4-byte aligned
  float z = 1;
  friend constexpr bool operator==(const rgb8z32f&, const rgb8z32f&) = default;
};

// Depth as 24-bit unsigned fixed point, OpenGL's DEPTH_COMPONENT24: z in
// [0, 1] is stored as q = round(z * (2^24 - 1)) (to nearest, ties up; done
// exactly, in double), and reads back as q / (2^24 - 1) computed in double,
// rounded to float.
// Distinct q read back as distinct floats in q's order, and quantize() of
// what q reads back is q again (tests/unit/test_zbuffer.cpp checks every q),
// so a pixel quantized once does not move when it is read and quantized
// again. Three bytes, q's least significant first; the default is the far
// plane (q = 2^24 - 1).
struct depth24 {
  std::uint8_t q0 = 0xff, q1 = 0xff, q2 = 0xff;
  static constexpr std::uint32_t max = 0xffffffu;

  [[nodiscard]] constexpr std::uint32_t q() const noexcept {
    return std::uint32_t(q0) | std::uint32_t(q1) << 8 | std::uint32_t(q2) << 16;
  }
  [[nodiscard]] static constexpr depth24 from_q(std::uint32_t q) noexcept {
    return {std::uint8_t(q & 0xff), std::uint8_t(q >> 8 & 0xff), std::uint8_t(q >> 16 & 0xff)};
  }
  // z rounded to the nearest step; z <= 0 (and NaN, which checked input has
  // not) gives 0, z >= 1 gives max. Without branches on the data; in float,
  // exactly: z (2^24 - 1) = y - z with y = z 2^24 (exact), y = Y + f (Y its
  // whole part, f = y - Y exact), so q = Y + 1 where f - z >= 1/2, Y - 1
  // where f - z < -1/2, else Y, and both tests are exact in float (Sterbenz:
  // f - 1/2 is exact for f >= 1/4, z - 1/2 for z >= 1/4, and below that the
  // test is false either way). Equal to rounding the exact product for every
  // float in [0, 1] (checked against double arithmetic, all 1,065,353,217 of
  // them, when this was written; tests/unit/test_zbuffer.cpp checks a
  // sample). quantize_depths() does the same four lanes at a time.
  [[nodiscard]] static constexpr std::uint32_t quantize_bits(float z) noexcept {
    const float c = z > 0.0f ? (z < 1.0f ? z : 1.0f) : 0.0f;
    const float y = c * 16777216.0f;
    const std::int32_t whole = std::int32_t(y);
    const float f = y - float(whole);
    return std::uint32_t(whole + (f - 0.5f >= c ? 1 : 0) - (c - 0.5f > f ? 1 : 0));
  }
  [[nodiscard]] static constexpr depth24 quantize(float z) noexcept { return from_q(quantize_bits(z)); }
  // q / (2^24 - 1) rounded to float, through a multiplication by the
  // reciprocal (the same float as the double division for every q: tested).
  constexpr operator float() const noexcept { return float(double(q()) * (1.0 / double(max))); }
  friend constexpr bool operator==(const depth24&, const depth24&) = default;
};

struct rgb8z24 {
  std::uint8_t r = 0, g = 0, b = 0;
  depth24 z{};
  friend constexpr bool operator==(const rgb8z24&, const rgb8z24&) = default;
};
static_assert(sizeof(rgb8z24) == 6);

template <class P>
struct depth_traits;  // specialize for each depth format

template <>
struct depth_traits<rgbz32f> {
  using channel_type = float;
  static constexpr std::string_view name = "rgbz32f";
  [[nodiscard]] static constexpr float decode(float c) noexcept { return c; }
  // The colour channels' bits in comparison order: r first, as one number
  // whose larger value is the larger (r, g, b) bit tuple.
  struct colour_key {
    std::uint32_t r, g, b;
    friend constexpr auto operator<=>(const colour_key&, const colour_key&) = default;
  };
  [[nodiscard]] static constexpr colour_key colour_bits(const rgbz32f& p) noexcept {
    return {std::bit_cast<std::uint32_t>(p.r), std::bit_cast<std::uint32_t>(p.g), std::bit_cast<std::uint32_t>(p.b)};
  }
};

// 8-bit colour channels, read as c / 255 (the two rgb8 formats' traits).
struct rgb8_channels {
  using channel_type = std::uint8_t;
  [[nodiscard]] static constexpr float decode(std::uint8_t c) noexcept { return float(c) / 255.0f; }
  using colour_key = std::uint32_t;
};

template <>
struct depth_traits<rgb8z32f> : rgb8_channels {
  static constexpr std::string_view name = "rgb8z32f";
  [[nodiscard]] static constexpr colour_key colour_bits(const rgb8z32f& p) noexcept {
    return std::uint32_t(p.r) << 24 | std::uint32_t(p.g) << 16 | std::uint32_t(p.b) << 8 | p.unused;
  }
};

template <>
struct depth_traits<rgb8z24> : rgb8_channels {
  static constexpr std::string_view name = "rgb8z24";
  [[nodiscard]] static constexpr colour_key colour_bits(const rgb8z24& p) noexcept {
    return std::uint32_t(p.r) << 16 | std::uint32_t(p.g) << 8 | std::uint32_t(p.b);
  }
};

// A colour + depth format (the built-in three, or a user's with its traits).
template <class P>
concept depth_pixel_format =
    std::is_trivially_copyable_v<P> && std::is_standard_layout_v<P> &&
    requires(const P& p, typename depth_traits<P>::channel_type c) {
      { p.z } -> std::convertible_to<float>;
      { p.r } -> std::convertible_to<typename depth_traits<P>::channel_type>;
      { p.g } -> std::convertible_to<typename depth_traits<P>::channel_type>;
      { p.b } -> std::convertible_to<typename depth_traits<P>::channel_type>;
      { depth_traits<P>::name } -> std::convertible_to<std::string_view>;
      { depth_traits<P>::decode(c) } -> std::same_as<float>;
      { depth_traits<P>::colour_bits(p) } -> std::same_as<typename depth_traits<P>::colour_key>;
    };

// Where nothing was drawn: colour zero, z = 1 (the z-buffer's identity).
template <depth_pixel_format P>
[[nodiscard]] constexpr P far_pixel() noexcept {
  return P{};
}

// z's bits mapped to an unsigned number in the order of the floats:
// -0.0 before +0.0, and a total order on every bit pattern (NaNs sort at
// the ends, although valid input has none).
[[nodiscard]] constexpr std::uint32_t depth_order_bits(float z) noexcept {
  const std::uint32_t u = std::bit_cast<std::uint32_t>(z);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

// A 24-bit depth's order: q itself (the order of the floats it reads back as).
[[nodiscard]] constexpr std::uint32_t depth_order_bits(const depth24& z) noexcept { return z.q(); }

// Whether the engines may convert From to To (besides a format to itself):
// rgb8z32f to its 24-bit-depth twin rgb8z24 (depth quantized) and back.
template <class To, class From>
inline constexpr bool depth_convertible_v = false;
template <>
inline constexpr bool depth_convertible_v<rgb8z24, rgb8z32f> = true;
template <>
inline constexpr bool depth_convertible_v<rgb8z32f, rgb8z24> = true;

// p in format To: the colour bytes as they are, depth quantized (to rgb8z24)
// or read back (to rgb8z32f). The far pixel converts to the far pixel.
template <class To, class From>
  requires depth_convertible_v<To, From>
[[nodiscard]] constexpr To depth_cast(const From& p) noexcept {
  if constexpr (std::is_same_v<To, rgb8z24>) {
    return rgb8z24{p.r, p.g, p.b, depth24::quantize(p.z)};
  } else {
    return rgb8z32f{p.r, p.g, p.b, 0, float(p.z)};
  }
}

// dst[i] = depth_cast<rgb8z24>(src[i]) for i < n, the same bits: with SSE2
// the depths of four pixels are quantized at a time (depth24::quantize_bits'
// float steps on four lanes), the six-byte pixels then written one by one.
inline void quantize_depths(const rgb8z32f* src, rgb8z24* dst, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f),
               scale = _mm_set1_ps(16777216.0f);
  for (; i + 4 <= n; i += 4) {
    const __m128 a = _mm_loadu_ps(reinterpret_cast<const float*>(src + i));      // c0 z0 c1 z1
    const __m128 b = _mm_loadu_ps(reinterpret_cast<const float*>(src + i + 2));  // c2 z2 c3 z3
    const __m128 z = _mm_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1));
    const __m128i colour = _mm_castps_si128(_mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
    const __m128 c = _mm_and_ps(_mm_cmpgt_ps(z, zero), _mm_min_ps(z, one));  // NaN: 0, as the scalar
    const __m128 y = _mm_mul_ps(c, scale);
    const __m128i whole = _mm_cvttps_epi32(y);
    const __m128 f = _mm_sub_ps(y, _mm_cvtepi32_ps(whole));
    const __m128i up = _mm_castps_si128(_mm_cmpge_ps(_mm_sub_ps(f, half), c));    // -1 where true
    const __m128i down = _mm_castps_si128(_mm_cmpgt_ps(_mm_sub_ps(c, half), f));
    const __m128i q = _mm_add_epi32(_mm_sub_epi32(whole, up), down);
    alignas(16) std::uint32_t qs[4], cs[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(qs), q);
    _mm_store_si128(reinterpret_cast<__m128i*>(cs), colour);
    for (int k = 0; k < 4; ++k) {
      // r g b q0 q1 q2 in memory order (little-endian, as every SSE2 target)
      const std::uint64_t bytes = (std::uint64_t(cs[k]) & 0xffffffu) | std::uint64_t(qs[k]) << 24;
      std::memcpy(static_cast<void*>(dst + i + std::size_t(k)), &bytes, 6);  // trivially copyable
    }
  }
#endif
  for (; i < n; ++i) dst[i] = depth_cast<rgb8z24>(src[i]);
}

// dst[i] = depth_cast<rgb8z32f>(src[i]) for i < n, the same bits: with SSE2
// four pixels (24 bytes) are read at a time and their depths read back two
// lanes at a time in double, as float(depth24) does one at a time.
inline void read_back_depths(const rgb8z24* src, rgb8z32f* dst, std::size_t n) noexcept {
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128d inv = _mm_set1_pd(1.0 / double(depth24::max));
  for (; i + 4 <= n; i += 4) {
    std::uint64_t w[3];  // pixel k is bytes 6k .. 6k + 5 (little-endian)
    std::memcpy(w, static_cast<const void*>(src + i), sizeof w);
    const std::uint64_t p[4] = {w[0] & 0xffffffffffffu, w[0] >> 48 | (w[1] & 0xffffffffu) << 16,
                                w[1] >> 32 | (w[2] & 0xffffu) << 32, w[2] >> 16};
    alignas(16) std::uint32_t colour[4], q[4];
    for (int k = 0; k < 4; ++k) colour[k] = std::uint32_t(p[k] & 0xffffffu), q[k] = std::uint32_t(p[k] >> 24);
    const __m128i qi = _mm_load_si128(reinterpret_cast<const __m128i*>(q));
    const __m128 lo = _mm_cvtpd_ps(_mm_mul_pd(_mm_cvtepi32_pd(qi), inv));
    const __m128 hi = _mm_cvtpd_ps(_mm_mul_pd(_mm_cvtepi32_pd(_mm_srli_si128(qi, 8)), inv));
    const __m128 z = _mm_movelh_ps(lo, hi);
    const __m128 c = _mm_castsi128_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(colour)));
    _mm_storeu_ps(reinterpret_cast<float*>(dst + i), _mm_unpacklo_ps(c, z));
    _mm_storeu_ps(reinterpret_cast<float*>(dst + i + 2), _mm_unpackhi_ps(c, z));
  }
#endif
  for (; i < n; ++i) dst[i] = depth_cast<rgb8z32f>(src[i]);
}

// Whether p is valid input (see the header comment), without branches on
// the data: what check_depth_pixel accepts.
template <depth_pixel_format P>
[[nodiscard]] constexpr bool valid_depth_pixel(const P& p) noexcept {
  bool ok = p.z >= 0.0f && p.z <= 1.0f;  // false for NaN
  if constexpr (std::is_same_v<typename depth_traits<P>::channel_type, float>) {
    constexpr float inf = std::numeric_limits<float>::infinity();
    ok &= p.r >= 0.0f && p.r < inf && p.g >= 0.0f && p.g < inf && p.b >= 0.0f && p.b < inf;
  } else if constexpr (requires { p.unused; }) {
    ok &= p.unused == 0;
  }
  return ok;
}

// The first pixel of row[0, n) that is not valid input (n: none). The two
// built-in formats are checked a vector at a time (SSE2: 4 rgb8z32f or 2
// rgbz32f pixels per step), with the same answer as valid_depth_pixel.
template <depth_pixel_format P>
[[nodiscard]] int first_invalid_depth_pixel(const P* row, int n) noexcept {
  int i = 0;
#if defined(__SSE2__)
  if constexpr (std::is_same_v<P, rgb8z32f>) {
    static_assert(sizeof(rgb8z32f) == 8);
    // Lanes [colour, z, colour, z]: the colour lane's top byte (unused) must
    // be 0, z must be in [0, 1] (NaN fails both compares).
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    const __m128i top = _mm_set1_epi32(int(0xFF000000u)), zero_i = _mm_setzero_si128();
    const __m128 z_lanes = _mm_castsi128_ps(_mm_set_epi32(-1, 0, -1, 0));
    auto ok = [&](const rgb8z32f* p) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      const __m128 f = _mm_castsi128_ps(v);
      const __m128 z_ok = _mm_and_ps(_mm_cmpge_ps(f, zero), _mm_cmple_ps(f, one));
      const __m128 u_ok = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(v, top), zero_i));
      return _mm_movemask_ps(_mm_or_ps(_mm_and_ps(z_lanes, z_ok), _mm_andnot_ps(z_lanes, u_ok))) == 0xF;
    };
    for (; i + 4 <= n; i += 4)
      if (!(ok(row + i) && ok(row + i + 2))) break;  // the scalar loop below names the pixel
  } else if constexpr (std::is_same_v<P, rgbz32f>) {
    static_assert(sizeof(rgbz32f) == 16);
    const __m128 zero = _mm_setzero_ps();
    const __m128 most = _mm_set_ps(1.0f, std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                                   std::numeric_limits<float>::max());  // lanes r, g, b, z
    auto ok = [&](const rgbz32f* p) {
      const __m128 f = _mm_loadu_ps(&p->r);
      return _mm_movemask_ps(_mm_and_ps(_mm_cmpge_ps(f, zero), _mm_cmple_ps(f, most))) == 0xF;
    };
    for (; i + 2 <= n; i += 2)
      if (!(ok(row + i) && ok(row + i + 1))) break;
  }
#endif
  for (; i < n; ++i)
    if (!valid_depth_pixel(row[i])) return i;
  return n;
}

// Throws dsh::error naming the pixel, field and value when p is not valid
// input (see the header comment).
template <depth_pixel_format P>
void check_depth_pixel(const P& p, int x, int y, int rank) {
  using T = depth_traits<P>;
  auto field = [&](const char* name) {
    return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ")." + name;
  };
  auto text = [](float v) { return detail::to_text(v); };
  if (!std::isfinite(p.z)) throw error(rank, field("z"), text(p.z), "depth is not a finite number");
  if (p.z < 0 || p.z > 1) throw error(rank, field("z"), text(p.z), "depth outside [0, 1] (0 nearest, 1 the far plane)");
  if constexpr (std::is_same_v<typename T::channel_type, float>) {
    const float c[3] = {p.r, p.g, p.b};
    static constexpr const char* names[3] = {"r", "g", "b"};
    for (int ch = 0; ch < 3; ++ch) {
      if (!std::isfinite(c[ch])) throw error(rank, field(names[ch]), text(c[ch]), "colour is not a finite number");
      if (c[ch] < 0) throw error(rank, field(names[ch]), text(c[ch]), "negative colour");
    }
  } else if constexpr (requires { p.unused; }) {
    if (p.unused != 0) throw error(rank, field("unused"), std::to_string(unsigned(p.unused)), "must be 0");
  }
}

}  // namespace dsh
