// dsh/detail/denormals.hpp — compositing with subnormal floats flushed to zero.
//
// On x86 a float multiply or add with a subnormal operand or result takes a
// microcode assist: dsh-bench-core measured over_into_back at 0.8 ns/pixel on
// normal data and 37 ns/pixel on subnormal data (47x). The engines therefore
// run their compositing with FTZ and DAZ set (flush_guard) and flush
// subnormal channels of the input partials to zero when they load them
// (flush_subnormals), so subnormals never reach the arithmetic. Both engines
// do the same, so their results stay bitwise identical; the error bound of an
// over gains at most 2^-124 absolute (over_error). Elsewhere (no SSE) the
// guard does nothing and the arithmetic keeps IEEE gradual underflow.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <span>

#if defined(__SSE__) || defined(_M_X64)
#include <xmmintrin.h>
#define DSH_HAVE_MXCSR 1
#endif

#include "dsh/detail/blocks.hpp"
#include "dsh/pixel.hpp"

namespace dsh::detail {

// Sets flush-to-zero and denormals-are-zero for its lifetime, then restores.
class flush_guard {
 public:
#if defined(DSH_HAVE_MXCSR)
  flush_guard() noexcept : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }  // FTZ (bit 15) | DAZ (bit 6)
  ~flush_guard() { _mm_setcsr(saved_); }
#else
  flush_guard() noexcept = default;
#endif
  flush_guard(const flush_guard&) = delete;
  flush_guard& operator=(const flush_guard&) = delete;

 private:
#if defined(DSH_HAVE_MXCSR)
  unsigned saved_ = 0;
#endif
};

// One channel: |x| < 2^-126 (a subnormal, or -0) becomes +0; branch-free.
[[nodiscard]] inline std::uint32_t flushed_bits(std::uint32_t bits) noexcept {
  return bits & (0u - std::uint32_t((bits & 0x7fffffffu) >= 0x00800000u));
}

// dst = src with subnormal channels (and -0) flushed to +0; dst may be src.
// Works on the channels as 32-bit words in fixed blocks of block_pixels
// pixels, so the loop has a compile-time trip count and GCC vectorizes it at
// -O2 (ctest "vectorize" checks); a copy that flushes costs about a memcpy.
inline void copy_flushing_subnormals(std::span<const rgba32f> src, std::span<rgba32f> dst) noexcept {
  constexpr std::size_t words = 4 * block_pixels;
  const std::size_t n = src.size() * 4;
  std::size_t i = 0;
  for (; i + words <= n; i += words) {
    std::uint32_t in[words], out[words];
    std::memcpy(in, reinterpret_cast<const std::byte*>(src.data()) + 4 * i, sizeof in);
    for (std::size_t k = 0; k < words; ++k) out[k] = flushed_bits(in[k]);  // dsh-vectorize: flush
    std::memcpy(reinterpret_cast<std::byte*>(dst.data()) + 4 * i, out, sizeof out);
  }
  for (; i < n; ++i) {
    std::uint32_t w;
    std::memcpy(&w, reinterpret_cast<const std::byte*>(src.data()) + 4 * i, 4);
    w = flushed_bits(w);
    std::memcpy(reinterpret_cast<std::byte*>(dst.data()) + 4 * i, &w, 4);
  }
}

inline void flush_subnormals(std::span<rgba32f> pixels) noexcept {
  copy_flushing_subnormals(std::span<const rgba32f>(pixels), pixels);
}

}  // namespace dsh::detail
