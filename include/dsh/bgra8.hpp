// dsh/bgra8.hpp — 8-bit premultiplied pixels stored blue, green, red, alpha:
// the channel order of many GL readbacks (GL_BGRA) and of Windows and Cairo
// ARGB32 buffers on little-endian machines. A user's BGRA buffer is then an
// image_view<const bgra8> without a copy; dsh reads its channels by name
// (decode), so it composites like any other format. Channel values are
// encoded exactly as rgba8's (c / 255, rounded to nearest). The MPI
// compositor takes such partials through its float working buffer; for the
// native 8-bit path, hand it rgba8.
#pragma once

#include <cstdint>
#include <string_view>

#include "dsh/pixel.hpp"

namespace dsh {

struct bgra8 {
  std::uint8_t b = 0, g = 0, r = 0, a = 0;
  friend constexpr bool operator==(const bgra8&, const bgra8&) = default;
};

template <>
struct pixel_traits<bgra8> {
  using channel_type = std::uint8_t;
  static constexpr std::string_view name = "bgra8";
  [[nodiscard]] static constexpr float decode(std::uint8_t c) noexcept { return pixel_traits<rgba8>::decode(c); }
  [[nodiscard]] static constexpr std::uint8_t encode(float x) noexcept { return pixel_traits<rgba8>::encode(x); }
  static constexpr double decode_rel = pixel_traits<rgba8>::decode_rel;
  static constexpr double encode_rel = pixel_traits<rgba8>::encode_rel;
  static constexpr double encode_abs = pixel_traits<rgba8>::encode_abs;
};

static_assert(pixel_format<bgra8>);

}  // namespace dsh
