// dsh/pixel.hpp — premultiplied RGBA pixel formats and their traits.
//
// Every pixel in dsh is PREMULTIPLIED: (r, g, b) are already multiplied by a,
// so a valid pixel has 0 <= r, g, b <= a <= 1. Compositing is always computed
// in float; a format only says how a channel is stored. A format is a type P
// plus a specialization of pixel_traits<P> (the customization point):
//
//   template <> struct dsh::pixel_traits<my_pixel> {
//     using channel_type = ...;                 // four of these make one pixel
//     static constexpr std::string_view name = "my_pixel";
//     static float decode(channel_type) noexcept;  // stored -> value
//     static channel_type encode(float) noexcept;  // value -> stored (nearest)
//     static constexpr double decode_rel = ...;   // |decode(c) - value(c)| <= decode_rel * value(c)
//     static constexpr double encode_rel = ..., encode_abs = ...;
//         // for x in [0, 1]: |value(encode(x)) - x| <= encode_rel * x + encode_abs
//   };
//
// and the pixel type must be four channel_type members named r, g, b and a
// (stored in any order: user formats are read by name, e.g. dsh/bgra8.hpp).
#pragma once

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

#include "dsh/detail/half.hpp"
#include "dsh/error.hpp"

namespace dsh {

// 32-bit float per channel. Exact: decode and encode are the identity.
struct rgba32f {
  float r = 0, g = 0, b = 0, a = 0;
  friend constexpr bool operator==(const rgba32f&, const rgba32f&) = default;
};

// IEEE 754 binary16 per channel, stored as its bit pattern. Encoding rounds to
// nearest, ties to even. Error of one encode of x in [0, 1]:
// |half(x) - x| <= 2^-11 * x (normal range) or <= 2^-25 (subnormal range).
struct rgba16f {
  std::uint16_t r = 0, g = 0, b = 0, a = 0;
  friend constexpr bool operator==(const rgba16f&, const rgba16f&) = default;
};

// 8-bit unsigned normalized per channel: value = v / 255. Encoding clamps to
// [0, 1] and ROUNDS to nearest (ties to even) — it does not truncate, unlike
// IceT's 8-bit blend. Error of one encode: <= 0.5/255 + 2^-23 * x.
struct rgba8 {
  std::uint8_t r = 0, g = 0, b = 0, a = 0;
  friend constexpr bool operator==(const rgba8&, const rgba8&) = default;
};

template <class P>
struct pixel_traits;  // specialize for each pixel format

template <>
struct pixel_traits<rgba32f> {
  using channel_type = float;
  static constexpr std::string_view name = "rgba32f";
  [[nodiscard]] static constexpr float decode(float c) noexcept { return c; }
  [[nodiscard]] static constexpr float encode(float x) noexcept { return x; }
  static constexpr double decode_rel = 0.0;
  static constexpr double encode_rel = 0.0;
  static constexpr double encode_abs = 0.0;
};

template <>
struct pixel_traits<rgba16f> {
  using channel_type = std::uint16_t;
  static constexpr std::string_view name = "rgba16f";
  [[nodiscard]] static constexpr float decode(std::uint16_t c) noexcept {
    return detail::half_bits_to_float(c);
  }
  [[nodiscard]] static constexpr std::uint16_t encode(float x) noexcept {
    return detail::float_to_half_bits(x);
  }
  static constexpr double decode_rel = 0.0;           // every half is a float
  static constexpr double encode_rel = 0x1p-11;       // half the spacing of 11-bit significands
  static constexpr double encode_abs = 0x1p-25;       // half the subnormal spacing 2^-24
};

template <>
struct pixel_traits<rgba8> {
  using channel_type = std::uint8_t;
  static constexpr std::string_view name = "rgba8";
  // Correctly rounded v / 255 (division, not a multiply by a rounded 1/255).
  [[nodiscard]] static constexpr float decode(std::uint8_t c) noexcept { return float(c) / 255.0f; }
  // clamp(x, 0, 1) * 255, rounded to nearest even by the 2^23 trick, which is
  // exact for 0 <= y < 2^23 and vectorizes without SSE4.1. The clamp is
  // written so that NaN cannot slip through and the loop stays branch-free,
  // the way SSE's minps/maxps order it: x < 1 is false for NaN, so NaN of
  // either sign (and x > 1) -> 1; then -x -> 0. The SSE2 block kernel
  // (dsh/detail/blocks.hpp) is these two instructions.
  [[nodiscard]] static constexpr std::uint8_t encode(float x) noexcept {
    x = x < 1.0f ? x : 1.0f;
    x = x > 0.0f ? x : 0.0f;
    const float y = x * 255.0f + 8388608.0f;
    return std::uint8_t(std::bit_cast<std::uint32_t>(y) & 0xffu);
  }
  static constexpr double decode_rel = 0x1p-24;
  static constexpr double encode_rel = 0x1p-23;
  static constexpr double encode_abs = 0.5 / 255.0 * (1.0 + 0x1p-24);
};

// A pixel format: a trivially copyable type of four channels with traits.
template <class P>
concept pixel_format =
    std::is_trivially_copyable_v<P> && std::is_standard_layout_v<P> &&
    requires(const P& p, typename pixel_traits<P>::channel_type c, float x) {
      typename pixel_traits<P>::channel_type;
      { pixel_traits<P>::name } -> std::convertible_to<std::string_view>;
      { pixel_traits<P>::decode(c) } -> std::same_as<float>;
      { pixel_traits<P>::encode(x) } -> std::same_as<typename pixel_traits<P>::channel_type>;
      { p.r } -> std::convertible_to<typename pixel_traits<P>::channel_type>;
      { p.a } -> std::convertible_to<typename pixel_traits<P>::channel_type>;
      { pixel_traits<P>::decode_rel } -> std::convertible_to<double>;
      { pixel_traits<P>::encode_rel } -> std::convertible_to<double>;
      { pixel_traits<P>::encode_abs } -> std::convertible_to<double>;
    } && sizeof(P) == 4 * sizeof(typename pixel_traits<P>::channel_type);

// Pixel <-> float value.
template <pixel_format P>
[[nodiscard]] constexpr rgba32f decode(const P& p) noexcept {
  using T = pixel_traits<P>;
  return {T::decode(p.r), T::decode(p.g), T::decode(p.b), T::decode(p.a)};
}

template <pixel_format P>
[[nodiscard]] constexpr P encode(const rgba32f& v) noexcept {
  using T = pixel_traits<P>;
  return P{T::encode(v.r), T::encode(v.g), T::encode(v.b), T::encode(v.a)};
}

// Converts between formats through float (exact when To is rgba32f).
template <pixel_format To, pixel_format From>
[[nodiscard]] constexpr To convert(const From& p) noexcept {
  if constexpr (std::is_same_v<To, From>) {
    return p;
  } else {
    return encode<To>(decode(p));
  }
}

// The fully transparent pixel (all channels zero) in any format.
template <pixel_format P>
[[nodiscard]] constexpr P transparent() noexcept {
  return P{};
}

// Runtime tag for a pixel format (for wire-format options and file headers).
enum class format { rgba32f, rgba16f, rgba8 };

template <pixel_format P>
inline constexpr bool is_builtin_format_v =
    std::is_same_v<P, rgba32f> || std::is_same_v<P, rgba16f> || std::is_same_v<P, rgba8>;

template <pixel_format P>
  requires is_builtin_format_v<P>
[[nodiscard]] constexpr format format_of() noexcept {
  if constexpr (std::is_same_v<P, rgba32f>) return format::rgba32f;
  if constexpr (std::is_same_v<P, rgba16f>) return format::rgba16f;
  if constexpr (std::is_same_v<P, rgba8>) return format::rgba8;
}

[[nodiscard]] constexpr std::string_view to_string(format f) noexcept {
  switch (f) {
    case format::rgba32f: return "rgba32f";
    case format::rgba16f: return "rgba16f";
    case format::rgba8: return "rgba8";
  }
  return "?";
}

[[nodiscard]] constexpr std::size_t bytes_per_pixel(format f) noexcept {
  switch (f) {
    case format::rgba32f: return 16;
    case format::rgba16f: return 8;
    case format::rgba8: return 4;
  }
  return 0;
}

// Parses "rgba32f", "rgba16f" or "rgba8"; throws dsh::error naming the field.
[[nodiscard]] inline format parse_format(std::string_view text, const std::string& field = "format") {
  for (format f : {format::rgba32f, format::rgba16f, format::rgba8})
    if (text == to_string(f)) return f;
  throw error(-1, field, std::string(text), "unknown pixel format (expected rgba32f, rgba16f or rgba8)");
}

// Calls fn.template operator()<P>() with the pixel type named by f.
template <class Fn>
decltype(auto) visit_format(format f, Fn&& fn) {
  switch (f) {
    case format::rgba16f: return fn.template operator()<rgba16f>();
    case format::rgba8: return fn.template operator()<rgba8>();
    case format::rgba32f: break;
  }
  return fn.template operator()<rgba32f>();
}

}  // namespace dsh
