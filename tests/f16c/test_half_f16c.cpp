// Built with -mf16c: dsh's block conversions then use the F16C instructions.
// They must give exactly the bits of the portable branch-free conversion.
#include <catch2/catch.hpp>

#include <bit>
#include <cstdint>
#include <vector>

#include "dsh/detail/half.hpp"
#include "dsh/over.hpp"

#if !defined(__F16C__)
#error "this test must be compiled with -mf16c"
#endif

TEST_CASE("F16C block conversions equal the portable conversion", "[half][f16c]") {
  if (!__builtin_cpu_supports("f16c")) {
    WARN("this CPU has no F16C; nothing to compare");
    return;
  }
  // Every half pattern (decode) and a stride through all floats (encode).
  std::vector<dsh::rgba16f> halves(16384);
  for (std::uint32_t h = 0; h < 65536; ++h) {
    auto& p = halves[h / 4];
    (h % 4 == 0 ? p.r : h % 4 == 1 ? p.g : h % 4 == 2 ? p.b : p.a) = std::uint16_t(h);
  }
  std::vector<dsh::rgba32f> floats(halves.size());
  dsh::convert<dsh::rgba32f, dsh::rgba16f>(halves, floats);
  for (std::size_t i = 0; i < halves.size(); ++i) {
    const std::uint16_t c[4] = {halves[i].r, halves[i].g, halves[i].b, halves[i].a};
    const float f[4] = {floats[i].r, floats[i].g, floats[i].b, floats[i].a};
    for (int k = 0; k < 4; ++k) {
      const bool nan = ((c[k] >> 10) & 0x1f) == 31 && (c[k] & 0x3ff);
      if (!nan) REQUIRE(std::bit_cast<std::uint32_t>(f[k]) == std::bit_cast<std::uint32_t>(dsh::detail::half_bits_to_float(c[k])));
    }
  }
  std::vector<dsh::rgba32f> in;
  for (std::uint64_t b = 0; b < (1ull << 32); b += 509) {
    const float x = std::bit_cast<float>(std::uint32_t(b));
    if (x != x) continue;  // NaN payloads differ by design
    in.push_back({x, -x, x * 0.5f, x * 2.0f});
  }
  std::vector<dsh::rgba16f> out(in.size());
  dsh::convert<dsh::rgba16f, dsh::rgba32f>(in, out);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const float v[4] = {in[i].r, in[i].g, in[i].b, in[i].a};
    const std::uint16_t got[4] = {out[i].r, out[i].g, out[i].b, out[i].a};
    for (int k = 0; k < 4; ++k)
      if (v[k] == v[k]) REQUIRE(got[k] == dsh::detail::float_to_half_bits(v[k]));
  }
}
