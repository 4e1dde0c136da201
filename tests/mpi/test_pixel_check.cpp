// The pixel check (options.check_pixels, on by default): no bad pixel gets
// past it, wherever it is. Seeded random scenes, one or two ranks each with
// one or two bad pixels of every kind (NaN, infinity, negative channel,
// alpha > 1, colour > alpha, colour under zero alpha, NaN alpha: the last
// two inactive to over) anywhere on the screen, most inside the rank's
// active rect, for every method, gathered and distributed, loose and tight
// tiles, float partials on the float, binary16 and 8-bit wires, rgba8
// partials on the native 8-bit path and on the float one, and rgba16f
// partials. Every rank must throw the same error, naming each bad rank's
// first bad pixel (row by row) exactly as validate_pixels does, and the
// next good frame must give the image the frame before gave, bit for bit
// (nothing hangs: ctest's timeout). It was written for a check made inside
// the frame's reads, which every part of it had to cover (each part removed
// failed it); the check of record is one sweep before any pixel moves
// (docs/benchmarks.md, "The pixel check inside the frame's reads").
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common.hpp"
#include "dsh/convert.hpp"
#include "dsh/mpi/compositor.hpp"

namespace {

using dsh_mpi_test::checker;
using dsh_mpi_test::scene;

struct planted {
  int rank = -1;
  int x = 0, y = 0;
  dsh::rgba32f value{};
};

// A bad value of kind k (some need alpha kept valid so that only one rule breaks).
dsh::rgba32f bad_value(int k, float keep_alpha) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  switch (k % 7) {
    case 0: return {nan, 0, 0, keep_alpha};
    case 1: return {0, 0, 0, nan};  // NaN alpha: inactive to over, so only a full read sees it
    case 2: return {0, inf, 0, 1};
    case 3: return {0, 0, -0.25f, 0.5f};
    case 4: return {0.5f, 0, 0, 1.5f};
    case 5: return {0.75f, 0.1f, 0, 0.5f};
    default: return {0.25f, 0, 0, 0};  // colour under zero alpha: inactive too
  }
}

// The 8-bit bad values (bytes cannot hold NaN or alpha > 1).
dsh::rgba8 bad_value8(int k) { return k % 2 ? dsh::rgba8{200, 0, 0, 100} : dsh::rgba8{0, 0, 9, 0}; }

enum class input { f32, f32_wire16, f32_wire8, rgba8_native, rgba8_float, f16 };

const char* name_of(input i) {
  switch (i) {
    case input::f32: return "rgba32f";
    case input::f32_wire16: return "rgba32f, rgba16f wire";
    case input::f32_wire8: return "rgba32f, rgba8 wire";
    case input::rgba8_native: return "rgba8, native";
    case input::rgba8_float: return "rgba8, float path";
    default: return "rgba16f";
  }
}

// The bytes of an image (none when it stands for pixels held elsewhere).
void append_bytes(const dsh::any_image& a, std::vector<unsigned char>& out) {
  if (a.elsewhere()) return;
  a.visit([&](const auto& img) {
    const auto* b = reinterpret_cast<const unsigned char*>(img.pixels().data());
    out.insert(out.end(), b, b + img.pixels().size_bytes());
  });
}

// Composites `frame` converted to P and returns the error text ("" if none);
// `bytes` gets the frame's image and owned pieces, as this rank holds them.
template <class P>
std::string composite_as(dsh::mpi::compositor& c, const dsh::image<dsh::rgba32f>& frame, int position,
                         std::vector<unsigned char>& bytes) {
  try {
    dsh::image<P> local(frame.bounds());
    dsh::convert<P, dsh::rgba32f>(frame.pixels(), local.pixels());
    const dsh::mpi::frame f = c.composite(local.const_view(), position);
    bytes.clear();
    append_bytes(f.final_image, bytes);
    for (const dsh::any_image& piece : f.owned) append_bytes(piece, bytes);
  } catch (const dsh::error& e) {
    return e.what();
  }
  return {};
}

