// The numerically hard compositing cases (docs/numerics.md): each within
// the documented bound against long-double arithmetic.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "dsh/convert.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/plan.hpp"
#include "dsh/serial/execute.hpp"
#include "dsh/serial/front_to_back.hpp"

namespace {
dsh::layout stack(int n) {
  dsh::layout l{.width = 2, .height = 1};
  for (int q = 0; q < n; ++q) {
    l.order.push_back(q);
    l.rects.push_back({0, 0, 2, 1});
  }
  return l;
}

std::vector<dsh::image<dsh::rgba32f>> layers(int n, float alpha) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<dsh::image<dsh::rgba32f>> v;
  for (int q = 0; q < n; ++q) {
    dsh::image<dsh::rgba32f> img(2, 1);
    img.at(0, 0) = {alpha * u(rng), alpha * u(rng), alpha, alpha};
    img.at(1, 0) = {0, alpha, alpha * u(rng), alpha};
    v.push_back(std::move(img));
  }
  return v;
}

// max over the two pixels and colour channels of |err_c| + |err_a|
double norm_error(const dsh::image<dsh::rgba32f>& got, const std::vector<dsh::image<dsh::rgba32f>>& p) {
  double worst = 0;
  for (int x = 0; x < 2; ++x) {
    long double c[4] = {0, 0, 0, 0};
    for (int q = int(p.size()) - 1; q >= 0; --q) {
      const dsh::rgba32f v = p[std::size_t(q)].at(x, 0);
      const long double t = 1.0L - v.a;
      c[0] = v.r + t * c[0];
      c[1] = v.g + t * c[1];
      c[2] = v.b + t * c[2];
      c[3] = v.a + t * c[3];
    }
    const dsh::rgba32f r = got.at(x, 0);
    const long double ea = std::fabs(r.a - c[3]);
    worst = std::max(worst, double(std::max({std::fabs(r.r - c[0]), std::fabs(r.g - c[1]), std::fabs(r.b - c[2])}) + ea));
  }
  return worst;
}
}  // namespace

TEST_CASE("near-opaque layers stay within the bound", "[numerics]") {
  for (double a : {0.999, 0.9999, 0.99999, 1 - 1e-6, 1 - 1e-7}) {
    const auto l = stack(8);
    const auto p = layers(8, float(a));
    for (const dsh::strategy& m : dsh::strategies) {
      const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 2, .tile_rows = 1});
      INFO("alpha " << a << " " << m.name);
      CHECK(norm_error(dsh::serial::composite(l, s, p), p) <= dsh::composite_error_bound<dsh::rgba32f>(8));
      CHECK(norm_error(dsh::serial::composite<dsh::rgba32f, dsh::rgba16f>(l, s, p), p) <=
            dsh::composite_error_bound<dsh::rgba32f, dsh::rgba16f>(8, int(s.tasks.size())));
    }
  }
}

TEST_CASE("10^4 layers of alpha 1e-5 accumulate within the bound", "[numerics]") {
  const auto l = stack(10000);
  const auto p = layers(10000, 1e-5f);
  for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh::method::tree}) {
    const auto img = dsh::serial::composite(l, dsh::make_plan(m, l), p);
    CHECK(img.at(0, 0).a == Approx(1.0 - std::pow(1.0 - double(1e-5f), 10000.0)).epsilon(1e-6));
    CHECK(norm_error(img, p) <= dsh::composite_error_bound<dsh::rgba32f>(10000));
  }
  CHECK(norm_error(dsh::serial::composite_front_to_back(l, p), p) <= dsh::composite_error_bound<dsh::rgba32f>(10000));
}

TEST_CASE("subnormal alphas are flushed to zero by the engines, within the bound", "[numerics]") {
  const auto l = stack(8);
  const auto p = layers(8, 1e-40f);
  const auto img = dsh::serial::composite(l, dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 2, .tile_rows = 1}), p);
  CHECK(img.at(0, 0).a == 0.0f);
  CHECK(norm_error(img, p) <= dsh::composite_error_bound<dsh::rgba32f>(8));
  std::vector<dsh::rgba32f> px{{1e-40f, 0x1p-126f, -0.0f, 0.5f}};
  dsh::detail::flush_subnormals(px);
  CHECK(px[0].r == 0.0f);
  CHECK(px[0].g == 0x1p-126f);
  CHECK(!std::signbit(px[0].b));
  CHECK(px[0].a == 0.5f);
}

namespace {
// The exact front-to-back composite of rgba8 layers as rationals N / 255^m
// (__int128 holds 255^13, so m <= 12), and the norm max_c |err_c| + |err_alpha|
// of pixel x of `got` against it: (|255^m g_c - 255 N_c| + |255^m g_a - 255 N_a|)
// / 255^(m+1), with g the stored integers, computed exactly and divided once.
double exact_norm_error_u8(const dsh::image<dsh::rgba8>& got, const std::vector<dsh::image<dsh::rgba8>>& p, int x) {
  __extension__ typedef __int128 i128;  // GCC and Clang; -Wpedantic wants the marker
  const int m = int(p.size());
  i128 d = 1;  // the denominator of the accumulated back: 255^k
  i128 c[4] = {0, 0, 0, 0};
  for (int q = m - 1; q >= 0; --q) {  // c = f + (255 - a_f)/255 * c_back, over denominator 255 d
    const dsh::rgba8 v = p[std::size_t(q)].at(x, 0);
    const std::uint8_t f[4] = {v.r, v.g, v.b, v.a};
    for (int k = 0; k < 4; ++k) c[k] = i128(f[k]) * d + i128(255 - v.a) * c[k];
    d *= 255;
  }
  // got / 255 - c / d  =  (got * d - 255 c) / (255 d)
  const dsh::rgba8 r = got.at(x, 0);
  const std::uint8_t g[4] = {r.r, r.g, r.b, r.a};
  auto diff = [&](int k) { const i128 e = i128(g[k]) * d - 255 * c[k]; return e < 0 ? -e : e; };
  const i128 ea = diff(3);
  i128 worst = 0;
  for (int k = 0; k < 3; ++k) worst = std::max(worst, diff(k) + ea);
  return double(worst) / double(d) / 255.0;
}
}  // namespace

