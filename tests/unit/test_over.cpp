// The over operator (dsh/over.hpp) against exact rational arithmetic (GMP),
// and the span kernels against the scalar definition, bit for bit.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "dsh/over.hpp"
#include "support/exact.hpp"

namespace {

// Hard channel values: 0, 1, 1 - 2^-24, subnormals, tiny and near-one alphas.
const float hard_alphas[] = {0.0f, 1.0f, 1.0f - 0x1p-24f, 0x1p-149f, 0x1p-148f, 0x1p-127f, 0x1p-126f,
                             0x1p-24f, 0x1p-14f, 0x1p-15f, 0x1p-25f, 1e-5f, 1e-7f, 0.5f, 0.5f + 0x1p-24f,
                             0.999f, 1.0f - 1e-7f, 1.0f - 0x1p-11f, 1.0f / 3.0f, 254.5f / 255.0f, 0.5f / 255.0f};

template <dsh::pixel_format P>
std::vector<P> hard_pixels() {
  std::vector<P> v;
  for (float a : hard_alphas)
    for (float frac : {0.0f, 1.0f, 0.5f, 0.999f, 0x1p-20f}) v.push_back(dsh::encode<P>({a * frac, a, a * (1 - frac), a}));
  return v;
}

template <dsh::pixel_format P>
mpq_class exact_channel(const P& p, int ch) {
  using C = typename dsh::pixel_traits<P>::channel_type;
  const C c[4] = {p.r, p.g, p.b, p.a};
  return dsh_test::exact_value<P>(c[ch]);
}

// Checks |over_P(f, b) - (f + (1 - a_f) b)| <= rel * exact + abs on every channel, exactly.
template <dsh::pixel_format P>
void check_over_exact(const P& f, const P& b) {
  const P got = dsh::over(f, b);
  const dsh::error_bound e = dsh::over_error<P>();
  const mpq_class one_minus_af = 1 - exact_channel(f, 3);
  for (int ch = 0; ch < 4; ++ch) {
    const mpq_class exact = exact_channel(f, ch) + one_minus_af * exact_channel(b, ch);
    const mpq_class err = abs(exact_channel(got, ch) - exact);
    const mpq_class bound = mpq_class(e.rel) * exact + mpq_class(e.abs);
    if (err > bound) {
      INFO(dsh::pixel_traits<P>::name << " channel " << ch << ": exact " << exact.get_d() << " got "
                                      << exact_channel(got, ch).get_d() << " error " << err.get_d() << " bound "
                                      << bound.get_d());
      REQUIRE(err <= bound);
    }
  }
}

template <dsh::pixel_format P>
void check_format_exact() {
  const std::vector<P> hard = hard_pixels<P>();
  for (const P& f : hard)
    for (const P& b : hard) check_over_exact(f, b);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 20000; ++i) {
    const float af = u(rng), ab = u(rng);
    check_over_exact(dsh::encode<P>({af * u(rng), af * u(rng), af * u(rng), af}),
                     dsh::encode<P>({ab * u(rng), ab * u(rng), ab * u(rng), ab}));
  }
}

}  // namespace

TEST_CASE("over is within its documented bound of the exact rational result", "[over]") {
  SECTION("rgba32f") { check_format_exact<dsh::rgba32f>(); }
  SECTION("rgba16f") { check_format_exact<dsh::rgba16f>(); }
  SECTION("rgba8") { check_format_exact<dsh::rgba8>(); }
}

TEST_CASE("over on float follows the definition exactly for representable results", "[over]") {
  // 0.5 over 0.5: 0.5 + 0.5 * 0.5 = 0.75 exactly.
  CHECK(dsh::over(dsh::rgba32f{0.5f, 0.25f, 0, 0.5f}, dsh::rgba32f{0.5f, 0.5f, 1, 1}) ==
        dsh::rgba32f{0.75f, 0.5f, 0.5f, 1.0f});
  // Front/back order matters (over is not commutative).
  const dsh::rgba32f red{0.5f, 0, 0, 0.5f}, blue{0, 0, 1, 1};
  CHECK(dsh::over(red, blue) == dsh::rgba32f{0.5f, 0, 0.5f, 1});
  CHECK(dsh::over(blue, red) == blue);
}

TEST_CASE("transparent is the identity and an opaque front absorbs the back", "[over]") {
  auto check = []<class P>(P) {
    for (const P& x : hard_pixels<P>()) {
      REQUIRE(dsh::over(dsh::transparent<P>(), x) == x);
      REQUIRE(dsh::over(x, dsh::transparent<P>()) == x);
      if (dsh::pixel_traits<P>::decode(x.a) == 1.0f)
        for (const P& y : hard_pixels<P>()) REQUIRE(dsh::over(x, y) == x);
    }
  };
  check(dsh::rgba32f{});
  check(dsh::rgba16f{});
  check(dsh::rgba8{});
}

