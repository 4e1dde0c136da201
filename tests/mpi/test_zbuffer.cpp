// The z-buffer over real MPI: dsh::mpi::exchange runs every method's
// schedule (as an unordered one) and a pairing only the unordered rule
// allows with colour + depth pixels (dsh/zbuffer.hpp); every rank's working
// buffer equals the in-process engine's bit for bit, and every owned pixel
// equals the direct fold of its contributors (the nearest wins).
// Then dsh::mpi::zbuffer_compositor, every method, gathered (two roots, with
// and without deliver_to_root) and distributed, two frames each (the second
// reuses the plan; the schedules validated every frame): the gathered
// image and the union of the distributed pieces (every pixel exactly once)
// equal the direct fold; bad pixels (NaN or out-of-range depth, a negative
// colour, rgb8z32f's unused byte), options that differ and frame numbers
// out of step are the same dsh::error on every rank.
// With depth as 24-bit fixed point on the wire (zbuffer_compositor<rgb8z32f,
// rgb8z24>), on scenes whose depths lie within a step of each other: the
// image is the direct fold of the quantized partials bit for bit, and within
// the stated bound of the unquantized fold; a rank with another wire format
// is the same error on every rank.
// Several partials per rank (three each, some empty, overlapping): the image
// is the fold over every partial of every rank, for every method; a bad
// pixel or a partial outside the screen names the partial.
// usage: test_zbuffer [seeds]   (ctest runs n = 1..5)
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "../support/hand_schedule.hpp"
#include "common.hpp"
#include "dsh/dsh.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/zbuffer_compositor.hpp"

using dsh_mpi_test::checker;

