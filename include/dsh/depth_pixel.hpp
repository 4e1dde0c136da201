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
#include <cstdint>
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

template <>
struct depth_traits<rgb8z32f> {
  using channel_type = std::uint8_t;
  static constexpr std::string_view name = "rgb8z32f";
  [[nodiscard]] static constexpr float decode(std::uint8_t c) noexcept { return float(c) / 255.0f; }
  using colour_key = std::uint32_t;
  [[nodiscard]] static constexpr colour_key colour_bits(const rgb8z32f& p) noexcept {
    return std::uint32_t(p.r) << 24 | std::uint32_t(p.g) << 16 | std::uint32_t(p.b) << 8 | p.unused;
  }
};

// A colour + depth format (the built-in two, or a user's with its traits).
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