namespace {
template <dsh::pixel_format F, dsh::pixel_format B>
void check_kernels_match_scalar() {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (std::size_t n : {0u, 1u, 2u, 3u, 4u, 5u, 7u, 8u, 9u, 12u, 15u, 16u, 17u, 48u, 63u, 64u, 65u, 127u, 128u, 1000u}) {
    std::vector<F> f(n);
    std::vector<B> b(n);
    for (std::size_t i = 0; i < n; ++i) {
      const float a = u(rng), c = u(rng);
      f[i] = dsh::encode<F>({a * u(rng), a * c, a * u(rng), a});
      b[i] = dsh::encode<B>({c * u(rng), c * u(rng), c * a, c});
    }
    std::vector<B> into_back = b;
    dsh::over_into_back<F, B>(f, into_back);
    std::vector<F> into_front = f;
    dsh::over_into_front<F, B>(into_front, b);
    for (std::size_t i = 0; i < n; ++i) {
      const dsh::rgba32f exact_math = dsh::over(dsh::decode(f[i]), dsh::decode(b[i]));
      REQUIRE(into_back[i] == dsh::encode<B>(exact_math));
      REQUIRE(into_front[i] == dsh::encode<F>(exact_math));
    }
    std::vector<dsh::rgba16f> half(n);
    dsh::convert<dsh::rgba16f, F>(f, half);
    for (std::size_t i = 0; i < n; ++i) REQUIRE(half[i] == dsh::convert<dsh::rgba16f>(f[i]));
  }
}
}  // namespace

TEST_CASE("span kernels are bit-identical to the scalar over for every format pair and length", "[over]") {
  check_kernels_match_scalar<dsh::rgba32f, dsh::rgba32f>();
  check_kernels_match_scalar<dsh::rgba16f, dsh::rgba32f>();
  check_kernels_match_scalar<dsh::rgba8, dsh::rgba32f>();
  check_kernels_match_scalar<dsh::rgba32f, dsh::rgba16f>();
  check_kernels_match_scalar<dsh::rgba16f, dsh::rgba16f>();
  check_kernels_match_scalar<dsh::rgba8, dsh::rgba8>();
  check_kernels_match_scalar<dsh::rgba32f, dsh::rgba8>();
}

// The integer rgba8 kernel (dsh/detail/over_rgba8.hpp) on every channel
// triple (front value, front alpha, back value), valid or not: the same bits
// as the float path, and the exact over correctly rounded, checked in
// integers: |255 out - (255 f + (255 - a_f) b)| <= 127 (the exact value
// times 255; never a tie) unless the exact value exceeds 255 and out saturates.
TEST_CASE("rgba8 over rgba8 in integers equals the float path and rounds the exact over correctly", "[over][rgba8]") {
  std::vector<dsh::rgba8> front(256), back(256), out(256);
  long long mismatches = 0, misrounded = 0;
  for (int fa = 0; fa < 256; ++fa)
    for (int fc = 0; fc < 256; ++fc) {
      for (int bc = 0; bc < 256; ++bc) {
        // r and g carry the triple, b the complement, a the alphas (back alpha bc).
        front[std::size_t(bc)] = {std::uint8_t(fc), std::uint8_t(fc), std::uint8_t(255 - fc), std::uint8_t(fa)};
        back[std::size_t(bc)] = {std::uint8_t(bc), std::uint8_t(255 - bc), std::uint8_t(bc), std::uint8_t(bc)};
      }
      out = back;
      dsh::over_into_back<dsh::rgba8, dsh::rgba8>(front, out);
      for (int bc = 0; bc < 256; ++bc) {
        const dsh::rgba8 f = front[std::size_t(bc)], b = back[std::size_t(bc)], got = out[std::size_t(bc)];
        const dsh::rgba8 float_path = dsh::encode<dsh::rgba8>(dsh::over(dsh::decode(f), dsh::decode(b)));
        mismatches += !(got == float_path);
        const int exact255 = 255 * fc + (255 - fa) * bc;
        const int err = 255 * int(got.r) - exact255;
        misrounded += exact255 <= 255 * 255 ? (err < -127 || err > 127) : got.r != 255;
      }
    }
  CHECK(mismatches == 0);
  CHECK(misrounded == 0);
  // into_front: the same kernel writing the front span.
  std::vector<dsh::rgba8> f2 = front;
  dsh::over_into_front<dsh::rgba8, dsh::rgba8>(f2, back);
  for (std::size_t i = 0; i < 256; ++i)
    REQUIRE(f2[i] == dsh::encode<dsh::rgba8>(dsh::over(dsh::decode(front[i]), dsh::decode(back[i]))));
}

TEST_CASE("out-of-place over and the composite bound", "[over]") {
  const std::vector<dsh::rgba32f> f{{0.5f, 0, 0, 0.5f}}, b{{0, 0, 1, 1}};
  std::vector<dsh::rgba32f> out(1);
  dsh::over<dsh::rgba32f>(f, b, out);
  CHECK(out[0] == dsh::rgba32f{0.5f, 0, 0.5f, 1});
  CHECK(dsh::composite_error_bound<dsh::rgba32f>(1) == 0.0);
  CHECK(dsh::composite_error_bound<dsh::rgba32f>(2) > 0.0);
  CHECK(dsh::composite_error_bound<dsh::rgba32f>(64) < 1e-4);
  CHECK(dsh::composite_error_bound<dsh::rgba32f, dsh::rgba16f>(8, 3) > dsh::composite_error_bound<dsh::rgba32f>(8));
  CHECK(dsh::composite_error_bound<dsh::rgba32f, dsh::rgba16f>(8, 0) == dsh::composite_error_bound<dsh::rgba32f>(8));
  CHECK(dsh::composite_error_bound<dsh::rgba32f, dsh::rgba32f>(8, 5) == dsh::composite_error_bound<dsh::rgba32f>(8));
  CHECK(dsh::composite_error_bound<dsh::rgba16f, dsh::rgba32f>(8, 5) == dsh::composite_error_bound<dsh::rgba16f>(8));
  // Monotone in m.
  for (int m = 1; m < 300; ++m)
    REQUIRE(dsh::composite_error_bound<dsh::rgba8>(m + 1) >= dsh::composite_error_bound<dsh::rgba8>(m));
}
