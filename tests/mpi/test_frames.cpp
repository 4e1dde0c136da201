// The compositor frame after frame, and what issue 9 added to it: composite_into
// reusing one frame object while layouts, screen sizes, methods and result
// kinds change; partials in rgba16f and rgba8; duplicate_communicator = false;
// 8-bit and half final images with a background; and a method and an operator
// defined outside dsh (tests/support/toys.hpp) through the MPI engine.
// Every image is compared with the in-process engine's, bit for bit.
// usage: test_frames [seeds]
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "../support/toys.hpp"
#include "common.hpp"
#include "dsh/bgra8.hpp"
#include "dsh/mpi/compositor.hpp"
#include "dsh/mpi/frame_plan.hpp"

using dsh_mpi_test::checker;
using dsh_mpi_test::scene;

namespace {

int rank_of(MPI_Comm comm) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  return me;
}

// The whole screen's layout and schedule under o (fixed tiles), planned
// here from every rank's partial as the compositor plans each rank's part of
// it (dsh/mpi/frame_plan.hpp). Ranks, a gathering root included, plan only
// their own tiles unless o.validate, so a rank's last_schedule() is not the
// reference.
template <class Blend = dsh::over_blend>
std::pair<dsh::layout, dsh::schedule> whole_plan(const dsh::mpi::options& o, const scene& s) {
  dsh::layout l;
  l.width = s.width;
  l.height = s.height;
  l.order = s.order;
  const dsh::tiling t = dsh::mpi::fixed_tiling(o);
  const bool tight = dsh::mpi::fixed_tight_tiles(o);
  for (const auto& f : s.frames) {
    if (!tight) {
      l.rects.push_back(dsh::active_bounds<Blend>(f.const_view()));
      continue;
    }
    l.tight.push_back(dsh::active_bounds_per_tile<Blend>(f.const_view(), t));
    dsh::rect a{};
    for (const dsh::tile_rect& tr : l.tight.back()) a = dsh::unite(a, tr.bounds);
    l.rects.push_back(a);
  }
  if (tight) {
    l.tight_columns = t.columns();
    l.tight_rows = t.rows();
  }
  dsh::plan_options po{1, 1, o.k, std::nullopt};
  if (o.method.tiled) {
    po.tile_columns = t.columns();
    po.tile_rows = t.rows();
  }
  dsh::schedule sch = dsh::mpi::frame_plan(o, l, po);
  return {std::move(l), std::move(sch)};
}

// What the in-process engine gives for the whole plan of the compositor's
// options, with its wire and encoding, from float partials.
template <class Blend = dsh::over_blend, class Compositor>
dsh::image<dsh::rgba32f> in_process(const Compositor& c, const scene& s) {
  const auto v = dsh_mpi_test::views(s);
  const auto [l, sch] = whole_plan<Blend>(c.settings(), s);
  return dsh::visit_format(c.settings().wire, [&]<class W>() {
    return dsh::serial::composite<dsh::rgba32f, W, dsh::rgba32f, Blend>(
        l, sch, std::span<const dsh::image_view<const dsh::rgba32f>>(v),
        dsh::engine_options{.encoding = c.settings().encoding});
  });
}

// The float image with the background behind it, in format P (rounded once).
template <dsh::pixel_format P>
dsh::image<P> finished(const dsh::image<dsh::rgba32f>& img, const dsh::rgba32f& background) {
  dsh::image<P> out(img.bounds());
  for (std::size_t i = 0; i < img.pixels().size(); ++i)
    out.pixels()[i] = dsh::encode<P>(dsh::over(img.pixels()[i], background));
  return out;
}

template <dsh::pixel_format P>
dsh::image<P> converted(const dsh::image<dsh::rgba32f>& img) {
  dsh::image<P> out(img.bounds());
  dsh::convert<P, dsh::rgba32f>(img.pixels(), out.pixels());
  return out;
}

