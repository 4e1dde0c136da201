// dsh/compositing_pixel.hpp — what the images, wire and engines accept: a
// premultiplied RGBA format (dsh/pixel.hpp, blended in visibility order) or
// a colour + depth format (dsh/depth_pixel.hpp, composited by depth).
//
// The engines move and store either kind the same way (the blend policy,
// dsh/blend.hpp, is the only code that looks inside a pixel); converting
// between formats (dsh/convert.hpp) exists between RGBA formats, and for
// depth formats only between rgb8z32f and its 24-bit-depth twin rgb8z24
// (dsh::depth_convertible_v); otherwise a depth format is composited in
// itself, wire and working buffer alike.
#pragma once

#include "dsh/depth_pixel.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

template <class P>
concept compositing_pixel = pixel_format<P> || depth_pixel_format<P>;

// Whether the engines may convert From to To: the same format, two RGBA
// formats, or a depth format and its 24-bit-depth twin.
template <class To, class From>
inline constexpr bool convertible_pixels_v =
    std::is_same_v<To, From> || (pixel_format<To> && pixel_format<From>) || depth_convertible_v<To, From>;

}  // namespace dsh
