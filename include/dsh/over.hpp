// dsh/over.hpp — the Porter–Duff "over" operator on premultiplied RGBA.
//
//   over(front, back) = front + (1 - alpha_front) * back      (per channel)
//
// computed in float for every format. The FRONT argument always comes first,
// and every kernel's name says which operand it overwrites. Inputs must be
// valid premultiplied pixels (0 <= c <= alpha <= 1); see dsh/validate_pixels.hpp.
//
// Error bounds (derivation in docs/numerics.md): for inputs exactly
// representable in the formats involved, one over on each channel obeys
//     |computed - exact| <= rel * exact + abs          (over_error<P>)
// and any composite of m inputs by any valid schedule (any bracketing of the
// front-to-back sequence) obeys, on every colour channel c,
//     |err_c| + |err_alpha| <= (1 + delta)^(m-1) - 1,  delta = 2 * (rel + abs)
// (composite_error_bound; sending in a narrower wire format adds one factor
// per send, see there). The step: with t = 1 - alpha, over maps
// (c, t) -> (c_f + t_f c_b, t_f t_b), and for valid pixels the first-order
// change of |c| + |t| is at most that of the front plus that of the back.
#pragma once

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <span>
#include <type_traits>

#include "dsh/detail/blocks.hpp"
#include "dsh/detail/over_rgba8.hpp"
#include "dsh/convert.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

// Scalar over in float: the definition every kernel reproduces bit for bit.
[[nodiscard]] constexpr rgba32f over(const rgba32f& front, const rgba32f& back) noexcept {
  const float t = 1.0f - front.a;
  return {front.r + t * back.r, front.g + t * back.g, front.b + t * back.b, front.a + t * back.a};
}

// Over in any format: decode, composite in float, encode (round to nearest).
template <pixel_format P>
  requires(!std::is_same_v<P, rgba32f>)
[[nodiscard]] constexpr P over(const P& front, const P& back) noexcept {
  return encode<P>(over(decode(front), decode(back)));
}