namespace {

// The same scene on every rank (drawn from seed): n rects that overlap, in
// a random visibility order (which the z-buffer ignores), and each rank's
// colour + depth partial over its rect; a quarter of the pixels far, depths
// drawn from few values so that ties (broken by the colour) are common.
template <class P>
struct zscene {
  dsh::layout l;
  std::vector<dsh::image<P>> partials;
};

// fine: depths 0.375 + k 2^-25 (k < 4), closer than 24-bit depth's step
// (1 / (2^24 - 1), two floats apart there), so that quantizing makes ties.
template <class P>
zscene<P> make_zscene(unsigned seed, int n, int width = 0, int height = 0, bool fine = false) {
  std::mt19937 rng(seed);
  const int w0 = 8 + int(rng() % 40), h0 = 4 + int(rng() % 30);
  const int w = width > 0 ? width : w0, h = height > 0 ? height : h0;
  zscene<P> s;
  s.l = dsh::layout{.width = w, .height = h, .order = {}, .rects = {}};
  for (int q = 0; q < n; ++q) {
    s.l.order.push_back(q);
    const int x0 = int(rng() % unsigned(w)), y0 = int(rng() % unsigned(h));
    const int x1 = x0 + 1 + int(rng() % unsigned(w - x0)), y1 = y0 + 1 + int(rng() % unsigned(h - y0));
    s.l.rects.push_back(rng() % 8 == 0 ? dsh::rect{} : dsh::rect{x0, y0, x1, y1});
  }
  std::shuffle(s.l.order.begin(), s.l.order.end(), rng);
  for (const dsh::rect& r : s.l.rects) {
    dsh::image<P> img(r);
    for (P& p : img.pixels()) {
      if (rng() % 4 == 0) continue;  // the far pixel
      p.z = fine ? 0.375f + float(rng() % 4) * 0x1p-25f : float(rng() % 6) / 8.0f;
      if constexpr (std::is_same_v<P, dsh::rgbz32f>) {
        p.r = float(rng() % 3) / 2.0f, p.g = float(rng() % 5) / 4.0f, p.b = float(rng() % 256) / 255.0f;
      } else {
        p.r = std::uint8_t(rng() % 3), p.g = std::uint8_t(rng() % 256), p.b = std::uint8_t(rng() % 256);
      }
    }
    s.partials.push_back(std::move(img));
  }
  return s;
}

// A pairing that ignores visibility order: stage k sends rank q + 2^k to
// rank q for q a multiple of 2^(k+1) (a binary tree over rank ids, not over
// visibility positions), each sender its whole screen; rank 0 owns it.
dsh::schedule rank_tree(const dsh::layout& l) {
  dsh::schedule s = dsh_test::schedule_of(l, {}, {}, "rank-tree");
  s.ordered = false;
  const dsh::rect screen{0, 0, l.width, l.height};
  for (int k = 0; (1 << k) < l.size(); ++k)
    for (int q = 0; q + (1 << k) < l.size(); q += 2 << k) s.tasks.push_back({0, k, q + (1 << k), q, screen, false});
  s.owners.push_back({screen, 0});
  return s;
}

template <class P>
void run_zscene(const zscene<P>& zs, checker& check, MPI_Comm comm, const std::string& name) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  std::vector<dsh::image_view<const P>> views;
  for (const dsh::image<P>& p : zs.partials) views.push_back(p.view());
  std::vector<dsh::schedule> schedules;
  for (const dsh::strategy& m : dsh::strategies) {
    schedules.push_back(dsh::make_plan(m, zs.l, {.tile_columns = 3, .tile_rows = 2, .k = {}}));
    schedules.back().ordered = false;
  }
  schedules.push_back(rank_tree(zs.l));
  for (const dsh::schedule& s : schedules) {
    const std::string what = name + " " + std::string(dsh::depth_traits<P>::name) + " " + s.method;
    try {
      dsh::validate(zs.l, s);
    } catch (const dsh::error& e) {
      check(false, what + ": " + e.what());
      continue;
    }
    for (const dsh::encoding enc : {dsh::encoding::raw, dsh::encoding::active_runs})
      for (const std::size_t chunk : {dsh::mpi::min_max_message_bytes, dsh::mpi::default_max_message_bytes}) {
        const std::string how = what + (enc == dsh::encoding::raw ? " raw" : " runs") + " chunk " + std::to_string(chunk);
        dsh::image<P> buffer;
        dsh::fill_working_buffer<P, P, dsh::zbuffer_blend>(buffer, zs.l, dsh::buffer_hulls(zs.l, s)[std::size_t(me)], me,
                                                           zs.partials[std::size_t(me)].view());
        const dsh::traffic t = dsh::mpi::exchange<P, P, dsh::zbuffer_blend>(comm, zs.l, s, buffer, {enc, 7000, chunk, true});
        std::vector<dsh::traffic> per_rank;
        const std::vector<dsh::image<P>> want = dsh::serial::run<P, P, P, dsh::zbuffer_blend>(
            zs.l, s, std::span<const dsh::image_view<const P>>(views), {.encoding = enc}, &per_rank);
        check(buffer == want[std::size_t(me)], how + ": buffer differs from the in-process engine's");
        check(t == per_rank[std::size_t(me)], how + ": traffic differs from the in-process engine's");
        // Owned pixels against the direct fold.
        int wrong = 0;
        for (const dsh::owner_region& o : s.owners) {
          if (o.owner != me) continue;
          for (int y = o.region.y0; y < o.region.y1; ++y)
            for (int x = o.region.x0; x < o.region.x1; ++x) {
              P fold = dsh::far_pixel<P>();
              for (int q = 0; q < zs.l.size(); ++q)
                if (zs.l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1}))
                  fold = dsh::zmin(fold, zs.partials[std::size_t(q)].at(x, y));
              const P got = buffer.bounds().contains(dsh::rect{x, y, x + 1, y + 1}) ? buffer.at(x, y) : dsh::far_pixel<P>();
              wrong += got == fold ? 0 : 1;
            }
        }
        check(wrong == 0, how + ": " + std::to_string(wrong) + " owned pixels differ from the nearest contribution");
      }
  }
}

// The direct fold of every rank's pixel (x, y): the nearest wins.
template <class P>
P fold_at(const zscene<P>& zs, int x, int y) {
  P fold = dsh::far_pixel<P>();
  for (int q = 0; q < zs.l.size(); ++q)
    if (zs.l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1}))
      fold = dsh::zmin(fold, zs.partials[std::size_t(q)].at(x, y));
  return fold;
}

