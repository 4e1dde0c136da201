// dsh/premultiply.hpp — straight (non-premultiplied) colour to premultiplied.
//
// Compositing takes premultiplied pixels (colour times alpha); many GL
// readbacks and image files hold straight colour. premultiplied(p) is, per
// colour channel c and alpha a (as stored):
//   rgba32f: c * a (one float multiply, rounded to nearest);
//   rgba8:   round(c * a / 255), exactly (the integer (c * a + 127) / 255:
//            255 is odd, so c * a / 255 is never halfway);
//   rgba16f: c * a in float, rounded to half;
// alpha unchanged. A valid straight pixel (0 <= c, a <= 1) becomes a valid
// premultiplied one (c * a <= a).
#pragma once

#include <cstdint>
#include <span>
#include <type_traits>

#include "dsh/image.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

template <pixel_format P>
[[nodiscard]] constexpr P premultiplied(const P& p) noexcept {
  if constexpr (std::is_same_v<P, rgba8>) {
    auto m = [a = unsigned(p.a)](std::uint8_t c) { return std::uint8_t((unsigned(c) * a + 127u) / 255u); };
    return {m(p.r), m(p.g), m(p.b), p.a};
  } else if constexpr (std::is_same_v<P, rgba32f>) {
    return {p.r * p.a, p.g * p.a, p.b * p.a, p.a};
  } else {
    const rgba32f f = decode(p);
    return encode<P>(rgba32f{f.r * f.a, f.g * f.a, f.b * f.a, f.a});
  }
}

// dst[i] = premultiplied(src[i]); the spans have one size and do not overlap.
template <pixel_format P>
void premultiply(std::span<const P> src, std::span<P> dst) noexcept {
  for (std::size_t i = 0; i < src.size(); ++i) dst[i] = premultiplied(src[i]);
}

// out (reshaped to straight's bounds, keeping its allocation where it can)
// = straight premultiplied.
template <pixel_format P>
void premultiply_into(image_view<const P> straight, image<P>& out) {
  out.reshape(straight.bounds());
  const rect b = straight.bounds();
  for (int y = b.y0; y < b.y1; ++y) premultiply<P>(straight.row(y), out.view().row(y));
}

}  // namespace dsh