namespace detail {

#if defined(__GNUC__) || defined(__clang__)
// One pixel as one 4-lane vector: the same IEEE operations as the scalar
// over(), lane by lane, so results are bit-identical to it.
using float4_vector = float __attribute__((vector_size(16)));

inline void over_pixel(const rgba32f& front, const rgba32f& back, rgba32f& out) noexcept {
  float4_vector f, b;
  std::memcpy(&f, &front, sizeof f);
  std::memcpy(&b, &back, sizeof b);
  const float4_vector alpha = __builtin_shufflevector(f, f, 3, 3, 3, 3);
  const float4_vector r = f + (1.0f - alpha) * b;
  std::memcpy(static_cast<void*>(&out), &r, sizeof r);
}
#else
inline void over_pixel(const rgba32f& front, const rgba32f& back, rgba32f& out) noexcept {
  out = over(front, back);
}
#endif

// back[j] = over(front[j], back[j]) on one block of float pixels.
inline void over_block_into_back(const rgba32f* __restrict front, rgba32f* __restrict back) noexcept {
  for (std::size_t j = 0; j < block_pixels; ++j) over_pixel(front[j], back[j], back[j]);
}

// front[j] = over(front[j], back[j]) on one block of float pixels.
inline void over_block_into_front(rgba32f* __restrict front, const rgba32f* __restrict back) noexcept {
  for (std::size_t j = 0; j < block_pixels; ++j) over_pixel(front[j], back[j], front[j]);
}

// The kernel behind over_into_back (IntoBack) and over_into_front: out[i] =
// over(front[i], back[i]), where out is back or front itself; each pixel is
// read before it is written. Float spans go pixel by pixel (a pixel is one
// vector); other formats decode whole blocks, and the pixels after the last
// block one at a time with the same bits (dsh/detail/blocks.hpp); rgba8 over
// rgba8 is integer arithmetic with the float path's bits (dsh/detail/over_rgba8.hpp).
template <bool IntoBack, pixel_format Front, pixel_format Back>
void over_span(const Front* front, const Back* back, std::conditional_t<IntoBack, Back, Front>* out,
               std::size_t n) noexcept {
  using Out = std::conditional_t<IntoBack, Back, Front>;
  if constexpr (std::is_same_v<Front, rgba8> && std::is_same_v<Back, rgba8>) {
    over_span_u8(front, back, out, n);
  } else if constexpr (std::is_same_v<Front, rgba32f> && std::is_same_v<Back, rgba32f>) {
    for (std::size_t i = 0; i < n; ++i) over_pixel(front[i], back[i], out[i]);
  } else {
    std::size_t i = 0;
    for (; i + block_pixels <= n; i += block_pixels) {
      // Float operands are used in place (the written one through out);
      // others are decoded into a block, composited, and encoded into out.
      alignas(64) rgba32f ff[block_pixels];
      alignas(64) rgba32f bf[block_pixels];
      rgba32f* fp = ff;
      rgba32f* bp = bf;
      if constexpr (std::is_same_v<Front, rgba32f> && !IntoBack) fp = out + i;
      else if constexpr (std::is_same_v<Front, rgba32f>) fp = const_cast<rgba32f*>(front + i);  // only read
      else decode_block(front + i, ff);
      if constexpr (std::is_same_v<Back, rgba32f> && IntoBack) bp = out + i;
      else if constexpr (std::is_same_v<Back, rgba32f>) bp = const_cast<rgba32f*>(back + i);  // only read
      else decode_block(back + i, bf);
      if constexpr (IntoBack) {
        over_block_into_back(fp, bp);
        if constexpr (!std::is_same_v<Back, rgba32f>) encode_block(bf, out + i);
      } else {
        over_block_into_front(fp, bp);
        if constexpr (!std::is_same_v<Front, rgba32f>) encode_block(ff, out + i);
      }
    }
    for (; i < n; ++i) {
      rgba32f r;
      over_pixel(decode_pixel(front[i]), decode_pixel(back[i]), r);
      out[i] = encode_pixel<Out>(r);
    }
  }
}

}  // namespace detail

// back[i] = over(front[i], back[i]) for every i. The spans must have equal
// sizes and must not overlap.
template <pixel_format Front, pixel_format Back>
void over_into_back(std::span<const Front> front, std::span<Back> back) noexcept {
  assert(front.size() == back.size());
  detail::over_span<true, Front, Back>(front.data(), back.data(), back.data(), back.size());
}

// front[i] = over(front[i], back[i]) for every i. The spans must have equal
// sizes and must not overlap.
template <pixel_format Front, pixel_format Back>
void over_into_front(std::span<Front> front, std::span<const Back> back) noexcept {
  assert(front.size() == back.size());
  detail::over_span<false, Front, Back>(front.data(), back.data(), front.data(), front.size());
}

// out[i] = over(front[i], back[i]); out must not overlap front or back.
template <pixel_format P>
void over(std::span<const P> front, std::span<const P> back, std::span<P> out) noexcept {
  assert(front.size() == back.size() && back.size() == out.size());
  if (!back.empty()) std::memcpy(out.data(), back.data(), back.size_bytes());  // data() of an empty span may be null
  over_into_back<P, P>(front, out);
}

// ---------------------------------------------------------------------------
// Error bounds.

// |computed - exact| <= rel * exact + abs, per channel, for one operation.
struct error_bound {
  double rel = 0;
  double abs = 0;
};

// One over on operands exactly representable in P, result stored in P. Float
// arithmetic contributes gamma_3 = 3u/(1-3u) relative (three roundings on
// non-negative terms) plus 2^-124 absolute for underflow — which also covers
// the engines' flushing of subnormals to zero (dsh/detail/denormals.hpp); P's decode and
// encode errors add to it; a decode error of the front alpha enters
// (1 - alpha) absolutely, hence decode_rel also in abs.
template <pixel_format P>
[[nodiscard]] constexpr error_bound over_error() noexcept {
  using T = pixel_traits<P>;
  constexpr double u = 0x1p-24;
  constexpr double gamma3 = 3 * u / (1 - 3 * u);
  const double rel = gamma3 + 2 * T::decode_rel + T::encode_rel;
  const double abs = 0x1p-124 + T::decode_rel + T::encode_abs;
  return {rel * 1.01, abs * 1.01};  // 1% margin for products of small terms left out above
}