// The same fold with every depth quantized to Wire first (24-bit depth),
// read back in P: what zbuffer_compositor<P, Wire> must give exactly.
template <class P, class Wire>
P expected_at(const zscene<P>& zs, int x, int y) {
  if constexpr (std::is_same_v<P, Wire>) {
    return fold_at(zs, x, y);
  } else {
    Wire fold = dsh::far_pixel<Wire>();
    for (int q = 0; q < zs.l.size(); ++q)
      if (zs.l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1}))
        fold = dsh::zmin(fold, dsh::depth_cast<Wire>(zs.partials[std::size_t(q)].at(x, y)));
    return dsh::depth_cast<P>(fold);
  }
}

// The stated bound of 24-bit depth against the unquantized fold: depth
// within one step, colour the nearest's unless another partial's depth is
// within one step of the nearest's.
template <class P>
bool within_depth24_bound(const zscene<P>& zs, int x, int y, const P& got) {
  const P exact = fold_at(zs, x, y);
  constexpr double step = 1.0 / double(dsh::depth24::max);
  if (std::abs(double(got.z) - double(exact.z)) > step) return false;
  if (got.r == exact.r && got.g == exact.g && got.b == exact.b) return true;
  for (int q = 0; q < zs.l.size(); ++q)  // another surface within a step: either colour may win
    if (zs.l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1})) {
      const P& p = zs.partials[std::size_t(q)].at(x, y);
      if (!(p == exact) && !(p == dsh::far_pixel<P>()) && std::abs(double(p.z) - double(exact.z)) <= step &&
          p.r == got.r && p.g == got.g && p.b == got.b)
        return true;
    }
  return false;
}

template <class P, class Wire = P>
void run_compositor(const zscene<P>& zs, checker& check, MPI_Comm comm, const std::string& name) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  const int w = zs.l.width, h = zs.l.height;
  constexpr bool quantized = !std::is_same_v<P, Wire>;
  for (const dsh::strategy& m : dsh::strategies)
    for (const auto& [result, deliver] : {std::pair{dsh::mpi::result::gather(0), true}, std::pair{dsh::mpi::result::gather(0), false},
                                          std::pair{dsh::mpi::result::gather(n - 1), true},
                                          std::pair{dsh::mpi::result::distributed(), true}}) {
      const std::string what = name + " " + std::string(dsh::depth_traits<P>::name) +
                               (quantized ? " (wire " + std::string(dsh::depth_traits<Wire>::name) + ")" : std::string()) +
                               " compositor " + std::string(m.name) +
                               (result.gather ? " gather(" + std::to_string(result.root) + ")" : std::string(" distributed")) +
                               (deliver ? "" : " without deliver_to_root");
      try {
        dsh::mpi::zbuffer_compositor<P, Wire> c(comm, {.method = m, .tiles = {3, 2}, .result = result, .width = w,
                                                       .height = h, .validate = true, .deliver_to_root = deliver});
        for (int frame = 0; frame < 2; ++frame) {
          const dsh::mpi::depth_frame<P> f = c.composite(zs.partials[std::size_t(me)], frame);
          check(f.stats.local_plan_reused == (frame == 1), what + ": plan reused only in the second frame");
          std::vector<int> seen(std::size_t(w) * std::size_t(h), 0);
          int wrong = 0, outside = 0;
          auto compare = [&](const dsh::image<P>& img) {
            const dsh::rect b = img.bounds();
            for (int y = b.y0; y < b.y1; ++y)
              for (int x = b.x0; x < b.x1; ++x) {
                ++seen[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                wrong += img.at(x, y) == expected_at<P, Wire>(zs, x, y) ? 0 : 1;
                if constexpr (quantized) outside += within_depth24_bound(zs, x, y, img.at(x, y)) ? 0 : 1;
              }
          };
          if (result.gather) {
            if (me == result.root) {
              check(f.final_image.bounds() == zs.l.screen(), what + ": the root's image is the screen");
              compare(f.final_image);
              int twice = 0;
              for (int v : seen) twice += v == 1 ? 0 : 1;
              check(twice == 0, what + ": " + std::to_string(twice) + " pixels not in the root's image");
            } else {
              check(f.final_image.empty(), what + ": only the root holds the image");
            }
          } else {
            for (const dsh::image<P>& piece : f.owned) compare(piece);
            std::vector<int> all(seen.size(), 0);
            MPI_Allreduce(seen.data(), all.data(), int(seen.size()), MPI_INT, MPI_SUM, comm);
            int not_once = 0;
            for (int v : all) not_once += v == 1 ? 0 : 1;
            check(not_once == 0, what + ": " + std::to_string(not_once) + " pixels not in exactly one rank's pieces");
          }
          check(wrong == 0, what + " frame " + std::to_string(frame) + ": " + std::to_string(wrong) +
                                " pixels differ from the nearest contribution");
          check(outside == 0, what + " frame " + std::to_string(frame) + ": " + std::to_string(outside) +
                                  " pixels outside 24-bit depth's bound");
        }
        // Frames that change, through one kept frame (composite_into): the
        // root writes the far pixel only where last frame's image may not
        // hold it, and every pixel must still be the new fold.
        if (result.gather) {
          dsh::mpi::depth_frame<P> kept;
          for (int frame = 0; frame < 4; ++frame) {
            const zscene<P> next = make_zscene<P>(unsigned(31 * frame + 7) + unsigned(w * h), n, w, h, quantized);
            c.composite_into(next.partials[std::size_t(me)].const_view(), kept);
            if (me != result.root) continue;
            int wrong = 0;
            for (int y = 0; y < h; ++y)
              for (int x = 0; x < w; ++x) wrong += kept.final_image.at(x, y) == expected_at<P, Wire>(next, x, y) ? 0 : 1;
            check(wrong == 0, what + " kept frame " + std::to_string(frame) + ": " + std::to_string(wrong) +
                                  " pixels differ from the nearest contribution");
          }
        }
      } catch (const std::exception& e) {
        check(false, what + ": " + e.what());
      }
    }
}

