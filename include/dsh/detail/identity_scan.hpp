// dsh/detail/identity_scan.hpp — the active-runs encoder's two scans
// (dsh/wire.hpp): where a run of identity pixels (the blend policy's
// is_identity) ends, and where a run of the others ends.
//
// With over_blend the identity is all-zero bits, whatever the format, so
// pixels of 4 or 8 bytes (rgba8, rgba16f) are scanned 64 bytes at a time
// (SSE2: 32-bit lanes against zero; a pixel is the identity where all its
// lanes are): 16 or 8 pixels a step. rgba32f stays scalar: a step would
// cover only 4 of its pixels, and on runs of 4 to 16 pixels that lost to the
// scalar 16-byte compare in dsh-bench-core's encoder figures. Other
// policies and formats, and each row's last pixels, take the scalar loop.
// Both give the same answer for every input.
#pragma once

#include <bit>
#include <cstddef>
#include <type_traits>

#include "dsh/blend.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dsh::detail {

#if defined(__SSE2__)
// Bit k set where 32-bit lane k of the 64 bytes from p is zero.
inline unsigned zero_lanes_16(const void* p) noexcept {
  const auto* b = static_cast<const unsigned char*>(p);
  const __m128i zero = _mm_setzero_si128();
  auto lanes = [&](int at) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + at));
    return unsigned(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(v, zero))));
  };
  return lanes(0) | lanes(16) << 4 | lanes(32) << 8 | lanes(48) << 12;
}

// From zero_lanes_16's bits, for pixels of L lanes: bit L*k set where all of
// pixel k's lanes are zero (the other bits clear).
template <std::size_t L>
[[nodiscard]] constexpr unsigned zero_pixels(unsigned z) noexcept {
  static_assert(L == 1 || L == 2);
  if constexpr (L == 1) {
    return z;
  } else {
    return z & (z >> 1) & 0x5555u;
  }
}
#endif

// Whether identity_end and active_end take the vector path for P.
template <class Blend, class P>
inline constexpr bool zero_identity_scan_v =
    std::is_same_v<Blend, over_blend> && (sizeof(P) == 4 || sizeof(P) == 8);

// The first i in [x, n) where row[i] is not the identity (n where none is).
template <blend_policy Blend, class P>
[[nodiscard]] std::size_t identity_end(const P* row, std::size_t x, std::size_t n) noexcept {
#if defined(__SSE2__)
  if constexpr (zero_identity_scan_v<Blend, P>) {
    constexpr std::size_t L = sizeof(P) / 4, per = 16 / L;
    constexpr unsigned first_lanes = L == 1 ? 0xFFFFu : 0x5555u;
    for (; x + per <= n; x += per) {
      const unsigned live = ~zero_pixels<L>(zero_lanes_16(row + x)) & first_lanes;
      if (live) return x + std::size_t(std::countr_zero(live)) / L;
    }
  }
#endif
  while (x < n && Blend::is_identity(row[x])) ++x;
  return x;
}

// The first i in [x, n) where row[i] is the identity (n where none is).
template <blend_policy Blend, class P>
[[nodiscard]] std::size_t active_end(const P* row, std::size_t x, std::size_t n) noexcept {
#if defined(__SSE2__)
  if constexpr (zero_identity_scan_v<Blend, P>) {
    constexpr std::size_t L = sizeof(P) / 4, per = 16 / L;
    for (; x + per <= n; x += per) {
      const unsigned zero = zero_pixels<L>(zero_lanes_16(row + x));
      if (zero) return x + std::size_t(std::countr_zero(zero)) / L;
    }
  }
#endif
  while (x < n && !Blend::is_identity(row[x])) ++x;
  return x;
}

}  // namespace dsh::detail