// Quantizing a value in [0, 1] to P and decoding it to float again.
template <pixel_format P>
[[nodiscard]] constexpr error_bound quantize_error() noexcept {
  using T = pixel_traits<P>;
  return {(T::encode_rel + T::decode_rel) * 1.01, T::encode_abs * 1.01};
}

// Bound on |err_c| + |err_alpha| (every colour channel c) at a pixel where m
// inputs, exactly representable in Accum, are composited by any valid
// schedule, accumulating in Accum and sending in Wire; `sends` bounds how
// often that pixel's data is sent (each send quantizes it to Wire unless Wire
// holds Accum exactly). Every over and every quantization multiplies (1 + N)
// by at most (1 + delta), so the bound is (1 + d_op)^(m-1) (1 + d_wire)^sends - 1.
//
// Accumulating in rgba8 (the native 8-bit path: integer over, rounded to
// nearest, dsh/detail/over_rgba8.hpp) the bound is linear instead: each over
// is the exact over of its stored operands rounded once (|r_c|, |r_alpha| <=
// 0.5/255), and with E = max_c |err_c| + |err_alpha| an over of valid pixels
// gives E <= E_front + t_front * E_back + 1/255 exactly (no second-order
// term: the colour error picks up err_alpha_front * c_back and the alpha
// error err_alpha_front * (1 - alpha_back), which sum to at most
// |err_alpha_front| as c_back <= alpha_back). Exact inputs have E = 0, so
// any schedule of m inputs gives E <= (m - 1) / 255 (docs/numerics.md; a
// test checks it against exact rationals). IceT's truncating 8-bit blend
// errs by up to 1/255 per channel per over, always darker: 2 (m - 1) / 255.
template <pixel_format Accum, pixel_format Wire = Accum>
[[nodiscard]] inline double composite_error_bound(int m, int sends = 0) noexcept {
  if constexpr (std::is_same_v<Accum, rgba8> && std::is_same_v<Wire, rgba8>) {
    (void)sends;  // the wire holds the buffer's values exactly
    return double(std::max(m - 1, 0)) / 255.0 * (1 + 1e-12);
  }
  const error_bound op = over_error<Accum>();
  const error_bound q = quantize_error<Wire>();
  const bool exact_wire = std::is_same_v<Accum, Wire> || (q.rel == 0 && q.abs == 0);
  const double d_op = 2 * (op.rel + op.abs);
  const double d_wire = exact_wire ? 0.0 : 2 * (q.rel + q.abs);
  const double log_growth = double(std::max(m - 1, 0)) * std::log1p(d_op) + double(std::max(sends, 0)) * std::log1p(d_wire);
  return std::expm1(log_growth) * (1 + 1e-12);
}

// The same bound (E = max_c |err_c| + |err_alpha|) on the native 8-bit path
// when the m inputs are rgba32f or rgba16f partials rounded to nearest rgba8
// once as they are read (options.native_rgba8 with the rgba8 wire and an
// rgba8 result), against the exact composite of the unrounded inputs. A
// rounded input is within 0.5/255 on every channel (E <= 1/255), and still
// valid (rounding is monotone, so c <= alpha stays), so the recursion above,
// E <= E_front + t_front * E_back + 1/255, gives E <= m/255 + (m - 1)/255.
[[nodiscard]] inline double rgba8_rounded_composite_error_bound(int m) noexcept {
  return double(std::max(2 * m - 1, 0)) / 255.0 * (1 + 1e-12);
}

}  // namespace dsh
