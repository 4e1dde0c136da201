// dsh-bench-core — figures for the pure layer: planning cost and the over
// kernels' throughput. Prints figures only (no pass/fail); every ratio is
// against a baseline measured in the same process, interleaved run by run,
// because this machine's speed drifts.
//
//   planning: block-grid layouts (n = 64 ... 1024 ranks, 512x512 screen,
//             24 views 15 degrees apart), median time of make_plan() per view;
//             "dsh-rf own": the slowest rank planning only its own tiles, as
//             the MPI compositor's ranks do (dsh/participation.hpp).
//   kernels:  over_into_back / over_into_front / convert on 512x512 pixels,
//             median of interleaved repetitions, and the ratio to std::memcpy
//             of the same image (n pixels of the accumulation format).
//   spans:    the same 512x512 pixels blended as consecutive spans of 4, 16,
//             48 and 512 pixels, one kernel call per span (composite_piece
//             calls a kernel per run of active pixels, 41 pixels on average
//             on the benchmark CT), as ns/px and the ratio to one long span.
//   encode:   the active-runs encoder (dsh::build_message, one 512x512
//             piece) on rows of alternating active and transparent spans of
//             random lengths, 4, 16, 48 and 512 pixels on average, as ns/px and the ratio to a memcpy of
//             the image: the pass every sending rank makes per message.
//   The first line says which SIMD instructions the build targets.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <iterator>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "dsh/dsh.hpp"
#include "dsh/scene.hpp"

