// dsh/blend.hpp — blend policies: the compositing operator as a type.
//
// The engines (serial::run, mpi::exchange, mpi::basic_compositor) and the
// wire code never name an operator; they call a policy's members, as DIY's
// reduce() calls its callback. A policy says
//   * is_active(p): p contributes (bounding rects are measured from it);
//   * is_identity(p): compositing p changes nothing, bit for bit, whichever
//     side it is on (active-pixel runs skip such pixels on the wire);
//   * identity<P>(): the pixel buffers start from outside every rank's rect;
//   * into_back(front, back) / into_front(front, back): combine two spans,
//     overwriting the one the name says; FRONT always comes first.
// over_blend is ordered premultiplied over, the volume renderer's operator;
// zbuffer_blend (dsh/zbuffer.hpp) composites colour + depth pixels
// (dsh/depth_pixel.hpp) by depth, with no order: the engines run either.
#pragma once

#include <concepts>
#include <cstring>
#include <span>
#include <string_view>

#include "dsh/depth_pixel.hpp"
#include "dsh/over.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

struct over_blend {
  static constexpr std::string_view name = "over";
  static constexpr bool ordered = true;  // front-to-back order matters

  // Alpha > 0. Valid premultiplied pixels with alpha 0 are all zero.
  template <pixel_format P>
  [[nodiscard]] static constexpr bool is_active(const P& p) noexcept {
    return pixel_traits<P>::decode(p.a) > 0.0f;
  }

  // All-zero bits: over with a transparent operand returns the other operand
  // (only a -0.0 channel would become +0.0, and -0.0 has a set bit).
  template <pixel_format P>
  [[nodiscard]] static bool is_identity(const P& p) noexcept {
    static constexpr P zero{};
    return std::memcmp(&p, &zero, sizeof(P)) == 0;
  }

  template <pixel_format P>
  [[nodiscard]] static constexpr P identity() noexcept {
    return P{};
  }

  template <pixel_format Front, pixel_format Back>
  static void into_back(std::span<const Front> front, std::span<Back> back) noexcept {
    over_into_back<Front, Back>(front, back);
  }

  template <pixel_format Front, pixel_format Back>
  static void into_front(std::span<Front> front, std::span<const Back> back) noexcept {
    over_into_front<Front, Back>(front, back);
  }
};

// What the engines need of a policy for pixels P.
template <class B, class P>
concept blend_policy_for = requires(const P& p, std::span<const P> c, std::span<P> m) {
  { B::name } -> std::convertible_to<std::string_view>;
  { B::template is_active<P>(p) } -> std::same_as<bool>;
  { B::template is_identity<P>(p) } -> std::same_as<bool>;
  { B::template identity<P>() } -> std::same_as<P>;
  B::template into_back<P, P>(c, m);
  B::template into_front<P, P>(m, c);
};

// A policy for premultiplied RGBA (checked on rgba32f) or for colour +
// depth pixels (checked on rgbz32f).
template <class B>
concept blend_policy = blend_policy_for<B, rgba32f> || blend_policy_for<B, rgbz32f>;

// Whether schedules for policy B must keep visibility order (validate()'s
// ordered rule; schedule.ordered): B::ordered where B says, else true.
template <class B>
inline constexpr bool ordered_blend_v = [] {
  if constexpr (requires { B::ordered; }) return bool(B::ordered);
  else return true;
}();

static_assert(blend_policy<over_blend>);

}  // namespace dsh
