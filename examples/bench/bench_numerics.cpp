// dsh-bench-numerics — the numerically hard compositing cases of
// docs/numerics.md, measured: error against exact (long double)
// arithmetic next to the documented bound, and the kernels' speed on
// subnormal data. Figures, not assertions (tests/unit/test_numerics.cpp
// asserts the bounds).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dsh/detail/denormals.hpp"
#include "dsh/dsh.hpp"

namespace {

// n ranks all covering one w x h screen, rank q at visibility position q.
dsh::layout stack(int n, int w = 1, int h = 1) {
  dsh::layout l;
  l.width = w;
  l.height = h;
  for (int q = 0; q < n; ++q) {
    l.order.push_back(q);
    l.rects.push_back({0, 0, w, h});
  }
  return l;
}

struct errors {
  double value = 0;   // composited alpha
  double error = 0;   // max over channels of |err_c| + |err_a| vs exact
};

template <dsh::pixel_format Wire>
errors engine_error(const dsh::layout& l, const dsh::schedule& s, const std::vector<dsh::image<dsh::rgba32f>>& partials) {
  const auto img = dsh::serial::composite<dsh::rgba32f, Wire>(l, s, partials);
  long double c[4] = {0, 0, 0, 0};
  for (int q = l.size() - 1; q >= 0; --q) {  // back to front, exactly enough
    const dsh::rgba32f p = partials[std::size_t(q)].at(0, 0);
    const long double t = 1.0L - p.a;
    c[0] = p.r + t * c[0];
    c[1] = p.g + t * c[1];
    c[2] = p.b + t * c[2];
    c[3] = p.a + t * c[3];
  }
  const dsh::rgba32f r = img.at(0, 0);
  const long double ea = std::fabs(r.a - c[3]);
  return {double(r.a), double(std::max({std::fabs(r.r - c[0]), std::fabs(r.g - c[1]), std::fabs(r.b - c[2])}) + ea)};
}

std::vector<dsh::image<dsh::rgba32f>> layers(int n, float alpha, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<dsh::image<dsh::rgba32f>> v;
  for (int q = 0; q < n; ++q) {
    dsh::image<dsh::rgba32f> img(1, 1);
    img.at(0, 0) = {alpha * u(rng), alpha * u(rng), alpha * u(rng), alpha};
    v.push_back(std::move(img));
  }
  return v;
}

double ns_per_pixel(const std::vector<dsh::rgba32f>& front, const std::vector<dsh::rgba32f>& back, bool flush) {
  std::vector<double> t;
  std::vector<dsh::rgba32f> w;
  for (int r = 0; r < 15; ++r) {
    w = back;
    const auto t0 = std::chrono::steady_clock::now();
    if (flush) {
      const dsh::detail::flush_guard g;
      dsh::over_into_back<dsh::rgba32f, dsh::rgba32f>(front, w);
    } else {
      dsh::over_into_back<dsh::rgba32f, dsh::rgba32f>(front, w);
    }
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2] / double(front.size()) * 1e9;
}

}  // namespace

