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
// for it may pair any ranks (validate()'s unordered rule).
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
    const std::size_t n = back.size() < front.size() ? back.size() : front.size();
    for (std::size_t i = 0; i < n; ++i)
      if (nearer(front[i], back[i])) back[i] = front[i];
  }

  template <depth_pixel_format Front, depth_pixel_format Back = Front>
    requires std::is_same_v<Front, Back>
  static void into_front(std::span<Front> front, std::span<const Back> back) noexcept {
    const std::size_t n = back.size() < front.size() ? back.size() : front.size();
    for (std::size_t i = 0; i < n; ++i)
      if (nearer(back[i], front[i])) front[i] = back[i];
  }
};

static_assert(blend_policy<zbuffer_blend> && !ordered_blend_v<zbuffer_blend>);

}  // namespace dsh