// validate_pixels' error for frame converted to P ("" if it is valid input).
template <class P>
std::string first_bad_pixel(const dsh::image<dsh::rgba32f>& frame, int rank) {
  dsh::image<P> as(frame.bounds());
  dsh::convert<P, dsh::rgba32f>(frame.pixels(), as.pixels());
  try {
    dsh::validate_pixels(as.const_view(), rank);
  } catch (const dsh::error& e) {
    return e.what();
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  checker check{me};
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 12;
  int frames = 0, errors_seen = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const scene s = dsh_mpi_test::make_scene(unsigned(seed) * 31u + 7u, n, 48);
    std::mt19937 g(unsigned(seed) * 977u + unsigned(n));
    auto uniform = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(g); };
    // One or two bad ranks, one or two bad pixels each, mostly inside the rank's active rect.
    std::vector<planted> plants;
    const int bad_ranks = n >= 2 && uniform(0, 2) == 0 ? 2 : 1;
    const int first_bad = uniform(0, n - 1);
    for (int b = 0; b < bad_ranks; ++b) {
      const int q = (first_bad + b) % n;
      const dsh::rect r = dsh::active_bounds(s.frames[std::size_t(q)].const_view());
      const int pixels = uniform(1, 2);
      for (int i = 0; i < pixels; ++i) {
        planted p;
        p.rank = q;
        if (!r.empty() && uniform(0, 3) != 0) {
          p.x = uniform(r.x0, r.x1 - 1), p.y = uniform(r.y0, r.y1 - 1);
        } else {
          p.x = uniform(0, s.width - 1), p.y = uniform(0, s.height - 1);
        }
        p.value = bad_value(uniform(0, 6), 0.5f);
        plants.push_back(p);
      }
    }
    const int tx = 1 + seed % 4, ty = 1 + (seed / 2) % 3;
    for (const input in : {input::f32, input::f32_wire16, input::f32_wire8, input::rgba8_native, input::rgba8_float,
                           input::f16}) {
      const bool eight = in == input::rgba8_native || in == input::rgba8_float;
      // The poisoned frames (8-bit: values whose bytes are bad), and what
      // validate_pixels says of each bad rank's in the input's format.
      std::vector<dsh::image<dsh::rgba32f>> poisoned = s.frames;
      std::vector<std::string> expected(static_cast<std::size_t>(n));
      for (const planted& p : plants)
        poisoned[std::size_t(p.rank)].at(p.x, p.y) = eight ? dsh::decode(bad_value8(p.x + p.y)) : p.value;
      for (int q = 0; q < n; ++q) {
        const dsh::image<dsh::rgba32f>& f = poisoned[std::size_t(q)];
        expected[std::size_t(q)] = eight ? first_bad_pixel<dsh::rgba8>(f, q)
                                   : in == input::f16 ? first_bad_pixel<dsh::rgba16f>(f, q)
                                                      : first_bad_pixel<dsh::rgba32f>(f, q);
      }
      std::string want;
      for (int q = 0; q < n; ++q)
        if (!expected[std::size_t(q)].empty()) want += (want.empty() ? "" : "; also ") + expected[std::size_t(q)];
      for (const dsh::strategy& m : dsh::strategies)
        for (const bool gathered : {true, false})
          for (const bool tight : {false, true}) {
            dsh::mpi::options o{.method = m, .tiles = {tx, ty}, .width = s.width, .height = s.height};
            o.result = gathered ? dsh::mpi::result::gather(seed % n) : dsh::mpi::result::distributed();
            o.tight_tiles = tight;
            o.encoding = seed % 3 == 0 ? dsh::encoding::raw : dsh::encoding::active_runs;
            if (in == input::f32_wire16) o.wire = dsh::format::rgba16f;
            if (in == input::f32_wire8) o.wire = dsh::format::rgba8;
            if (eight) o.wire = dsh::format::rgba8, o.final_format = dsh::format::rgba8;
            o.native_rgba8 = in != input::rgba8_float;
            const std::string label = "seed " + std::to_string(seed) + " " + std::string(m.name) + " " + name_of(in) +
                                      (gathered ? " gathered" : " distributed") + (tight ? " tight" : " loose");
            dsh::mpi::compositor c(MPI_COMM_WORLD, o);
            const int position = s.order[std::size_t(me)];
            std::vector<unsigned char> before, bad_bytes, after;
            auto run = [&](const dsh::image<dsh::rgba32f>& frame, std::vector<unsigned char>& bytes) {
              ++frames;
              if (eight) return composite_as<dsh::rgba8>(c, frame, position, bytes);
              if (in == input::f16) return composite_as<dsh::rgba16f>(c, frame, position, bytes);
              return composite_as<dsh::rgba32f>(c, frame, position, bytes);
            };
            const std::string good1 = run(s.frames[std::size_t(me)], before);
            check(good1.empty(), label + ": good frame failed: " + good1);
            const std::string bad = run(poisoned[std::size_t(me)], bad_bytes);
            if (bad == want) ++errors_seen;
            check(bad == want, label + ": got \"" + bad + "\", want \"" + want + "\"");
            const std::string good2 = run(s.frames[std::size_t(me)], after);
            check(good2.empty(), label + ": good frame after the bad one failed: " + good2);
            check(before == after, label + ": the good frame after the bad one differs from the one before");
          }
    }
  }
  const int failed = check.total(MPI_COMM_WORLD);
  if (me == 0)
    std::printf("test_pixel_check: %d ranks, %d seeds, %d frames, %d bad frames reported as expected, %s\n", n, seeds,
                frames, errors_seen, failed ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return failed ? 1 : 0;
}