// The pixels with alpha > 0 in every rank's partial, summed over ranks (a
// test whose scene draws nothing would compare backgrounds only).
long long drawn_pixels(MPI_Comm comm, const scene& s, int me) {
  long long mine = 0, all = 0;
  for (const dsh::rgba32f& p : s.frames[std::size_t(me)].pixels()) mine += p.a > 0;
  MPI_Allreduce(&mine, &all, 1, MPI_LONG_LONG, MPI_SUM, comm);
  return all;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const MPI_Comm world = MPI_COMM_WORLD;
  const int me = rank_of(world);
  int n = 1;
  MPI_Comm_size(world, &n);
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 4;
  const int root = n / 2;
  checker check{me, 0};
  try {
    // 0. The root's background for pixels no owner region covers
    // (gather.hpp, fill_uncovered) against a brute-force mask: random
    // disjoint regions (cells of a grid, shrunk at random, some left out,
    // in random order), on this rank alone.
    {
      std::mt19937 rng(1234u + unsigned(me));
      auto below = [&](int k) { return int(rng() % unsigned(std::max(k, 1))); };
      int wrong = 0;
      for (int it = 0; it < 300; ++it) {
        const int w = 1 + below(40), h = 1 + below(40), cx = 1 + below(5), cy = 1 + below(5);
        std::vector<dsh::rect> owners;
        for (int i = 0; i < cx; ++i)
          for (int j = 0; j < cy; ++j) {
            const dsh::rect cell{w * i / cx, h * j / cy, w * (i + 1) / cx, h * (j + 1) / cy};
            if (cell.empty() || below(3) == 0) continue;
            const int x0 = cell.x0 + below(cell.width()), y0 = cell.y0 + below(cell.height());
            const dsh::rect r = dsh::intersect({x0, y0, x0 + 1 + below(cell.x1 - x0), y0 + 1 + below(cell.y1 - y0)}, cell);
            if (!r.empty()) owners.push_back(r);
          }
        std::shuffle(owners.begin(), owners.end(), rng);
        const dsh::rect screen{3, 5, 3 + w, 5 + h};  // not at the origin
        for (dsh::rect& r : owners) r = {r.x0 + 3, r.y0 + 5, r.x1 + 3, r.y1 + 5};
        dsh::image<dsh::rgba8> img;
        img.reshape(screen);
        const dsh::rgba8 kept{9, 9, 9, 9}, bg{1, 2, 3, 4};
        std::fill(img.pixels().begin(), img.pixels().end(), kept);
        dsh::mpi::detail::fill_uncovered<dsh::rgba8>(img.view(), owners, bg);
        for (int y = screen.y0; y < screen.y1; ++y)
          for (int x = screen.x0; x < screen.x1; ++x) {
            const bool covered = std::any_of(owners.begin(), owners.end(), [&](const dsh::rect& r) { return r.contains(x, y); });
            wrong += !(img.at(x, y) == (covered ? kept : bg));
          }
      }
      check(wrong == 0, "fill_uncovered: " + std::to_string(wrong) + " pixels differ from the brute-force mask");
    }

    // 1. One frame object through changing layouts, sizes, methods and result kinds.
    dsh::mpi::frame f;
    for (int seed = 0; seed < seeds; ++seed) {
      const scene first = dsh_mpi_test::make_scene(unsigned(500 + seed), n, 40);
      for (const dsh::strategy& m : dsh::strategies) {
        for (const bool gather : {true, false}) {
          dsh::mpi::compositor c(world, {.method = m, .tiles = {3, 2}, .result = gather ? dsh::mpi::result::gather(root)
                                                                                          : dsh::mpi::result::distributed(),
                                         .width = first.width, .height = first.height, .validate = true,
                                         .tight_tiles = seed % 2 == 0});  // both ways of planning tiles
          // The same compositor for three layouts on its screen.
          const dsh::rgba32f* screen = nullptr;  // the root's final pixels: allocated once, then reused
          for (unsigned frame_no = 0; frame_no < 3; ++frame_no) {
            const scene s = dsh_mpi_test::make_scene(unsigned(900 + 17 * seed) + frame_no, n, 40, false, -1, first.width, first.height);
            c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], f);
            const std::string what = "seed " + std::to_string(seed) + " " + std::string(m.name) + (gather ? " gather" : " distributed") +
                                     " frame " + std::to_string(frame_no);
            const dsh::image<dsh::rgba32f> want = in_process(c, s);
            if (gather && me == root) {
              check(f.final_image.as<dsh::rgba32f>() == want, what + ": differs from in-process");
              const dsh::rgba32f* now = f.final_image.as<dsh::rgba32f>().pixels().data();
              if (frame_no > 0) check(now == screen, what + ": the root allocated its screen again");
              screen = now;
            }
            if (gather && me != root) check(f.final_image.empty() && f.owned.empty(), what + ": non-root holds images");
            if (!gather) {
              check(f.final_image.empty(), what + ": distributed result has a final image");
              for (const dsh::any_image& piece : f.owned) {
                const auto& p = piece.as<dsh::rgba32f>();
                for (int y = p.bounds().y0; y < p.bounds().y1; ++y)
                  for (int x = p.bounds().x0; x < p.bounds().x1; ++x)
                    if (!(p.at(x, y) == want.at(x, y))) {
                      check(false, what + ": owned piece differs at (" + std::to_string(x) + "," + std::to_string(y) + ")");
                      y = p.bounds().y1;
                      break;
                    }
              }
            }
          }
        }
      }
    }

    // 2. Partials in rgba16f and rgba8 (the engines decode them once into float buffers).
    {
      const scene s = dsh_mpi_test::make_scene(31u, n, 48);
      for (const dsh::format in : {dsh::format::rgba16f, dsh::format::rgba8}) {
        dsh::visit_format(in, [&]<class In>() {
          std::vector<dsh::image<In>> partials;
          for (const auto& fr : s.frames) partials.push_back(converted<In>(fr));
          for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::radixk, dsh::method::direct}) {
            dsh::mpi::compositor c(world, {.method = m, .tiles = {2, 3}, .result = dsh::mpi::result::gather(root),
                                           .width = s.width, .height = s.height, .validate = true});
            const dsh::mpi::frame g = c.composite(partials[std::size_t(me)], s.order[std::size_t(me)]);
            std::vector<dsh::image_view<const In>> v;
            for (const auto& p : partials) v.push_back(p.const_view());
            const auto want = dsh::serial::composite<dsh::rgba32f, dsh::rgba32f, In>(
                c.last_layout(), c.last_schedule(), std::span<const dsh::image_view<const In>>(v));
            if (me == root)
              check(g.final_image.as<dsh::rgba32f>() == want,
                    std::string(dsh::pixel_traits<In>::name) + " partials, " + std::string(m.name) + ": differs from in-process");
          }
        });
      }
    }

    // 2a. BGRA partials (dsh/bgra8.hpp; a GL_BGRA readback) through the float
    // working buffer: the same image as the same pixels in rgba8 on the float
    // path (native_rgba8 off), bit for bit, gathered and distributed.
    {
      const scene s = dsh_mpi_test::make_scene(47u, n, 48, false, -1, 40, 30);  // draws on every rank, n = 1-5
      check(drawn_pixels(world, s, me) > 0, "the scene draws nothing");
      const dsh::image<dsh::rgba8> mine8 = converted<dsh::rgba8>(s.frames[std::size_t(me)]);
      dsh::image<dsh::bgra8> bgra(mine8.bounds());
      for (std::size_t i = 0; i < mine8.pixels().size(); ++i) {
        const dsh::rgba8 p = mine8.pixels()[i];
        bgra.pixels()[i] = dsh::bgra8{p.b, p.g, p.r, p.a};
      }
      for (const bool gather : {true, false}) {
        const dsh::mpi::options o{.method = dsh::method::dsh_rf, .tiles = {3, 2}, .wire = dsh::format::rgba8,
                                  .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                  .width = s.width, .height = s.height, .final_format = dsh::format::rgba8,
                                  .background = {0.1f, 0.2f, 0.3f, 1.0f}, .native_rgba8 = false};
        dsh::mpi::compositor a(world, o), b(world, o);
        const dsh::mpi::frame fa = a.composite(bgra, s.order[std::size_t(me)]);
        const dsh::mpi::frame fb = b.composite(mine8, s.order[std::size_t(me)]);
        if (gather && me == root) check(fa.final_image == fb.final_image, "bgra8 partials: differ from rgba8 partials");
        if (!gather) check(fa.owned == fb.owned, "bgra8 partials, distributed: differ from rgba8 partials");
      }
    }

    // 2b. The native 8-bit path (options.native_rgba8): rgba8 partials, wire
    // and result composite in an rgba8 buffer, bit for bit as the in-process
    // engine accumulating in rgba8; the background (rounded to rgba8) behind
    // each pixel once. With native_rgba8 = false the same frame goes through
    // the float buffer: the float composite, rounded once.
    {
      const scene s = dsh_mpi_test::make_scene(47u, n, 48, false, -1, 40, 30);  // draws on every rank, n = 1-5
      check(drawn_pixels(world, s, me) > 0, "the scene draws nothing");
      const dsh::image<dsh::rgba8> mine = converted<dsh::rgba8>(s.frames[std::size_t(me)]);
      std::vector<dsh::image<dsh::rgba8>> partials;
      for (const auto& fr : s.frames) partials.push_back(converted<dsh::rgba8>(fr));
      std::vector<dsh::image_view<const dsh::rgba8>> v;
      for (const auto& p : partials) v.push_back(p.const_view());
      const std::span<const dsh::image_view<const dsh::rgba8>> views(v);
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::bswap, dsh::method::radixk,
                                     dsh::method::direct, dsh::method::tree})
        for (const dsh::encoding enc : {dsh::encoding::active_runs, dsh::encoding::raw})
          for (const bool gather : {true, false})
            for (const bool opaque : {false, true})
              for (const bool native : {true, false}) {
                const dsh::rgba32f background = opaque ? dsh::rgba32f{0.2f, 0.3f, 0.1f, 1.0f} : dsh::rgba32f{};
                const std::string what = "rgba8 partials, wire and result, " + std::string(m.name) +
                                         (enc == dsh::encoding::raw ? " raw" : " runs") + (gather ? " gather" : " distributed") +
                                         (opaque ? " background" : "") + (native ? " native" : " float buffer");
                const dsh::mpi::options o{.method = m, .tiles = {3, 2}, .wire = dsh::format::rgba8, .encoding = enc,
                                          .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                          .width = s.width, .height = s.height, .final_format = dsh::format::rgba8,
                                          .background = background, .native_rgba8 = native, .validate = true};
                dsh::mpi::compositor c(world, o);
                const dsh::mpi::frame g = c.composite(mine, s.order[std::size_t(me)]);
                const dsh::engine_options eo{.encoding = enc};
                dsh::image<dsh::rgba8> want(dsh::rect{0, 0, s.width, s.height});
                if (native) {
                  const auto acc = dsh::serial::composite<dsh::rgba8, dsh::rgba8, dsh::rgba8>(c.last_layout(), c.last_schedule(),
                                                                                            views, eo);
                  const dsh::rgba8 bg = dsh::convert<dsh::rgba8>(background);
                  for (std::size_t i = 0; i < acc.pixels().size(); ++i) want.pixels()[i] = dsh::over(acc.pixels()[i], bg);
                } else {
                  want = finished<dsh::rgba8>(dsh::serial::composite<dsh::rgba32f, dsh::rgba8, dsh::rgba8>(
                                                  c.last_layout(), c.last_schedule(), views, eo),
                                              background);
                }
                if (gather && me == root) check(g.final_image.as<dsh::rgba8>() == want, what + ": differs from in-process");
                for (const dsh::any_image& piece : g.owned) {
                  const auto& p = piece.as<dsh::rgba8>();
                  bool same = true;
                  for (int y = p.bounds().y0; y < p.bounds().y1 && same; ++y)
                    for (int x = p.bounds().x0; x < p.bounds().x1 && same; ++x) same = p.at(x, y) == want.at(x, y);
                  check(same, what + ": owned piece differs from in-process");
                }
                if (native) {  // rgba32f partials: rounded to rgba8 once as they are read, then this same frame
                  dsh::mpi::compositor c32(world, o);
                  const dsh::mpi::frame g32 = c32.composite(s.frames[std::size_t(me)], s.order[std::size_t(me)]);
                  if (gather && me == root)
                    check(g32.final_image.as<dsh::rgba8>() == want, what + ", rgba32f partials: differs from in-process");
                  check(g32.owned == g.owned, what + ", rgba32f partials: owned pieces differ from rgba8 partials'");
                  check(g32.stats.bytes_copied.mean > g.stats.bytes_copied.mean,
                        what + ", rgba32f partials: the rounded pixels are not counted as copied");
                }
              }
    }

    // 2b'. rgba16f partials on the native 8-bit path: rounded to rgba8 once,
    // the same frame as rgba8 partials rounded from them; with native_rgba8 =
    // false, the float path (the float composite rounded to the rgba8 wire).
    {
      const scene s = dsh_mpi_test::make_scene(58u, n, 48, false, -1, 40, 30);  // draws on every rank, n = 1-5
      check(drawn_pixels(world, s, me) > 0, "the scene draws nothing");
      const dsh::image<dsh::rgba16f> half = converted<dsh::rgba16f>(s.frames[std::size_t(me)]);
      dsh::image<dsh::rgba8> eight(half.bounds());
      dsh::convert<dsh::rgba8, dsh::rgba16f>(half.pixels(), eight.pixels());
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh::method::tree})
        for (const bool gather : {true, false}) {
          const std::string what = "rgba16f partials, native rgba8, " + std::string(m.name) + (gather ? " gather" : " distributed");
          const dsh::mpi::options o{.method = m, .tiles = {3, 2}, .wire = dsh::format::rgba8,
                                    .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                    .width = s.width, .height = s.height, .final_format = dsh::format::rgba8,
                                    .background = {0.1f, 0.2f, 0.3f, 1.0f}, .validate = true};
          dsh::mpi::compositor a(world, o), b(world, o);
          const dsh::mpi::frame fa = a.composite(half, s.order[std::size_t(me)]);
          const dsh::mpi::frame fb = b.composite(eight, s.order[std::size_t(me)]);
          if (gather && me == root) check(fa.final_image == fb.final_image, what + ": differs from rgba8 partials");
          if (!gather) check(fa.owned == fb.owned, what + ": owned pieces differ from rgba8 partials");
        }
    }

    // 2c. A moving camera on one frame object (composite_into): the root takes
    // last frame's final image back as its canvas and writes the background
    // only where it may not hold it; every frame must still be the
    // in-process image, as the drawn area grows, shrinks, moves and empties.
    {
      const int w = 40, h = 30;
      const unsigned camera[] = {51u, 52u, 53u, 51u, 54u, 55u};
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh::method::direct})
        // float result from float; native rgba8; rgba8 result from float
        // through float; float partials rounded onto the native rgba8 path
        // (record_rounded: into last frame's buffer when the drawn area
        // fits it, else reshaped and read again; both happen here)
        for (const int path : {0, 1, 2, 3})
          for (const bool opaque : {false, true}) {
            const dsh::rgba32f background = opaque ? dsh::rgba32f{0.2f, 0.3f, 0.1f, 1.0f} : dsh::rgba32f{};
            const dsh::format fin = path == 0 ? dsh::format::rgba32f : dsh::format::rgba8;
            const bool rgba8_wire = path == 1 || path == 3;
            dsh::mpi::compositor c(world, {.method = m, .tiles = {3, 2}, .wire = rgba8_wire ? dsh::format::rgba8 : dsh::format::rgba32f,
                                           .result = dsh::mpi::result::gather(root), .width = w, .height = h,
                                           .final_format = fin, .background = background, .validate = true});
            dsh::mpi::frame moving;
            for (std::size_t k = 0; k < std::size(camera); ++k) {
              scene s = dsh_mpi_test::make_scene(camera[k], n, 40, k == 4, -1, w, h);
              if (k == 2 || k == 5)  // everything drawn in a corner: the drawn bounds a small part of the screen
                for (auto& img : s.frames)
                  for (int y = 0; y < h; ++y)
                    for (int x = 0; x < w; ++x)
                      if (x >= 11 || y >= 9) img.at(x, y) = dsh::rgba32f{};
              const std::string what = "moving camera, frame " + std::to_string(k) + ", " + std::string(m.name) +
                                       (path == 0   ? " float"
                                        : path == 1 ? " native rgba8"
                                        : path == 2 ? " rgba8 result"
                                                    : " float partials, native rgba8") +
                                       (opaque ? " background" : "");
              if (rgba8_wire) {
                const dsh::image<dsh::rgba8> mine = converted<dsh::rgba8>(s.frames[std::size_t(me)]);
                // Path 3 composites each view twice: the second frame rounds
                // into the buffer the first shaped (a static camera's frames).
                for (int again = 0; again < (path == 3 ? 2 : 1); ++again) {
                  if (path == 1) c.composite_into(mine.const_view(), s.order[std::size_t(me)], moving);
                  else c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], moving);
                  if (me != root) continue;
                  std::vector<dsh::image<dsh::rgba8>> partials;
                  for (const auto& fr : s.frames) partials.push_back(converted<dsh::rgba8>(fr));
                  std::vector<dsh::image_view<const dsh::rgba8>> v;
                  for (const auto& p : partials) v.push_back(p.const_view());
                  const auto acc = dsh::serial::composite<dsh::rgba8, dsh::rgba8, dsh::rgba8>(
                      c.last_layout(), c.last_schedule(), std::span<const dsh::image_view<const dsh::rgba8>>(v));
                  dsh::image<dsh::rgba8> want(dsh::rect{0, 0, w, h});
                  const dsh::rgba8 bg = dsh::convert<dsh::rgba8>(background);
                  for (std::size_t i = 0; i < acc.pixels().size(); ++i) want.pixels()[i] = dsh::over(acc.pixels()[i], bg);
                  check(moving.final_image.as<dsh::rgba8>() == want,
                        what + (again ? ", again" : "") + ": differs from in-process");
                }
                continue;
              }
              c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], moving);
              if (me != root) continue;
              const auto v = dsh_mpi_test::views(s);
              const auto plain = dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(
                  c.last_layout(), c.last_schedule(), std::span<const dsh::image_view<const dsh::rgba32f>>(v));
              if (path == 0)
                check(moving.final_image.as<dsh::rgba32f>() == finished<dsh::rgba32f>(plain, background),
                      what + ": differs from in-process");
              else
                check(moving.final_image.as<dsh::rgba8>() == finished<dsh::rgba8>(plain, background),
                      what + ": differs from in-process");
            }
          }
    }

    // 2c'. Float partials rounded onto the native rgba8 path, frame after
    // frame on one compositor (record_rounded): a frame whose drawn area
    // fits the buffer the last frame shaped rounds into it, over the last
    // frame's pixels, and zeroes what no row's span covers (here whole rows
    // and the parts between two squares); a larger one reshapes it. Every
    // frame must be bit for bit the frame of the same partials rounded to
    // rgba8 beforehand, composited by a fresh compositor.
    {
      const int w = 200, h = 160;
      struct box {
        int x0, y0, x1, y1;
      };
      const std::vector<std::vector<box>> frames = {
          {{50, 40, 150, 120}},                       // shapes the buffer
          {{52, 42, 60, 50}, {140, 110, 148, 118}},   // two squares inside it
          {{0, 0, w, h}},                             // the whole screen: reshaped
          {{52, 42, 60, 50}, {140, 110, 148, 118}},   // inside, over the whole screen's pixels
          {{0, 70, w, 72}}};                          // two rows across it
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh::method::direct})
        for (const bool gather : {true, false}) {
          const dsh::mpi::options o{.method = m, .tiles = {3, 2}, .wire = dsh::format::rgba8,
                                    .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                    .width = w, .height = h, .final_format = dsh::format::rgba8,
                                    .background = {0.1f, 0.2f, 0.3f, 1.0f}, .validate = true};
          dsh::mpi::compositor c(world, o);
          dsh::mpi::frame kept;
          for (std::size_t k = 0; k < frames.size(); ++k) {
            dsh::image<dsh::rgba32f> mine(dsh::rect{0, 0, w, h});
            for (const box& b : frames[k])
              for (int y = b.y0; y < b.y1; ++y)
                for (int x = b.x0; x < b.x1; ++x) {
                  const float a = 0.2f + 0.6f * float((x * 7 + y * 3 + me * 11) % 17) / 16.0f;
                  mine.at(x, y) = dsh::rgba32f{a * 0.9f, a * 0.5f * float(me + 1) / float(n), a * 0.25f, a};
                }
            c.composite_into(mine.const_view(), me, kept);
            dsh::mpi::compositor fresh(world, o);
            const dsh::mpi::frame want = fresh.composite(converted<dsh::rgba8>(mine), me);
            const std::string what = "float partials rounded, frame " + std::to_string(k) + ", " + std::string(m.name) +
                                     (gather ? " gather" : " distributed");
            if (gather && me == root) check(kept.final_image == want.final_image, what + ": differs from rgba8 partials");
            if (!gather) check(kept.owned == want.owned, what + ": owned pieces differ from rgba8 partials'");
          }
        }
    }

    // 2d. A window that changes (issue 24): one compositor and one frame
    // object, reconfigured between frames to another screen size,
    // background, final format, method and result kind; every frame must be
    // what a fresh compositor with those options gives, bit for bit.
    {
      struct step {
        int w, h;
        bool opaque;
        dsh::format fin;
        const dsh::strategy* m;
        bool gather;
      };
      const step steps[] = {{40, 30, false, dsh::format::rgba32f, &dsh::method::dsh_rf, true},
                            {64, 48, true, dsh::format::rgba32f, &dsh::method::dsh_rf, true},
                            {17, 9, true, dsh::format::rgba8, &dsh::method::dsh_rf, true},
                            {64, 48, false, dsh::format::rgba8, &dsh::method::bswap, false},
                            {64, 48, false, dsh::format::rgba8, &dsh::method::bswap, true},
                            {40, 30, true, dsh::format::rgba16f, &dsh::method::dsh_sf, true},
                            {40, 30, false, dsh::format::rgba32f, &dsh::method::dsh_sf, false}};
      dsh::mpi::compositor c(world, {.width = 8, .height = 8});
      dsh::mpi::frame moving;
      for (std::size_t k = 0; k < std::size(steps); ++k) {
        const step& st = steps[k];
        const scene s = dsh_mpi_test::make_scene(700u + unsigned(k), n, 40, false, -1, st.w, st.h);
        const dsh::mpi::options o{.method = *st.m, .tiles = {3, 2},
                                  .result = st.gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                  .width = st.w, .height = st.h, .final_format = st.fin,
                                  .background = st.opaque ? dsh::rgba32f{0.2f, 0.3f, 0.1f, 1.0f} : dsh::rgba32f{}};
        c.reconfigure(o);
        c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], moving, std::int64_t(k));
        dsh::mpi::compositor fresh(world, o);
        const dsh::mpi::frame want = fresh.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
        const std::string what = "reconfigured frame " + std::to_string(k) + " (" + std::to_string(st.w) + "x" +
                                 std::to_string(st.h) + " " + std::string(st.m->name) + ")";
        if (st.gather && me == root) check(moving.final_image == want.final_image, what + ": differs from a fresh compositor's");
        if (!st.gather) check(moving.owned == want.owned, what + ": owned pieces differ from a fresh compositor's");
        check(moving.stats.tile_columns == want.stats.tile_columns, what + ": tiling");
      }
    }

    // 3. duplicate_communicator = false: works on the caller's communicator and
    // gives its error handler back.
    {
      const scene s = dsh_mpi_test::make_scene(41u, n, 32);
      {
        dsh::mpi::compositor c(world, {.method = dsh::method::dsh_sf, .tiles = {2, 2}, .result = dsh::mpi::result::gather(root),
                                       .width = s.width, .height = s.height, .duplicate_communicator = false});
        const dsh::mpi::frame g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
        if (me == root) check(g.final_image.as<dsh::rgba32f>() == in_process(c, s), "duplicate_communicator = false: image");
      }
      MPI_Errhandler h = MPI_ERRHANDLER_NULL;
      MPI_Comm_get_errhandler(world, &h);
      check(h == MPI_ERRORS_ARE_FATAL, "duplicate_communicator = false: MPI_COMM_WORLD's error handler not restored");
      MPI_Errhandler_free(&h);
    }

    // 4. Final formats with a background: the float composite, the background
    // behind it, rounded once; gathered and distributed (the float path: the
    // rgba8 wire with an rgba8 result is the native 8-bit path's by default,
    // which section 2b checks).
    {
      const scene s = dsh_mpi_test::make_scene(51u, n, 48);
      const dsh::rgba32f background{0.2f, 0.3f, 0.1f, 1.0f};
      for (const dsh::format final_format : {dsh::format::rgba32f, dsh::format::rgba16f, dsh::format::rgba8})
        for (const dsh::format wire : {dsh::format::rgba32f, dsh::format::rgba8})
          for (const bool gather : {true, false}) {
            const std::string what = "final " + std::string(dsh::to_string(final_format)) + " wire " +
                                     std::string(dsh::to_string(wire)) + (gather ? " gather" : " distributed");
            dsh::mpi::compositor c(world, {.method = dsh::method::dsh_rf, .tiles = {4, 4}, .wire = wire,
                                           .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                           .width = s.width, .height = s.height, .final_format = final_format,
                                           .background = background, .native_rgba8 = false, .tight_tiles = gather});
            const dsh::mpi::frame g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            const dsh::image<dsh::rgba32f> plain = in_process(c, s);
            check(g.stats.final_format == dsh::to_string(final_format), what + ": stats name the final format");
            dsh::visit_format(final_format, [&]<class P>() {
              const dsh::image<P> want = finished<P>(plain, background);
              if (gather && me == root) check(g.final_image.as<P>() == want, what + ": differs from float composite + background, rounded once");
              for (const dsh::any_image& piece : g.owned) {
                const auto& p = piece.as<P>();
                bool same = true;
                for (int y = p.bounds().y0; y < p.bounds().y1 && same; ++y)
                  for (int x = p.bounds().x0; x < p.bounds().x1 && same; ++x) same = p.at(x, y) == want.at(x, y);
                check(same, what + ": owned piece differs");
              }
            });
          }
    }

    // 5a. Tile grids larger than the screen are clamped (the default 8x8 on a 1x1
    // or 3x1 screen), for every tiled method; the stats say which tiling was used.
    for (const auto& [w, h] : {std::pair{1, 1}, std::pair{3, 1}, std::pair{1, 5}}) {
      const scene s = dsh_mpi_test::make_scene(71u, n, 8, false, -1, w, h);
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::direct}) {
        dsh::mpi::compositor c(world, {.method = m, .result = dsh::mpi::result::gather(root), .width = w, .height = h,
                                       .validate = true});
        const dsh::mpi::frame g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
        const std::string what = std::string(m.name) + " on " + std::to_string(w) + "x" + std::to_string(h);
        check(g.stats.tile_columns == std::min(8, w) && g.stats.tile_rows == std::min(8, h), what + ": tiles not clamped");
        if (me == root) check(g.final_image.as<dsh::rgba32f>() == in_process(c, s), what + ": differs from in-process");
      }
    }

    // 6. Bytes copied between images (dsh/traffic.hpp), as counted from the
    // schedule: the partial into plan_fill's regions of the buffer, then the
    // result: the root's final image (its own regions unless the result is
    // float, which is the buffer itself; every other owner's from its
    // message), a distributed rank's owned pieces, and a region that reaches
    // past a sending rank's buffer when there is a background — each only
    // inside the drawn bounds (every rank's rect), where the background is
    // written without a copy. Reduced as max and mean over ranks.
    {
      const scene s = dsh_mpi_test::make_scene(81u, n, 48);
      for (const dsh::format final_format : {dsh::format::rgba32f, dsh::format::rgba8})
        for (const bool gather : {true, false})
          for (const bool opaque : {false, true})
            for (const bool deliver : {true, false}) {
              const std::string what = "bytes copied, final " + std::string(dsh::to_string(final_format)) +
                                       (gather ? " gather" : " distributed") + (opaque ? " background" : "") +
                                       (deliver ? " deliver_to_root" : "");
              dsh::mpi::compositor c(world, {.method = dsh::method::dsh_rf, .tiles = {3, 3},
                                             .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                             .width = s.width, .height = s.height, .final_format = final_format,
                                             .background = opaque ? dsh::rgba32f{0.1f, 0.2f, 0.3f, 1} : dsh::rgba32f{},
                                             .tight_tiles = opaque, .deliver_to_root = deliver});
              const dsh::mpi::frame g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
              const dsh::layout& l = c.last_layout();
              const dsh::schedule& sch = c.last_schedule();
              const dsh::rect hull = gather && me == root ? l.screen() : dsh::buffer_hulls(l, sch)[std::size_t(me)];
              const std::int64_t px = 16, final_px = final_format == dsh::format::rgba32f ? 16 : 4;
              dsh::rect drawn{};
              for (const dsh::rect& r : l.rects) drawn = dsh::unite(drawn, r);
              std::int64_t want = 0;
              for (const dsh::rect& r : dsh::plan_fill(l, sch, me).regions)
                want += dsh::intersect(dsh::intersect(r, hull), l.rects[std::size_t(me)]).area() * px;
              // A gathering root places every owner's region: the whole plan's.
              const dsh::schedule whole = whole_plan(c.settings(), s).second;
              for (const dsh::owner_region& o : (gather && me == root ? whole : sch).owners) {
                const dsh::rect inside = dsh::intersect(o.region, drawn);
                if (gather && me == root) {
                  // A float result is the root's buffer itself: its own regions are not copied.
                  if (o.owner != root || final_format != dsh::format::rgba32f) want += inside.area() * final_px;
                } else if (o.owner == me) {
                  if (!gather) want += dsh::intersect(inside, hull).area() * final_px;
                  else if (opaque && !hull.contains(inside)) want += dsh::intersect(inside, hull).area() * px;
                }
              }
              check(g.stats.local.bytes_copied == want,
                    what + ": rank " + std::to_string(me) + " copied " + std::to_string(g.stats.local.bytes_copied) +
                        " bytes, expected " + std::to_string(want));
              double mx = 0, sum = 0;
              const double mine = double(g.stats.local.bytes_copied);
              MPI_Allreduce(&mine, &mx, 1, MPI_DOUBLE, MPI_MAX, world);
              MPI_Allreduce(&mine, &sum, 1, MPI_DOUBLE, MPI_SUM, world);
              check(g.stats.bytes_copied.max == mx && g.stats.bytes_copied.mean == sum / n, what + ": reduced over ranks");
              check(g.stats.to_json().find("\"bytes_copied\":{\"max\":") != std::string::npos, what + ": in the JSON");
            }
    }

    // 5. A method and an operator that dsh does not ship, through the MPI engine.
    {
      const scene s = dsh_mpi_test::make_scene(61u, n, 40);
      dsh::mpi::compositor c(world, {.method = dsh_test::sequential, .result = dsh::mpi::result::gather(root),
                                     .width = s.width, .height = s.height, .validate = true});
      const dsh::mpi::frame g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
      check(c.last_schedule().method == "sequential" && g.stats.method == "sequential", "toy method: named in schedule and stats");
      if (me == root) check(g.final_image.as<dsh::rgba32f>() == in_process(c, s), "toy method: differs from in-process");
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::bswap, dsh_test::sequential}) {
        dsh::mpi::basic_compositor<dsh_test::max_blend> mip(world, {.method = m, .tiles = {2, 2},
                                                                   .result = dsh::mpi::result::gather(root),
                                                                   .width = s.width, .height = s.height});
        const dsh::mpi::frame h = mip.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
        if (me == root) {
          dsh::image<dsh::rgba32f> want(s.width, s.height);
          for (const auto& fr : s.frames)
            for (int y = 0; y < s.height; ++y)
              for (int x = 0; x < s.width; ++x) want.at(x, y) = dsh_test::max_blend::max_of(want.at(x, y), fr.at(x, y));
          check(h.final_image.as<dsh::rgba32f>() == want, "toy operator (max) with " + std::string(m.name) + ": not the per-pixel maximum");
        }
      }
    }

    // 6. Plan reuse: a frame whose layout did not change reuses every rank's
    //    plan, one whose layout changed reuses none, and every frame's image
    //    is bit for bit a fresh compositor's (which has nothing to reuse).
    //    Without validation, DSH and direct send plan only each rank's tiles.
    {
      const int w = 37, h = 29;
      const scene a = dsh_mpi_test::make_scene(700u, n, 40, false, -1, w, h);
      const scene b = dsh_mpi_test::make_scene(701u, n, 40, false, -1, w, h);
      scene dimmer = a;  // other pixels, the same rects, tight rects and order: the same plan
      for (auto& fr : dimmer.frames)
        for (auto& p : fr.pixels()) p = {p.r * 0.5f, p.g * 0.5f, p.b * 0.5f, p.a * 0.5f};
      // The same rects and order, other tight rects: each rank's rect keeps
      // only its first and last rows (its corners drawn, so that the rect
      // stays), so a tile that held rows between them holds only a row's
      // worth now, or nothing. A steady frame (records unchanged) must not
      // be assumed from the rects alone.
      scene hollow = a;
      for (auto& fr : hollow.frames) {
        const dsh::rect r = dsh::active_bounds(fr.const_view());
        if (r.height() < 3) continue;
        for (const int y : {r.y0, r.y1 - 1})
          for (const int x : {r.x0, r.x1 - 1}) fr.at(x, y) = {0.25f, 0.25f, 0.25f, 0.5f};
        for (int y = r.y0 + 1; y < r.y1 - 1; ++y)
          for (int x = r.x0; x < r.x1; ++x) fr.at(x, y) = {};
      }
      auto layout_of = [](const scene& s) {
        std::vector<dsh::rect> r;
        for (const auto& fr : s.frames) r.push_back(dsh::active_bounds(fr.const_view()));
        return std::make_pair(s.order, r);
      };
      const bool b_differs = layout_of(a) != layout_of(b);
      check(layout_of(hollow) == layout_of(a), "plan reuse: the hollow scene keeps every rect");
      {  // some rank's tight rects differ in value only (as many of them), on the tiling below
        const dsh::tiling t(w, h, 3, 2);
        bool value_only = false;
        for (int q = 0; q < n; ++q) {
          const auto before = dsh::active_bounds_per_tile(a.frames[std::size_t(q)].const_view(), t);
          const auto after = dsh::active_bounds_per_tile(hollow.frames[std::size_t(q)].const_view(), t);
          value_only = value_only || (before.size() == after.size() && before != after);
        }
        check(value_only, "plan reuse: no rank's tight rects differ in value only (the hollow scene tests nothing)");
      }
      // -1: how many ranks reuse their plan is not checked (it depends on
      // which ranks share tiles with the changed ones).
      const std::vector<std::pair<const scene*, int>> frames{{&a, 0},      {&a, n},  {&b, 0},      {&a, 0},
                                                             {&hollow, -1}, {&a, -1}, {&dimmer, n}, {&dimmer, n}};
      for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::direct, dsh::method::bswap}) {
        for (const bool gather : {true, false}) {
          const dsh::mpi::options o{.method = m, .tiles = {3, 2},
                                    .result = gather ? dsh::mpi::result::gather(root) : dsh::mpi::result::distributed(),
                                    .width = w, .height = h, .tight_tiles = m != dsh::method::direct || gather};
          dsh::mpi::compositor c(world, o);
          dsh::mpi::frame g;
          for (std::size_t k = 0; k < frames.size(); ++k) {
            const scene& s = *frames[k].first;
            c.composite_into(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)], g);
            dsh::mpi::compositor fresh(world, o);
            const dsh::mpi::frame want = fresh.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            const std::string what = "plan reuse " + std::string(m.name) + (gather ? " gather" : " distributed") +
                                     " frame " + std::to_string(k);
            check(fresh.settings().method == m && want.stats.plan_reused == 0, what + ": a fresh compositor reused a plan");
            if ((k != 2 || b_differs) && frames[k].second >= 0)
              check(g.stats.plan_reused == frames[k].second,
                    what + ": " + std::to_string(g.stats.plan_reused) + " ranks reused, expected " + std::to_string(frames[k].second));
            // A frame whose records all say unchanged is steady: the records
            // are all its metadata (no tight rects, no gather sizes).
            const std::int64_t records = std::int64_t(dsh::mpi::frame_record::ints * sizeof(int)) * n;
            if (frames[k].second == n)
              check(g.stats.local_metadata_bytes == records,
                    what + ": a steady frame moved " + std::to_string(g.stats.local_metadata_bytes) +
                        " bytes of metadata, expected the records' " + std::to_string(records));
            // Into and out of the hollow scene: a tiled strategy with tight
            // rects plans afresh where they changed (a rank whose tight rects
            // changed does; were the frame taken for steady, the way back
            // would composite a's pixels with hollow's smaller tight rects
            // and differ from the fresh compositor's image, checked below);
            // any other plans with the rects alone, and both frames are steady.
            if (frames[k].second < 0) {
              if (dsh::mpi::fixed_tight_tiles(o))
                check(g.stats.plan_reused < n, what + ": every rank reused its plan although tight rects changed");
              else
                check(g.stats.plan_reused == n && g.stats.local_metadata_bytes == records,
                      what + ": not steady although every rect and position is the last frame's");
            }
            check(g.final_image == want.final_image && g.owned == want.owned, what + ": differs from a fresh compositor's");
            if (gather && me == root) check(g.final_image.as<dsh::rgba32f>() == in_process(c, s), what + ": differs from in-process");
          }
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: unexpected exception: %s\n", me, e.what());
    MPI_Abort(world, 3);
  }
  const int failures = check.total(world);
  if (me == 0) std::printf("test_frames: %d ranks, %s\n", n, failures ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return failures ? 1 : 0;
}
