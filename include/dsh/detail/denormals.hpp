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
#include <span>

#if defined(__SSE__) || defined(_M_X64)
#include <xmmintrin.h>
#define DSH_HAVE_MXCSR 1
#endif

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

// Channels with |x| < 2^-126 (subnormals, and -0) become +0; branch-free.
inline void flush_subnormals(std::span<rgba32f> pixels) noexcept {
  for (rgba32f& p : pixels) {
    float* c[4] = {&p.r, &p.g, &p.b, &p.a};
    for (float* x : c) {
      const std::uint32_t bits = std::bit_cast<std::uint32_t>(*x);
      const std::uint32_t keep = 0u - std::uint32_t((bits & 0x7fffffffu) >= 0x00800000u);
      *x = std::bit_cast<float>(bits & keep);
    }
  }
}

}  // namespace dsh::detail