namespace {

using clock_type = std::chrono::steady_clock;

double seconds_of(const std::function<void()>& fn) {
  const auto t0 = clock_type::now();
  fn();
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// Block grid with at most a factor 2 between axes, as in the paper.
std::array<int, 3> grid_for(int n) {
  std::array<int, 3> g{1, 1, 1};
  int a = 0;
  while (g[0] * g[1] * g[2] < n) {
    g[std::size_t(a)] *= 2;
    a = (a + 1) % 3;
  }
  return g;
}

void bench_planning(bool quick) {
  std::printf("== planning cost (512x512 screen, orbit of 24 views, median per view)\n");
  std::printf("%6s %8s %10s %10s %10s %10s %10s %10s %14s\n", "n", "D", "dsh-rf ms", "dsh-sf ms", "bswap ms", "radixk ms",
              "direct ms", "tree ms", "dsh-rf own ms");
  const std::vector<int> ns = quick ? std::vector<int>{64, 1024} : std::vector<int>{64, 256, 1024};
  for (int n : ns) {
    const auto g = grid_for(n);
    const dsh::block_grid grid = dsh::uniform_grid(dsh::box{{0, 0, 0}, {512, 512, 269}}, g[0], g[1], g[2]);
    for (int tiles_per_side : {8, 32}) {
      std::vector<double> t[7];  // the six strategies, then dsh-rf per rank
      for (int view = 0; view < 24; ++view) {
        dsh::orbit o;
        o.azimuth_deg = 15.0 * view;
        o.elevation_deg = 10;
        const dsh::layout l = dsh::block_layout(grid, dsh::orbit_camera(grid.bounds().lo, grid.bounds().hi, 512, 512, o));
        const dsh::plan_options po{tiles_per_side, tiles_per_side, {}};
        int mi = 0;
        for (const dsh::strategy& m : dsh::strategies) {
          std::vector<double> reps;
          for (int r = 0; r < (quick ? 2 : 5); ++r) {
            std::size_t tasks = 0;
            reps.push_back(seconds_of([&] { tasks = dsh::make_plan(m, l, po).tasks.size(); }));
            if (tasks == std::size_t(-1)) std::printf("?");
          }
          t[mi++].push_back(median(reps) * 1e3);
        }
        // What the MPI compositor's ranks plan: each only the tiles it takes
        // part in (dsh/participation.hpp); the slowest rank of the view.
        const dsh::tiling tl(512, 512, tiles_per_side, tiles_per_side);
        double slowest = 0;
        for (int q = 0; q < n; ++q) {
          dsh::plan_options own = po;
          std::vector<double> reps;
          for (int r = 0; r < (quick ? 2 : 5); ++r)
            reps.push_back(seconds_of([&] {
              own.only_tiles = dsh::tiles_taking_part(dsh::method::dsh_rf, l, tl, q);
              if (dsh::make_plan(dsh::method::dsh_rf, l, own).tasks.size() == std::size_t(-1)) std::printf("?");
            }));
          slowest = std::max(slowest, median(reps));
        }
        t[6].push_back(slowest * 1e3);
      }
      std::printf("%6d %8d", n, tiles_per_side * tiles_per_side);
      for (int i = 0; i < 6; ++i) std::printf(" %10.3f", median(t[i]));
      std::printf(" %14.3f\n", median(t[6]));
    }
  }
}

template <dsh::pixel_format P>
std::vector<P> random_pixels(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<P> v(n);
  for (auto& p : v) {
    const float a = u(rng);
    p = dsh::encode<P>(dsh::rgba32f{a * u(rng), a * u(rng), a * u(rng), a});
  }
  return v;
}

template <dsh::pixel_format Front, dsh::pixel_format Back>
void bench_kernel(const char* name, std::size_t n, int reps) {
  const auto front = random_pixels<Front>(n, 1);
  const auto back0 = random_pixels<Back>(n, 2);
  std::vector<Back> back = back0, copy_dst(n);
  std::vector<double> t_over, t_copy;
  for (int r = 0; r < reps; ++r) {
    std::memcpy(back.data(), back0.data(), n * sizeof(Back));
    t_over.push_back(seconds_of([&] { dsh::over_into_back<Front, Back>(front, back); }));
    t_copy.push_back(seconds_of([&] { std::memcpy(copy_dst.data(), back0.data(), n * sizeof(Back)); }));
  }
  const double to = median(t_over), tc = median(t_copy);
  const double bytes = double(n) * double(sizeof(Front) + 2 * sizeof(Back));  // read front, read+write back
  std::printf("%-34s %8.3f ns/px %8.2f GB/s   %6.2fx memcpy of the %s image (%.2f ns/px)\n", name, to / double(n) * 1e9,
              bytes / to * 1e-9, to / tc, std::string(dsh::pixel_traits<Back>::name).c_str(), tc / double(n) * 1e9);
}

template <dsh::pixel_format To, dsh::pixel_format From>
void bench_convert(const char* name, std::size_t n, int reps) {
  const auto src = random_pixels<From>(n, 3);
  std::vector<To> dst(n);
  std::vector<From> copy_dst(n);
  std::vector<double> t_conv, t_copy;
  for (int r = 0; r < reps; ++r) {
    t_conv.push_back(seconds_of([&] { dsh::convert<To, From>(src, dst); }));
    t_copy.push_back(seconds_of([&] { std::memcpy(copy_dst.data(), src.data(), n * sizeof(From)); }));
  }
  const double tv = median(t_conv), tc = median(t_copy);
  std::printf("%-34s %8.3f ns/px %8.2f GB/s   %6.2fx memcpy of the %s image\n", name, tv / double(n) * 1e9,
              double(n) * double(sizeof(From) + sizeof(To)) / tv * 1e-9, tv / tc,
              std::string(dsh::pixel_traits<From>::name).c_str());
}

// One kernel call per span of `span` pixels over the whole image, against
// one call for all of it, interleaved run by run.
template <dsh::pixel_format Front, dsh::pixel_format Back>
void bench_spans(const char* name, std::size_t n, int reps) {
  const auto front = random_pixels<Front>(n, 1);
  const auto back0 = random_pixels<Back>(n, 2);
  std::vector<Back> back = back0;
  const std::span<const Front> f(front);
  const std::span<Back> b(back);
  std::printf("%-34s", name);
  std::vector<double> t_long;
  const std::size_t spans[] = {4, 16, 48, 512};
  std::vector<double> t_span[std::size(spans)];
  for (int r = 0; r < reps; ++r) {
    std::memcpy(back.data(), back0.data(), n * sizeof(Back));
    t_long.push_back(seconds_of([&] { dsh::over_into_back<Front, Back>(f, b); }));
    for (std::size_t k = 0; k < std::size(spans); ++k) {
      const std::size_t len = spans[k];
      std::memcpy(back.data(), back0.data(), n * sizeof(Back));
      t_span[k].push_back(seconds_of([&] {
        for (std::size_t i = 0; i + len <= n; i += len) dsh::over_into_back<Front, Back>(f.subspan(i, len), b.subspan(i, len));
      }));
    }
  }
  const double tl = median(t_long) / double(n) * 1e9;
  for (std::size_t k = 0; k < std::size(spans); ++k) {
    const double t = median(t_span[k]) / double(n / spans[k] * spans[k]) * 1e9;
    std::printf("  %4zu px %6.3f ns/px %5.2fx", spans[k], t, t / tl);
  }
  std::printf("   long %6.3f ns/px\n", tl);
}

void bench_kernels(bool quick) {
  const std::size_t n = 512 * 512;
  const int reps = quick ? 11 : 41;
  std::printf("== over kernels, %zu pixels (512x512), median of %d interleaved runs\n", n, reps);
#if defined(__F16C__)
  std::printf("   (rgba16f conversions use F16C instructions)\n");
#endif
  bench_kernel<dsh::rgba32f, dsh::rgba32f>("over_into_back rgba32f -> rgba32f", n, reps);
  bench_kernel<dsh::rgba16f, dsh::rgba32f>("over_into_back rgba16f -> rgba32f", n, reps);
  bench_kernel<dsh::rgba8, dsh::rgba32f>("over_into_back rgba8 -> rgba32f", n, reps);
  bench_kernel<dsh::rgba16f, dsh::rgba16f>("over_into_back rgba16f -> rgba16f", n, reps);
  bench_kernel<dsh::rgba8, dsh::rgba8>("over_into_back rgba8 -> rgba8", n, reps);
  bench_convert<dsh::rgba16f, dsh::rgba32f>("convert rgba32f -> rgba16f", n, reps);
  bench_convert<dsh::rgba8, dsh::rgba32f>("convert rgba32f -> rgba8", n, reps);
  std::printf("== over kernels on spans of a given length (one call per span), %zu pixels, median of %d runs\n", n, reps);
  bench_spans<dsh::rgba32f, dsh::rgba32f>("over_into_back rgba32f -> rgba32f", n, reps);
  bench_spans<dsh::rgba16f, dsh::rgba32f>("over_into_back rgba16f -> rgba32f", n, reps);
  bench_spans<dsh::rgba8, dsh::rgba32f>("over_into_back rgba8 -> rgba32f", n, reps);
  bench_spans<dsh::rgba16f, dsh::rgba16f>("over_into_back rgba16f -> rgba16f", n, reps);
  bench_spans<dsh::rgba8, dsh::rgba8>("over_into_back rgba8 -> rgba8", n, reps);
}

// The partial's input pass: active_bounds (scans each row in from both ends)
// against checked_active_bounds (options.check_pixels: every pixel checked,
// then the same scan), on a 512x512 view whose middle `fill` of each row is
// active (the rest transparent), interleaved run by run, with a memcpy of the
// view for scale; and what the check would cost fused into the pass that
// reads the active pixels anyway (a row copy, checked or not).
template <dsh::pixel_format P>
void bench_scan(const char* name, double fill, int reps) {
  const int w = 512, h = 512;
  dsh::image<P> img(w, h);
  const auto pixels = random_pixels<P>(std::size_t(w) * std::size_t(h), 5);
  const int x0 = int(w * (1 - fill) / 2), x1 = w - x0;
  for (int y = 0; y < h; ++y)
    for (int x = x0; x < x1; ++x) img.at(x, y) = pixels[std::size_t(y * w + x)];
  std::vector<P> copy(img.pixels().size());
  std::vector<double> t_plain, t_checked, t_copy, t_rows, t_checked_rows;
  dsh::rect sink{};
  int bad = 0;
  const dsh::image_view<const P> v = img.const_view();
  // The active part of each row copied out, as the engine's fill and encode
  // read it; and the same with each row checked first, while it is in L1
  // (the check fused into the pass that reads the pixels anyway).
  auto copy_rows = [&](bool check) {
    for (int y = 0; y < h; ++y) {
      const auto row = v.row(y, x0, x1);
      if (check) bad += dsh::detail::first_invalid<P>(row.data(), int(row.size())) < int(row.size());
      std::memcpy(copy.data() + std::size_t(y) * std::size_t(w), row.data(), row.size_bytes());
    }
  };
  for (int r = 0; r < reps; ++r) {
    t_plain.push_back(seconds_of([&] { sink = dsh::active_bounds(img.const_view()); }));
    t_checked.push_back(seconds_of([&] { sink = dsh::checked_active_bounds(img.const_view(), 0); }));
    t_copy.push_back(seconds_of([&] { std::memcpy(copy.data(), img.pixels().data(), img.pixels().size_bytes()); }));
    t_rows.push_back(seconds_of([&] { copy_rows(false); }));
    t_checked_rows.push_back(seconds_of([&] { copy_rows(true); }));
  }
  const double tp = median(t_plain), tc = median(t_checked), tm = median(t_copy);
  const double tr = median(t_rows), tcr = median(t_checked_rows);
  std::printf("%-10s %3.0f %% active: bounds %7.1f us, checked bounds %7.1f us (+%6.1f us), memcpy %7.1f us   [%d,%d,%d,%d]\n",
              name, fill * 100, tp * 1e6, tc * 1e6, (tc - tp) * 1e6, tm * 1e6, sink.x0, sink.y0, sink.x1, sink.y1);
  std::printf("%-10s %3.0f %% active: row copy %7.1f us, checked row copy %7.1f us (+%6.1f us: the check fused)%s\n", name,
              fill * 100, tr * 1e6, tcr * 1e6, (tcr - tr) * 1e6, bad ? "  (bad pixels!)" : "");
}

void bench_scans(bool quick) {
  const int reps = quick ? 11 : 41;
  std::printf("== the input pass on a 512x512 view: active bounds with and without the pixel check, median of %d runs\n",
              reps);
  for (const double fill : {0.25, 0.75, 1.0}) {
    bench_scan<dsh::rgba32f>("rgba32f", fill, reps);
    bench_scan<dsh::rgba8>("rgba8", fill, reps);
  }
}

// build_message's active-runs encoding of one 512x512 piece whose rows
// alternate active and transparent spans of random lengths, 1 to 2 span - 1
// pixels (span on average), against a memcpy of the image, interleaved run
// by run.
template <dsh::pixel_format P>
void bench_encode(const char* name, int reps) {
  const int w = 512, h = 512;
  const std::size_t n = std::size_t(w) * std::size_t(h);
  const auto pixels = random_pixels<P>(n, 7);
  std::printf("%-10s", name);
  for (const int span : {4, 16, 48, 512}) {
    dsh::image<P> img(w, h);
    std::mt19937 rng{unsigned(span)};
    std::uniform_int_distribution<int> length(1, 2 * span - 1);
    for (int y = 0; y < h; ++y) {
      bool active = rng() % 2 != 0;
      for (int x = 0; x < w; active = !active) {
        const int end = std::min(w, x + length(rng));
        for (; x < end; ++x)
          if (active) img.at(x, y) = pixels[std::size_t(y * w + x)];
      }
    }
    const std::vector<dsh::rect> regions{img.bounds()};
    std::vector<P> scratch;
    std::vector<P> copy(n);
    dsh::byte_buffer msg;
    std::vector<double> t_encode, t_copy;
    for (int r = 0; r < reps; ++r) {
      t_encode.push_back(seconds_of([&] {
        dsh::build_message<P, P>(msg, img.const_view(), regions, dsh::encoding::active_runs, scratch);
      }));
      t_copy.push_back(seconds_of([&] { std::memcpy(copy.data(), img.pixels().data(), img.pixels().size_bytes()); }));
    }
    const double te = median(t_encode), tc = median(t_copy);
    std::printf("  %3d px %6.3f ns/px %5.2fx memcpy", span, te / double(n) * 1e9, te / tc);
  }
  std::printf("\n");
}

void bench_encodes(bool quick) {
  const int reps = quick ? 11 : 41;
  std::printf("== the active-runs encoder on a 512x512 piece, rows of alternating active and transparent spans "
              "(mean length), median of %d runs\n",
              reps);
  bench_encode<dsh::rgba8>("rgba8", reps);
  bench_encode<dsh::rgba16f>("rgba16f", reps);
  bench_encode<dsh::rgba32f>("rgba32f", reps);
}

// The SIMD instruction sets this build targets (the kernels' paths follow them).
const char* simd_paths() {
#if defined(__AVX2__) && defined(__F16C__)
  return "AVX2 + F16C (rgba8 over: AVX2 integer; rgba16f: F16C)";
#elif defined(__AVX2__)
  return "AVX2 (rgba8 over: AVX2 integer)";
#elif defined(__F16C__)
  return "SSE2 + F16C (rgba8 over: SSE2 integer; rgba16f: F16C)";
#elif defined(__SSE2__)
  return "SSE2 (rgba8 over: SSE2 integer; rgba16f: branch-free scalar code, vectorized by GCC)";
#else
  return "none (scalar kernels)";
#endif
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  if (argc > 1 && !quick) {
    std::fprintf(stderr, "usage: dsh-bench-core [--quick]\n");
    return 2;
  }
  std::printf("dsh-bench-core: figures from this machine, this run (not test assertions)\n");
  std::printf("SIMD: %s\n", simd_paths());
  bench_planning(quick);
  bench_kernels(quick);
  bench_scans(quick);
  bench_encodes(quick);
  return 0;
}
