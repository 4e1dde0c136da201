// Built with -mavx2: dsh's integer rgba8 over (dsh/detail/over_rgba8.hpp)
// then blends eight pixels at a time with AVX2, the rest with SSE2 and one
// at a time. Every path must give the bits of the scalar over_u8 (and so of
// the float path, which tests/unit/test_over.cpp checks against it).
#include <catch2/catch.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dsh/detail/over_rgba8.hpp"
#include "dsh/over.hpp"

#if !defined(__AVX2__)
#error "this test must be compiled with -mavx2"
#endif

TEST_CASE("AVX2 rgba8 over equals the scalar integer over on every channel triple", "[over][rgba8][avx2]") {
  if (!__builtin_cpu_supports("avx2")) {
    WARN("this CPU has no AVX2; nothing to compare");
    return;
  }
  std::vector<dsh::rgba8> front(256), back(256), out(256);
  long long mismatches = 0, float_mismatches = 0;
  for (int fa = 0; fa < 256; ++fa)
    for (int fc = 0; fc < 256; ++fc) {
      // r and g carry (front value, front alpha, back value), b the
      // complements, a the alphas; valid premultiplied pixels or not.
      for (int bc = 0; bc < 256; ++bc) {
        front[std::size_t(bc)] = {std::uint8_t(fc), std::uint8_t(fc), std::uint8_t(255 - fc), std::uint8_t(fa)};
        back[std::size_t(bc)] = {std::uint8_t(bc), std::uint8_t(255 - bc), std::uint8_t(bc), std::uint8_t(bc)};
      }
      // 256: AVX2 blocks only; 255: 31 blocks, one SSE2 step, three single
      // pixels; 13: one block, one SSE2 step, one pixel (from an odd offset).
      const std::size_t calls[3][2] = {{0, 256}, {0, 255}, {101, 13}};
      for (const auto& [at, n] : calls) {
        dsh::detail::over_span_u8(front.data() + at, back.data() + at, out.data() + at, n);
        for (std::size_t i = at; i < at + n; ++i) {
          mismatches += !(out[i] == dsh::detail::over_u8(front[i], back[i]));
          float_mismatches += !(out[i] == dsh::encode<dsh::rgba8>(dsh::over(dsh::decode(front[i]), dsh::decode(back[i]))));
        }
      }
    }
  CHECK(mismatches == 0);
  CHECK(float_mismatches == 0);
}
