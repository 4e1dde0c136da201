// A renderer's frame loop, built against the installed package (dsh::mpi)
// under the consumer test's strict warnings. Each rank draws a translucent
// disc that moves from frame to frame, on a screen whose size and background
// change (a window resized, a scene switched), and hands it over the way
// renderers hold their pixels:
//   - an 8-bit GL readback: the whole screen, bottom row first, rows padded,
//     seen through dsh::flipped_view of its bounding rect (no copy);
//   - a float buffer holding only its bounding rect, rows padded, seen
//     through an image_view with a stride.
// One compositor per input kind, reconfigured every frame, with the frame
// number in each call; gathered on the last rank and distributed. Every pixel
// of every frame is checked against a front-to-back composite in double of
// the same inputs: the gathered image on its root, and, distributed, every
// rank's pieces, whose rects must cover the screen once.
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <dsh/mpi/compositor.hpp>

namespace {

struct frame_setup {
  int width, height;
  dsh::rgba32f background;
};

// Rank q's disc in frame k: its bounding rect and its premultiplied colour.
dsh::rect disc_rect(int k, int q, const frame_setup& f) {
  const int r = std::max(3, std::min(f.width, f.height) / 4);
  const int cx = (f.width / 4 + 13 * q + 7 * k) % f.width, cy = (f.height / 3 + 9 * q + 5 * k) % f.height;
  return dsh::intersect(dsh::rect{cx - r, cy - r, cx + r, cy + r}, dsh::rect{0, 0, f.width, f.height});
}
bool in_disc(int k, int q, const frame_setup& f, int x, int y) {
  const dsh::rect b = disc_rect(k, q, f);
  const int r = std::max(3, std::min(f.width, f.height) / 4);
  const int cx = (f.width / 4 + 13 * q + 7 * k) % f.width, cy = (f.height / 3 + 9 * q + 5 * k) % f.height;
  return b.contains(x, y) && (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r;
}
dsh::rgba32f disc_colour(int q) {
  const float a = 0.25f + 0.125f * float(q % 4);
  return {a * float(q % 3 == 0), a * float(q % 3 == 1), a * float(q % 3 == 2 ? 1 : 0) * 0.5f, a};
}

// The exact composite of every rank's pixel (x, y), front to back in double,
// then the background; `pixel(q)` is rank q's input value there.
template <class Pixel>
std::array<double, 4> reference(int n, const std::vector<int>& rank_at, const frame_setup& f, Pixel pixel) {
  std::array<double, 4> acc{0, 0, 0, 0};
  for (int pos = 0; pos < n; ++pos) {
    const dsh::rgba32f p = pixel(rank_at[std::size_t(pos)]);
    const double t = 1.0 - acc[3];
    acc = {acc[0] + t * p.r, acc[1] + t * p.g, acc[2] + t * p.b, acc[3] + t * p.a};
  }
  const double t = 1.0 - acc[3];
  const dsh::rgba32f& b = f.background;
  return {acc[0] + t * b.r, acc[1] + t * b.g, acc[2] + t * b.b, acc[3] + t * b.a};
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const int root = n - 1;
  const frame_setup frames[] = {{96, 64, {}}, {128, 96, {0.1f, 0.2f, 0.3f, 1.0f}}, {80, 60, {0.1f, 0.2f, 0.3f, 1.0f}},
                                {128, 96, {}}, {31, 17, {0.5f, 0.5f, 0.5f, 1.0f}}};
  long long checked = 0, wrong = 0;
  int failures = 0;
  try {
    dsh::mpi::compositor gl(MPI_COMM_WORLD, {.width = 1, .height = 1});
    dsh::mpi::compositor fl(MPI_COMM_WORLD, {.width = 1, .height = 1});
    dsh::mpi::frame gl_frame, fl_frame;
    for (int k = 0; k < int(std::size(frames)); ++k) {
      const frame_setup& f = frames[k];
      std::vector<int> rank_at(static_cast<std::size_t>(n));  // visibility position -> rank
      for (int q = 0; q < n; ++q) rank_at[std::size_t((q + k) % n)] = q;
      const int position = (me + k) % n;
      // This rank's GL readback (bottom row first, 5 pixels of padding per row).
      const dsh::rect mine = disc_rect(k, me, f);
      const std::ptrdiff_t gl_pitch = f.width + 5;
      std::vector<dsh::rgba8> readback(static_cast<std::size_t>(gl_pitch * f.height));
      // Its float buffer: only the bounding rect, 3 pixels of padding per row.
      const std::ptrdiff_t fl_pitch = mine.width() + 3;
      std::vector<dsh::rgba32f> floats(static_cast<std::size_t>(std::max<std::ptrdiff_t>(fl_pitch * mine.height(), 1)));
      for (int y = mine.y0; y < mine.y1; ++y)
        for (int x = mine.x0; x < mine.x1; ++x) {
          if (!in_disc(k, me, f, x, y)) continue;
          const dsh::rgba32f c = disc_colour(me);
          readback[std::size_t((f.height - 1 - y) * gl_pitch + x)] = dsh::convert<dsh::rgba8>(c);
          floats[std::size_t((y - mine.y0) * fl_pitch + (x - mine.x0))] = c;
        }
      const dsh::image_view<const dsh::rgba8> gl_view = dsh::flipped_view<const dsh::rgba8>(
          readback.data(), f.width, f.height, gl_pitch, mine);
      const dsh::image_view<const dsh::rgba32f> fl_view(mine.empty() ? nullptr : floats.data(), mine, fl_pitch);
      auto input = [&](bool eight, int q, int x, int y) {
        if (!in_disc(k, q, f, x, y)) return dsh::rgba32f{};
        return eight ? dsh::decode(dsh::convert<dsh::rgba8>(disc_colour(q))) : disc_colour(q);
      };
      for (const bool gather : {true, false})
        for (const bool eight : {true, false}) {
          dsh::mpi::options o{.method = k % 2 == 0 ? dsh::method::dsh_rf : dsh::method::dsh_sf, .tiles = {4, 3},
                              .wire = eight ? dsh::format::rgba8 : dsh::format::rgba16f,
                              .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                              .width = f.width, .height = f.height,
                              .final_format = eight ? dsh::format::rgba8 : dsh::format::rgba32f,
                              .background = f.background};
          dsh::mpi::compositor& c = eight ? gl : fl;
          dsh::mpi::frame& out = eight ? gl_frame : fl_frame;
          c.reconfigure(o);
          if (eight)
            c.composite_into(gl_view, position, out, k);
          else
            c.composite_into(fl_view, position, out, k);
          // Tolerances: native 8-bit compositing of n layers and the
          // background (composite_error_bound<rgba8, rgba8>, plus one
          // rounding); rgba16f on the wire, float result.
          const double tol = eight ? double(n + 1) / 255.0 + 1e-6 : 4.0 * double(n) / 2048.0;
          auto check_piece = [&](const dsh::any_image& piece) {
            piece.visit([&](const auto& img) {
              const dsh::rect b = img.bounds();
              for (int y = b.y0; y < b.y1; ++y)
                for (int x = b.x0; x < b.x1; ++x) {
                  const std::array<double, 4> want =
                      reference(n, rank_at, f, [&](int q) { return input(eight, q, x, y); });
                  const dsh::rgba32f got = dsh::decode(img.at(x, y));
                  const double e = std::max({std::abs(got.r - want[0]), std::abs(got.g - want[1]),
                                             std::abs(got.b - want[2]), std::abs(got.a - want[3])});
                  ++checked;
                  if (e > tol && wrong++ < 5)
                    std::fprintf(stderr, "rank %d: frame %d %s %s: pixel (%d,%d) off by %.3g (tolerance %.3g)\n", me, k,
                                 gather ? "gathered" : "distributed", eight ? "GL rgba8" : "float rect", x, y, e, tol);
                }
            });
          };
          if (gather && me == root) {
            if (out.final_image.bounds() != dsh::rect{0, 0, f.width, f.height}) {
              std::fprintf(stderr, "frame %d: the gathered image is not the %dx%d screen\n", k, f.width, f.height);
              ++failures;
            }
            check_piece(out.final_image);
          }
          if (!gather) {
            for (const dsh::any_image& piece : out.owned) check_piece(piece);
            // The pieces' rects, on the root: the screen, each pixel once.
            std::vector<int> rects;
            for (const dsh::any_image& piece : out.owned) {
              const dsh::rect b = piece.bounds();
              rects.insert(rects.end(), {b.x0, b.y0, b.x1, b.y1});
            }
            int count = int(rects.size());
            std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
            MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, root, MPI_COMM_WORLD);
            int total = 0;
            for (int q = 0; q < n; ++q) {
              displs[std::size_t(q)] = total;
              total += counts[std::size_t(q)];
            }
            std::vector<int> all(static_cast<std::size_t>(std::max(total, 1)));
            MPI_Gatherv(rects.data(), count, MPI_INT, all.data(), counts.data(), displs.data(), MPI_INT, root,
                        MPI_COMM_WORLD);
            if (me == root) {
              std::vector<int> owners(static_cast<std::size_t>(f.width * f.height), 0);
              for (int e = 0; e + 3 < total; e += 4)
                for (int y = all[std::size_t(e + 1)]; y < all[std::size_t(e + 3)]; ++y)
                  for (int x = all[std::size_t(e)]; x < all[std::size_t(e + 2)]; ++x)
                    ++owners[std::size_t(y * f.width + x)];
              const auto not_once = std::count_if(owners.begin(), owners.end(), [](int v) { return v != 1; });
              if (not_once != 0) {
                std::fprintf(stderr, "frame %d %s: %ld pixels not owned exactly once\n", k, eight ? "GL rgba8" : "float",
                             long(not_once));
                ++failures;
              }
            }
          }
        }
    }
  } catch (const dsh::error& e) {
    std::fprintf(stderr, "rank %d: %s\n", me, e.what());
    ++failures;
  }
  long long sums[3] = {checked, wrong, failures}, all[3] = {0, 0, 0};
  MPI_Allreduce(sums, all, 3, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  const bool ok = all[1] == 0 && all[2] == 0 && all[0] > 0;
  if (me == 0)
    std::printf("consumer-renderer %s: %d ranks, %zu frames, %lld pixels checked, %lld wrong\n", ok ? "ok" : "FAILED", n,
                std::size(frames), all[0], all[1]);
  MPI_Finalize();
  return ok ? 0 : 1;
}