TEST_CASE("the native 8-bit path stays within (m - 1)/255 of the exact rational composite", "[numerics]") {
  std::mt19937 rng(11);
  // Alphas that stress rounding: tiny, half, near-opaque, opaque, and random.
  const std::vector<int> alphas = {0, 1, 2, 127, 128, 129, 253, 254, 255};
  for (int m : {2, 3, 5, 8, 12}) {
    const auto l = stack(m);
    for (int trial = 0; trial < 40; ++trial) {
      std::vector<dsh::image<dsh::rgba8>> p;
      for (int q = 0; q < m; ++q) {
        dsh::image<dsh::rgba8> img(2, 1);
        for (int x = 0; x < 2; ++x) {
          const int a = trial % 2 ? alphas[rng() % alphas.size()] : int(rng() % 256);
          auto c = [&] { return std::uint8_t(a == 0 ? 0 : int(rng() % unsigned(a + 1))); };
          img.at(x, 0) = {c(), c(), c(), std::uint8_t(a)};
        }
        p.push_back(std::move(img));
      }
      for (const dsh::strategy& s : dsh::strategies) {
        const dsh::schedule sch = dsh::make_plan(s, l, {.tile_columns = 2, .tile_rows = 1});
        const auto got = dsh::serial::composite<dsh::rgba8, dsh::rgba8>(l, sch, p);
        for (int x = 0; x < 2; ++x) {
          INFO("m " << m << " trial " << trial << " " << s.name << " pixel " << x);
          CHECK(exact_norm_error_u8(got, p, x) <= dsh::composite_error_bound<dsh::rgba8>(m));
        }
      }
    }
  }
  CHECK(dsh::composite_error_bound<dsh::rgba8>(1) == 0.0);
  CHECK(dsh::composite_error_bound<dsh::rgba8>(9) == Approx(8.0 / 255));
  CHECK(dsh::composite_error_bound<dsh::rgba8>(9) < dsh::composite_error_bound<dsh::rgba32f, dsh::rgba8>(9, 8));
}

TEST_CASE("float partials rounded to rgba8 once stay within (2m - 1)/255 of the unrounded composite", "[numerics]") {
  // The native 8-bit path with rgba32f partials (options.native_rgba8, the
  // rgba8 wire and an rgba8 result): each partial rounded to rgba8, then the
  // integer over; against the long-double composite of the float partials.
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  double worst = 0;
  for (int m : {1, 2, 3, 5, 8, 12}) {
    const auto l = stack(m);
    for (int trial = 0; trial < 60; ++trial) {
      std::vector<dsh::image<dsh::rgba32f>> p;
      std::vector<dsh::image<dsh::rgba8>> rounded;
      for (int q = 0; q < m; ++q) {
        dsh::image<dsh::rgba32f> img(2, 1);
        for (int x = 0; x < 2; ++x) {
          // odd trials: every channel just below or above a rounding boundary (k + 1/2)/255
          auto near_tie = [&](float cap) {
            const int k = int(rng() % 255u);
            const float v = (float(k) + 0.5f + (rng() % 2 ? 1e-3f : -1e-3f)) / 255.0f;
            return std::min(v, cap);
          };
          const float a = trial % 2 ? near_tie(1.0f) : u(rng);
          auto c = [&] { return trial % 2 ? near_tie(a) : a * u(rng); };
          img.at(x, 0) = {c(), c(), c(), a};
        }
        dsh::image<dsh::rgba8> r(2, 1);
        dsh::convert<dsh::rgba8, dsh::rgba32f>(img.pixels(), r.pixels());
        p.push_back(std::move(img));
        rounded.push_back(std::move(r));
      }
      for (const dsh::strategy& s : dsh::strategies) {
        const dsh::schedule sch = dsh::make_plan(s, l, {.tile_columns = 2, .tile_rows = 1});
        const auto got8 = dsh::serial::composite<dsh::rgba8, dsh::rgba8>(l, sch, rounded);
        dsh::image<dsh::rgba32f> got(2, 1);
        for (int x = 0; x < 2; ++x) {  // decoded exactly enough: k/255 in float is within 3e-8 of k/255
          const dsh::rgba8 v = got8.at(x, 0);
          got.at(x, 0) = {float(v.r) / 255.0f, float(v.g) / 255.0f, float(v.b) / 255.0f, float(v.a) / 255.0f};
        }
        const double e = norm_error(got, p);
        worst = std::max(worst, e * 255.0 / double(2 * m - 1));
        INFO("m " << m << " trial " << trial << " " << s.name);
        CHECK(e <= dsh::rgba8_rounded_composite_error_bound(m) + 1e-7);
      }
    }
  }
  // the bound is reached within a factor 2 on these inputs, not vacuous
  CHECK(worst > 0.5);
  CHECK(dsh::rgba8_rounded_composite_error_bound(1) == Approx(1.0 / 255));
  CHECK(dsh::rgba8_rounded_composite_error_bound(9) == Approx(17.0 / 255));
}