int main() {
  std::printf("dsh-bench-numerics: errors are max over colour channels of |err_c| + |err_a| against long double\n\n");

  std::printf("## Near-opaque layers (8 ranks, every rank alpha = a, DSH-RF / binary swap / tree)\n\n");
  std::printf("| a (float) | method | wire | composited alpha | error | bound |\n|---|---|---|---|---|---|\n");
  for (double a : {0.999, 0.9999, 0.99999, 1 - 1e-6, 1 - 1e-7}) {
    const dsh::layout l = stack(8);
    const auto p = layers(8, float(a), 1);
    for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh::method::tree}) {
      const dsh::schedule s = dsh::make_plan(m, l);
      const errors e32 = engine_error<dsh::rgba32f>(l, s, p);
      const errors e16 = engine_error<dsh::rgba16f>(l, s, p);
      std::printf("| %.9g | %s | rgba32f | %.9g | %.2e | %.2e |\n", double(float(a)), std::string(m.name).c_str(),
                  e32.value, e32.error, dsh::composite_error_bound<dsh::rgba32f>(8));
      std::printf("| %.9g | %s | rgba16f | %.9g | %.2e | %.2e |\n", double(float(a)), std::string(m.name).c_str(),
                  e16.value, e16.error, dsh::composite_error_bound<dsh::rgba32f, dsh::rgba16f>(8, int(s.stage_count()) * 8));
    }
  }

  std::printf("\n## Long faint accumulation: 10^4 layers of alpha 1e-5 (exact alpha 1 - (1 - 1e-5)^10000 = %.9f)\n\n",
              double(1.0L - std::pow(1.0L - (long double)1e-5f, 10000.0L)));
  std::printf("| how | composited alpha | error | bound |\n|---|---|---|---|\n");
  {
    const int n = 10000;
    const dsh::layout l = stack(n);
    const auto p = layers(n, 1e-5f, 2);
    // Serial chain in float, front to back: what a naive accumulation does.
    dsh::rgba32f acc{};
    for (const auto& img : p) acc = dsh::over(acc, img.at(0, 0));
    long double c[4] = {0, 0, 0, 0};
    for (int q = n - 1; q >= 0; --q) {
      const dsh::rgba32f x = p[std::size_t(q)].at(0, 0);
      const long double t = 1.0L - x.a;
      c[0] = x.r + t * c[0];
      c[1] = x.g + t * c[1];
      c[2] = x.b + t * c[2];
      c[3] = x.a + t * c[3];
    }
    const long double ea = std::fabs(acc.a - c[3]);
    const double chain = double(std::max({std::fabs(acc.r - c[0]), std::fabs(acc.g - c[1]), std::fabs(acc.b - c[2])}) + ea);
    std::printf("| serial front-to-back chain, float | %.9g | %.2e | %.2e |\n", double(acc.a), chain,
                dsh::composite_error_bound<dsh::rgba32f>(n));
    for (const dsh::strategy& m : {dsh::method::tree, dsh::method::bswap, dsh::method::dsh_rf}) {
      const dsh::schedule s = dsh::make_plan(m, l);
      const errors e = engine_error<dsh::rgba32f>(l, s, p);
      std::printf("| %s schedule (%d stages), float | %.9g | %.2e | %.2e |\n", std::string(m.name).c_str(),
                  s.stage_count(), e.value, e.error, dsh::composite_error_bound<dsh::rgba32f>(n));
    }
  }

  std::printf("\n## Subnormal alphas: 8 layers of alpha 1e-40 (subnormal in float)\n\n");
  {
    const dsh::layout l = stack(8);
    const auto p = layers(8, 1e-40f, 3);
    const errors e = engine_error<dsh::rgba32f>(l, dsh::make_plan(dsh::method::dsh_rf, l), p);
    std::printf("engine result alpha %.3g (flushed to zero), error %.2e, bound %.2e\n\n", e.value, e.error,
                dsh::composite_error_bound<dsh::rgba32f>(8));
  }
  std::printf("| over_into_back, 64K pixels | normal data | subnormal inputs | subnormal results |\n|---|---|---|---|\n");
  {
    const std::size_t n = 65536;
    const std::vector<dsh::rgba32f> f_normal(n, {0.25f, 0.1f, 0, 0.5f}), b_normal(n, {0.25f, 0.5f, 0.05f, 0.5f});
    const std::vector<dsh::rgba32f> f_sub(n, {0, 0, 0, 1e-40f}), b_sub(n, {1e-40f, 1e-40f, 0, 1e-40f});
    const std::vector<dsh::rgba32f> f_under(n, {0, 0, 0, 1.0f - 0x1p-20f}), b_under(n, {0x1p-120f, 0x1p-120f, 0x1p-120f, 0x1p-120f});
    for (bool flush : {false, true})
      std::printf("| %s | %.2f ns/px | %.2f ns/px | %.2f ns/px |\n", flush ? "FTZ+DAZ (as the engines run)" : "IEEE gradual underflow",
                  ns_per_pixel(f_normal, b_normal, flush), ns_per_pixel(f_sub, b_sub, flush), ns_per_pixel(f_under, b_under, flush));
  }
  return 0;
}