// One rank's partial spoiled at pixel (x, y) of its rect; the error every rank throws.
template <class P, class Spoil>
void bad_pixel(const zscene<P>& zs, int culprit, Spoil&& spoil, const std::vector<std::string>& words, checker& check,
               MPI_Comm comm, const char* label) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  dsh::image<P> mine = zs.partials[std::size_t(me)];
  if (me == culprit && !mine.empty()) spoil(mine.at(mine.bounds().x0, mine.bounds().y0));
  int has = mine.empty() ? 0 : 1;
  MPI_Bcast(&has, 1, MPI_INT, culprit, comm);
  if (!has) return;  // that rank drew nothing to spoil
  std::string msg = "no error";
  try {
    dsh::mpi::zbuffer_compositor<P> c(comm, {.method = dsh::method::dsh_sf, .tiles = {2, 2}, .width = zs.l.width,
                                             .height = zs.l.height});
    (void)c.composite(mine);
  } catch (const dsh::error& e) {
    msg = e.what();
  }
  check(dsh_mpi_test::same_error_everywhere(msg, words, comm, label), label);
}

template <class P>
void run_errors(const zscene<P>& zs, checker& check, MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  const int culprit = n - 1;
  const std::string rank = "rank " + std::to_string(culprit);
  bad_pixel(zs, culprit, [](P& p) { p.z = std::numeric_limits<float>::quiet_NaN(); }, {rank, ".z", "not a finite number"},
            check, comm, "NaN depth");
  bad_pixel(zs, culprit, [](P& p) { p.z = 1.5f; }, {rank, ".z", "outside [0, 1]"}, check, comm, "depth 1.5");
  if constexpr (std::is_same_v<P, dsh::rgbz32f>)
    bad_pixel(zs, culprit, [](P& p) { p.g = -0.25f; }, {rank, ".g", "negative colour"}, check, comm, "negative colour");
  else
    bad_pixel(zs, culprit, [](P& p) { p.unused = 7; }, {rank, ".unused", "must be 0"}, check, comm, "unused byte");
  // Options that differ, and a frame number out of step.
  std::string msg = "no error";
  try {
    dsh::mpi::zbuffer_compositor<P> c(comm, {.method = dsh::method::bswap, .width = zs.l.width,
                                             .height = zs.l.height + (me == culprit ? 1 : 0)});
    (void)c.composite(zs.partials[std::size_t(me)]);
  } catch (const dsh::error& e) {
    msg = e.what();
  }
  if (n > 1) check(dsh_mpi_test::same_error_everywhere(msg, {rank, "options.height"}, comm, "height differs"), "height differs");
  msg = "no error";
  try {
    dsh::mpi::zbuffer_compositor<P> c(comm, {.method = dsh::method::dsh_rf, .width = zs.l.width, .height = zs.l.height});
    (void)c.composite(zs.partials[std::size_t(me)], me == culprit ? 8 : 7);
  } catch (const dsh::error& e) {
    msg = e.what();
  }
  if (n > 2) check(dsh_mpi_test::same_error_everywhere(msg, {rank, "frame"}, comm, "frame number skew"), "frame skew");
  // A rank whose compositor has another wire format (24-bit depth).
  if constexpr (std::is_same_v<P, dsh::rgb8z32f>) {
    msg = "no error";
    try {
      const dsh::mpi::zbuffer_options o{.method = dsh::method::radixk, .width = zs.l.width, .height = zs.l.height};
      if (me == culprit) (void)dsh::mpi::zbuffer_compositor<P, dsh::rgb8z24>(comm, o).composite(zs.partials[std::size_t(me)]);
      else (void)dsh::mpi::zbuffer_compositor<P>(comm, o).composite(zs.partials[std::size_t(me)]);
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    if (n > 1)
      check(dsh_mpi_test::same_error_everywhere(msg, {rank, "options.wire", "rgb8z24", "rank 0's rgb8z32f"}, comm,
                                                "wire format differs"),
            "wire format differs");
  }
}

// Rank q holds partials q, q + n and q + 2n of a scene of 3n (some empty).
template <class P>
void run_several(unsigned seed, checker& check, MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  const zscene<P> zs = make_zscene<P>(seed, 3 * n);
  const int w = zs.l.width, h = zs.l.height;
  std::vector<dsh::image<P>> own;
  for (int j = me; j < 3 * n; j += n) own.push_back(zs.partials[std::size_t(j)]);
  auto views = [](const std::vector<dsh::image<P>>& images) {
    std::vector<dsh::image_view<const P>> v;
    for (const dsh::image<P>& img : images) v.push_back(img.const_view());
    return v;
  };
  const std::vector<dsh::image_view<const P>> mine = views(own);
  for (const dsh::strategy& m : dsh::strategies)
    for (const dsh::mpi::result::spec result : {dsh::mpi::result::gather(0), dsh::mpi::result::distributed()}) {
      const std::string what = std::string(dsh::depth_traits<P>::name) + " several partials per rank, " +
                               std::string(m.name) + (result.gather ? " gathered" : " distributed");
      try {
        dsh::mpi::zbuffer_compositor<P> c(comm, {.method = m, .tiles = {2, 3}, .result = result, .width = w, .height = h,
                                                 .validate = true});
        const dsh::mpi::depth_frame<P> f = c.composite(std::span<const dsh::image_view<const P>>(mine));
        int wrong = 0;
        std::vector<int> seen(std::size_t(w) * std::size_t(h), 0);
        auto compare = [&](const dsh::image<P>& img) {
          const dsh::rect b = img.bounds();
          for (int y = b.y0; y < b.y1; ++y)
            for (int x = b.x0; x < b.x1; ++x) {
              ++seen[std::size_t(y) * std::size_t(w) + std::size_t(x)];
              wrong += img.at(x, y) == fold_at(zs, x, y) ? 0 : 1;
            }
        };
        if (result.gather && me == 0) compare(f.final_image);
        if (!result.gather)
          for (const dsh::image<P>& piece : f.owned) compare(piece);
        std::vector<int> all(seen.size(), 0);
        MPI_Allreduce(seen.data(), all.data(), int(seen.size()), MPI_INT, MPI_SUM, comm);
        int not_once = 0;
        for (int v : all) not_once += v == 1 ? 0 : 1;
        check(not_once == 0, what + ": " + std::to_string(not_once) + " pixels not exactly once in the result");
        check(wrong == 0, what + ": " + std::to_string(wrong) + " pixels differ from the fold of every partial");
      } catch (const std::exception& e) {
        check(false, what + ": " + e.what());
      }
    }
  // A bad pixel in the last rank's second partial, and a partial outside the screen.
  const int culprit = n - 1;
  const std::string rank = "rank " + std::to_string(culprit);
  std::vector<dsh::image<P>> spoiled = own;
  int has = spoiled[1].empty() ? 0 : 1;
  MPI_Bcast(&has, 1, MPI_INT, culprit, comm);
  if (has) {
    if (me == culprit) spoiled[1].at(spoiled[1].bounds().x1 - 1, spoiled[1].bounds().y1 - 1).z = 2.0f;
    std::string msg = "no error";
    try {
      dsh::mpi::zbuffer_compositor<P> c(comm, {.method = dsh::method::dsh_rf, .tiles = {2, 2}, .width = w, .height = h});
      const std::vector<dsh::image_view<const P>> v = views(spoiled);
      (void)c.composite(std::span<const dsh::image_view<const P>>(v));
    } catch (const dsh::error& e) {
      msg = e.what();
    }
    check(dsh_mpi_test::same_error_everywhere(msg, {rank, "partials[1].pixel (", ").z", "outside [0, 1]"}, comm,
                                              "bad pixel in a second partial"),
          "bad pixel in a second partial");
  }
  std::string msg = "no error";
  try {
    dsh::mpi::zbuffer_compositor<P> c(comm, {.method = dsh::method::bswap, .width = w, .height = h});
    std::vector<dsh::image<P>> moved = own;
    moved.push_back(dsh::image<P>(dsh::rect{w - 1, 0, w + 1, 1}));  // one column past the screen
    moved.back().at(w - 1, 0) = P{};
    if (me != culprit) moved.pop_back();
    const std::vector<dsh::image_view<const P>> v = views(moved);
    (void)c.composite(std::span<const dsh::image_view<const P>>(v));
  } catch (const dsh::error& e) {
    msg = e.what();
  }
  check(dsh_mpi_test::same_error_everywhere(msg, {rank, "partials[3].bounds", "outside the"}, comm,
                                            "a partial outside the screen"),
        "a partial outside the screen");
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 4;
  checker check{me, 0};
  try {
    for (int seed = 0; seed < seeds; ++seed) {
      run_zscene(make_zscene<dsh::rgbz32f>(unsigned(500 * n + seed), n), check, MPI_COMM_WORLD, "seed " + std::to_string(seed));
      run_zscene(make_zscene<dsh::rgb8z32f>(unsigned(700 * n + seed), n), check, MPI_COMM_WORLD, "seed " + std::to_string(seed));
      run_compositor(make_zscene<dsh::rgbz32f>(unsigned(900 * n + seed), n), check, MPI_COMM_WORLD, "seed " + std::to_string(seed));
      run_compositor(make_zscene<dsh::rgb8z32f>(unsigned(1100 * n + seed), n), check, MPI_COMM_WORLD, "seed " + std::to_string(seed));
      run_compositor<dsh::rgb8z32f, dsh::rgb8z24>(make_zscene<dsh::rgb8z32f>(unsigned(1200 * n + seed), n, 0, 0, true), check,
                                                  MPI_COMM_WORLD, "seed " + std::to_string(seed) + " fine depths");
    }
    for (int seed = 0; seed < 2; ++seed) {
      run_several<dsh::rgbz32f>(unsigned(1700 * n + seed), check, MPI_COMM_WORLD);
      run_several<dsh::rgb8z32f>(unsigned(1900 * n + seed), check, MPI_COMM_WORLD);
    }
    run_errors(make_zscene<dsh::rgbz32f>(unsigned(1300 * n), n), check, MPI_COMM_WORLD);
    run_errors(make_zscene<dsh::rgb8z32f>(unsigned(1500 * n), n), check, MPI_COMM_WORLD);
  } catch (const std::exception& e) {
    check(false, std::string("exception: ") + e.what());
  }
  const int failures = check.total(MPI_COMM_WORLD);
  if (me == 0) std::printf("test_zbuffer n=%d: %s (%d failures)\n", n, failures == 0 ? "OK" : "FAILED", failures);
  MPI_Finalize();
  return failures == 0 ? 0 : 1;
}
