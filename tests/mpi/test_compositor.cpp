// MPI compositor and exchange engine against the in-process engine.
//
// Run with any number of ranks (ctest runs 1-8; SimGrid 64
// and 256). For random scenes, every method, wire format and encoding:
//  * the gathered image equals the in-process engine's for the same layout
//    and schedule, bit for bit;
//  * it is within the documented bound of the exact front-to-back composite;
//  * distributed results equal the gathered image, and own every pixel once;
//  * a root that plans only its own tiles (no validation) gathers the same image;
//  * all-empty and single-contributor scenes, and automatic tiles, work.
// usage: test_compositor [seeds] [max_side] [all]   (all = 0: fewer format/encoding
// combinations, for large simulated runs)
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "common.hpp"
#include "dsh/mpi/compositor.hpp"

using dsh_mpi_test::checker;
using dsh_mpi_test::scene;

namespace {

template <class W>
bool same_as_in_process(const dsh::mpi::compositor& c, const scene& s, const dsh::image<dsh::rgba32f>& got, bool runs) {
  const auto v = dsh_mpi_test::views(s);
  const auto want = dsh::serial::composite<dsh::rgba32f, W, dsh::rgba32f>(
      c.last_layout(), c.last_schedule(), std::span<const dsh::image_view<const dsh::rgba32f>>(v),
      dsh::engine_options{.encoding = runs ? dsh::encoding::active_runs : dsh::encoding::raw});
  return got == want;
}

struct wire_case {
  dsh::format wire;
  bool runs;
};

void run_scene(const scene& s, checker& check, MPI_Comm comm, const std::string& label, bool all_methods, bool all_cases) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  const int tx = std::max(1, std::min(s.width, 1 + int(s.width % 5))), ty = std::max(1, std::min(s.height, 1 + int(s.height % 4)));
  for (const dsh::strategy& m : dsh::strategies) {
    if (!all_methods && m != dsh::method::dsh_rf) continue;
    std::vector<wire_case> cases{{dsh::format::rgba32f, false}, {dsh::format::rgba16f, true}, {dsh::format::rgba8, true}};
    if (all_cases) cases.insert(cases.end(), {{dsh::format::rgba32f, true}, {dsh::format::rgba16f, false}, {dsh::format::rgba8, false}});
    for (const auto [wire, runs] : cases) {
      {
        const std::string what = label + " " + std::string(m.name) + " " +
                                 std::string(dsh::to_string(wire)) + (runs ? " runs" : " raw");
        dsh::mpi::options o;
        o.method = m;
        o.tiles = {tx, ty};
        o.width = s.width;
        o.height = s.height;
        o.wire = wire;
        o.encoding = runs ? dsh::encoding::active_runs : dsh::encoding::raw;
        o.validate = true;
        o.tight_tiles = runs;  // tight per-tile rects, and the ranks' rects alone, for every method
        o.result = dsh::mpi::result::gather(n - 1);  // a root other than 0 (when n > 1)
        // Gathered with the schedule reshaped for the root (the default) and as planned.
        dsh::image<dsh::rgba32f> gathered(s.width, s.height), delivered;
        for (const bool deliver : {true, false}) {
          const std::string how = what + (deliver ? " (deliver_to_root)" : " (as planned)");
          o.deliver_to_root = deliver;
          dsh::mpi::compositor c(comm, o);
          const dsh::mpi::frame f = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
          // Everybody gets the same statistics: stages is the most any rank
          // runs; the gathering root plans the whole screen, the others
          // their own tiles (which are part of it).
          check(f.stats.ranks == n && f.stats.stages >= c.last_schedule().stage_count() &&
                    (me != n - 1 || f.stats.stages == c.last_schedule().stage_count()),
                how + ": stats");
          if (me == n - 1) {
            const dsh::image<dsh::rgba32f>& img = f.final_image.as<dsh::rgba32f>();
            check(img.bounds() == (dsh::rect{0, 0, s.width, s.height}), how + ": gathered bounds");
            (deliver ? delivered : gathered) = img;
            const bool same = dsh::visit_format(wire, [&]<class W>() { return same_as_in_process<W>(c, s, img, runs); });
            check(same, how + ": differs from the in-process engine");
            const double ratio = dsh::visit_format(wire, [&]<class W>() {
              return dsh_mpi_test::worst_error_ratio<W>(s, c.last_schedule(), img);
            });
            check(ratio <= 1.0, how + ": error " + std::to_string(ratio) + " x the bound");
          } else {
            check(f.final_image.empty(), how + ": non-root got an image");
          }
          // Without validation the root plans only its own tiles too (with tight
          // rects, or from collective_gather_from ranks on), and places the other
          // owners' regions from their messages: the same image. With
          // collective_gather_from = 1 the gather is one MPI_Gatherv at any n
          // (otherwise only from 512 ranks on): the same image again.
          o.validate = false;
          dsh::mpi::compositor own(comm, o);
          const dsh::mpi::frame h = own.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
          dsh::mpi::frame hc;
          if (deliver) {
            o.collective_gather_from = 1;
            dsh::mpi::compositor collective(comm, o);
            hc = collective.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
            o.collective_gather_from = dsh::mpi::collective_gather_ranks;
          }
          o.validate = true;
          if (me == n - 1) {
            check(h.final_image.as<dsh::rgba32f>() == f.final_image.as<dsh::rgba32f>(),
                  how + ": the root planning its own tiles changed the image");
            if (deliver)
              check(hc.final_image.as<dsh::rgba32f>() == f.final_image.as<dsh::rgba32f>(),
                    how + ": the gather by one MPI_Gatherv changed the image");
            check(own.last_roles() == dsh::mpi::roles_of(own.settings(), me, dsh::format::rgba32f),
                  how + ": the frame's roles are not roles_of its options");
            if (own.last_roles().plans_only_own_tiles) {
              const dsh::schedule& rs = own.last_schedule();
              const std::vector<int> part = dsh::tiles_taking_part(
                  m, own.last_layout(), dsh::tiling(s.width, s.height, rs.tile_columns, rs.tile_rows), me);
              bool only_own = true;
              const dsh::tiling rt(s.width, s.height, rs.tile_columns, rs.tile_rows);
              for (const dsh::task& k : rs.tasks) only_own = only_own && std::binary_search(part.begin(), part.end(), k.tile);
              for (const dsh::owner_region& ow : rs.owners)
                only_own = only_own && std::binary_search(part.begin(), part.end(), rt.tile_of(ow.region.x0, ow.region.y0));
              check(only_own, how + ": without validation the root planned tiles it takes no part in");
            }
          }
        }
        // Lossless on the wire, reversing transfers changes no bit.
        if (me == n - 1 && wire == dsh::format::rgba32f) check(delivered == gathered, what + ": deliver_to_root changed the image");
        // Distributed: every rank's owned regions equal the image gathered as planned.
        o.result = dsh::mpi::result::distributed();
        dsh::mpi::compositor d(comm, o);
        const dsh::mpi::frame g = d.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
        MPI_Bcast(gathered.pixels().data(), int(gathered.pixels().size_bytes()), MPI_BYTE, n - 1, comm);
        for (const dsh::any_image& any : g.owned) {
          const dsh::image<dsh::rgba32f>& piece = any.as<dsh::rgba32f>();
          for (int y = piece.bounds().y0; y < piece.bounds().y1; ++y)
            for (int x = piece.bounds().x0; x < piece.bounds().x1; ++x)
              if (!(piece.at(x, y) == gathered.at(x, y))) {
                check(false, what + ": distributed differs from gathered at (" + std::to_string(x) + "," + std::to_string(y) + ")");
                y = piece.bounds().y1;
                break;
              }
        }
        int owned = 0;
        for (const dsh::owner_region& ow : d.last_schedule().owners) owned += ow.owner == me ? 1 : 0;
        owned += int(dsh::unowned_regions(d.last_layout(), d.last_schedule(), me).size());  // the pixels nobody owns it takes
        check(int(g.owned.size()) == owned, what + ": owned piece count");
      }
    }
  }
}

// Distributed results own every pixel of the screen once (issue 24): for
// every method, on screens mostly left empty (small rects, some ranks with
// none: DSH leaves such tiles without an owner), with tight tiles and not,
// with every rank planning the whole screen (validate) and only its own
// tiles, with a transparent and an opaque background. Every rank's pieces
// are sent to rank 0, which checks that they cover the screen, each pixel
// once, and that each piece equals the gathered image (background included).
// roles_of on a table of options (pure; the frames above check that every
// frame runs with the roles of its options).
void roles_table(checker& check) {
  using dsh::format;
  using dsh::mpi::roles_of;
  dsh::mpi::options o;
  o.method = dsh::method::dsh_rf;
  o.result = dsh::mpi::result::gather(2);
  o.validate = true;  // a validating root plans every tile; the others their own; the root knows every owner
  auto r = roles_of(o, 2, format::rgba32f);
  check(r.gathered && r.root && r.plans_every_tile && !r.plans_only_own_tiles && !r.learns_gather_sizes,
        "roles: validating root");
  r = roles_of(o, 0, format::rgba32f);
  check(!r.root && r.plans_only_own_tiles && !r.plans_every_tile && !r.learns_gather_sizes, "roles: validating non-root");
  o.validate = false;  // the root plans its own tiles like any rank, and learns the gather's sizes first
  r = roles_of(o, 2, format::rgba32f);
  check(r.root && r.plans_only_own_tiles && !r.plans_every_tile && r.learns_gather_sizes, "roles: root without validation");
  check(r.delivers_to_root && r.result_is_buffer && !r.composites_in_rgba8 && !r.rounds_partials, "roles: float root");
  o.method = dsh::method::bswap;  // plans the whole screen on every rank: the root knows every owner
  r = roles_of(o, 2, format::rgba32f);
  check(!r.plans_only_own_tiles && !r.plans_every_tile && !r.learns_gather_sizes, "roles: binary swap root");
  o.method = dsh::method::dsh_rf;
  o.wire = format::rgba8;  // a lossy wire: no deliver_to; a float buffer with an rgba8 result is not the result
  o.final_format = format::rgba8;
  o.native_rgba8 = false;
  r = roles_of(o, 2, format::rgba32f);
  check(!r.delivers_to_root && !r.composites_in_rgba8 && !r.result_is_buffer, "roles: rgba8 wire, float path");
  o.native_rgba8 = true;  // the native 8-bit path: rgba8 partials as they are, float ones rounded first
  r = roles_of(o, 2, format::rgba8);
  check(r.composites_in_rgba8 && !r.rounds_partials && r.result_is_buffer, "roles: native path, rgba8 partials");
  r = roles_of(o, 2, format::rgba32f);
  check(r.composites_in_rgba8 && r.rounds_partials && r.result_is_buffer, "roles: native path, float partials");
  r = roles_of(o, 1, format::rgba16f);
  check(r.composites_in_rgba8 && r.rounds_partials && !r.root && !r.result_is_buffer, "roles: native path, non-root");
  o.result = dsh::mpi::result::distributed();
  r = roles_of(o, 2, format::rgba8);
  check(!r.gathered && !r.root && !r.learns_gather_sizes && !r.delivers_to_root && !r.result_is_buffer &&
            r.plans_only_own_tiles,
        "roles: distributed");
  o.validate = true;  // every rank validates the whole schedule: every rank plans every tile
  r = roles_of(o, 2, format::rgba8);
  check(!r.plans_only_own_tiles, "roles: distributed, validating");
}

void every_pixel_owned(checker& check, MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  for (unsigned seed = 0; seed < (n > 16 ? 1u : 3u); ++seed) {  // one under SimGrid
    scene s;
    s.width = 64 + int(seed) * 7;
    s.height = 48 - int(seed) * 5;
    std::mt19937 rng(4242u + seed);
    auto uniform = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
    s.order.resize(std::size_t(n));
    std::iota(s.order.begin(), s.order.end(), 0);
    std::shuffle(s.order.begin(), s.order.end(), rng);
    for (int q = 0; q < n; ++q) {
      dsh::image<dsh::rgba32f> f(s.width, s.height);
      if (uniform(0, 4) != 0) {
        const int w = uniform(1, 12), h = uniform(1, 12);
        const int x0 = uniform(0, s.width - w), y0 = uniform(0, s.height - h);
        for (int y = y0; y < y0 + h; ++y)
          for (int x = x0; x < x0 + w; ++x) f.at(x, y) = {0.25f, 0.125f, 0.0625f, 0.5f};
      }
      s.frames.push_back(std::move(f));
    }
    for (const dsh::strategy& m : dsh::strategies)
      for (const bool tight : {false, true})
        for (const bool validate : {false, true})
          for (const bool opaque : {false, true}) {
            const std::string what = "every pixel owned: seed " + std::to_string(seed) + " " + std::string(m.name) +
                                     (tight ? " tight" : "") + (validate ? " validated" : " own tiles") +
                                     (opaque ? " background" : "");
            dsh::mpi::options o{.method = m, .tiles = {4, 3}, .result = dsh::mpi::result::gather(0),
                                .width = s.width, .height = s.height, .validate = validate, .tight_tiles = tight};
            if (opaque) o.background = {0.5f, 0.25f, 0.75f, 1.0f};
            const dsh::image_view<const dsh::rgba32f> mine = s.frames[std::size_t(me)].const_view();
            dsh::mpi::compositor gathering(comm, o);
            const dsh::mpi::frame g = gathering.composite(mine, s.order[std::size_t(me)]);
            dsh::image<dsh::rgba32f> want(s.width, s.height);
            if (me == 0) want = g.final_image.as<dsh::rgba32f>();
            MPI_Bcast(want.pixels().data(), int(want.pixels().size_bytes()), MPI_BYTE, 0, comm);
            o.result = dsh::mpi::result::distributed();
            dsh::mpi::compositor distributed(comm, o);
            const dsh::mpi::frame d = distributed.composite(mine, s.order[std::size_t(me)]);
            std::vector<int> rects;
            bool same = true;
            for (const dsh::any_image& piece : d.owned) {
              const dsh::image<dsh::rgba32f>& p = piece.as<dsh::rgba32f>();
              const dsh::rect b = p.bounds();
              rects.insert(rects.end(), {b.x0, b.y0, b.x1, b.y1});
              for (int y = b.y0; y < b.y1 && same; ++y)
                for (int x = b.x0; x < b.x1 && same; ++x) same = p.at(x, y) == want.at(x, y);
            }
            check(same, what + ": a piece differs from the gathered image");
            const std::vector<int> all = dsh_mpi_test::gather_ints(rects, 0, comm);
            if (me != 0) continue;
            std::vector<int> owners(std::size_t(s.width) * std::size_t(s.height), 0);
            bool inside = true;
            for (std::size_t e = 0; e + 3 < all.size(); e += 4) {
              const dsh::rect b{all[e], all[e + 1], all[e + 2], all[e + 3]};
              inside = inside && dsh::rect{0, 0, s.width, s.height}.contains(b) && !b.empty();
              if (!inside) break;
              for (int y = b.y0; y < b.y1; ++y)
                for (int x = b.x0; x < b.x1; ++x) ++owners[std::size_t(y) * std::size_t(s.width) + std::size_t(x)];
            }
            check(inside, what + ": a piece is empty or outside the screen");
            const auto unowned = std::count(owners.begin(), owners.end(), 0);
            const auto twice = std::count_if(owners.begin(), owners.end(), [](int c) { return c > 1; });
            check(unowned == 0 && twice == 0, what + ": " + std::to_string(unowned) + " pixels owned by no rank, " +
                                                  std::to_string(twice) + " by more than one");
          }
  }
}

// The exchange engine on its own, both ways of running the wire (stage by
// stage, and everything posted as early as the pixels allow) and with chunks
// of the smallest size, so that chunked messages of several stages are in
// flight together: every rank's working buffer equals the in-process
// engine's, bit for bit.
void direct_exchange(const scene& s, checker& check, MPI_Comm comm) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  const auto v = dsh_mpi_test::views(s);
  for (const dsh::strategy& m : dsh::strategies) {
    // validate: every rank plans (and checks) the whole screen, so that
    // last_schedule() is the whole schedule, not this rank's tiles of it.
    dsh::mpi::compositor c(comm, {.method = m, .tiles = {3, 2}, .result = dsh::mpi::result::distributed(),
                                  .width = s.width, .height = s.height, .validate = true});
    (void)c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    const dsh::layout& l = c.last_layout();
    // As planned, and reshaped for a root (one pair then talks in several stages).
    for (const dsh::schedule& sched : {c.last_schedule(), dsh::deliver_to(l, c.last_schedule(), int(s.frames.size()) - 1)})
    for (const bool staged : {true, false})
      for (const std::size_t chunk : {dsh::mpi::min_max_message_bytes, dsh::mpi::default_max_message_bytes})
        dsh::visit_format(chunk == dsh::mpi::min_max_message_bytes ? dsh::format::rgba32f : dsh::format::rgba16f, [&]<class W>() {
          const std::string what = "exchange " + std::string(m.name) + (staged ? " staged" : " posted ahead") + " chunks " +
                                   std::to_string(chunk) + " " + std::string(dsh::pixel_traits<W>::name) +
                                   (sched.tasks.size() == c.last_schedule().tasks.size() ? "" : " delivered");
          dsh::image<dsh::rgba32f> buffer;
          dsh::fill_working_buffer<dsh::rgba32f, dsh::rgba32f>(buffer, l, dsh::buffer_hulls(l, sched)[std::size_t(me)], me,
                                                               s.frames[std::size_t(me)].const_view());
          const dsh::traffic t = dsh::mpi::exchange<W, dsh::rgba32f>(
              comm, l, sched, buffer, {dsh::encoding::active_runs, 7000, chunk, staged});
          std::vector<dsh::traffic> per_rank;
          const auto want = dsh::serial::run<dsh::rgba32f, W, dsh::rgba32f>(
              l, sched, std::span<const dsh::image_view<const dsh::rgba32f>>(v), {}, &per_rank);
          check(buffer == want[std::size_t(me)], what + ": buffer differs from the in-process engine's");
          check(t == per_rank[std::size_t(me)], what + ": traffic differs from the in-process engine's");
        });
  }
}

// One pair that talks in several stages, in both directions, with messages
// of many chunks: posted ahead, they are in flight together, and only their
// tags keep their chunks apart.
void pair_in_several_stages(checker& check, MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  if (n < 2) return;
  const int w = 48, h = 40;
  dsh::layout l{.width = w, .height = h, .order = {}, .rects = {}};
  std::vector<dsh::image<dsh::rgba32f>> partials;
  for (int q = 0; q < n; ++q) {
    l.order.push_back(n - 1 - q);
    l.rects.push_back({0, 0, w, h});
    dsh::image<dsh::rgba32f> img(l.rects.back());
    for (std::size_t i = 0; i < img.pixels().size(); ++i) {
      const float a = float((i * 7 + std::size_t(q) * 13) % 97) / 97.0f;
      img.pixels()[i] = {a * 0.5f, a * 0.25f, a * 0.125f, a};
    }
    partials.push_back(std::move(img));
  }
  dsh::schedule sched;
  sched.ranks = n;
  sched.width = w;
  sched.height = h;
  const dsh::rect left{0, 0, w / 2, h}, right{w / 2, 0, w, h}, all{0, 0, w, h};
  sched.tasks = {dsh::task{0, 0, 0, 1, left, true}, dsh::task{0, 0, 1, 0, right, false}, dsh::task{0, 1, 0, 1, right, true},
                 dsh::task{0, 2, 1, 0, all, false}, dsh::task{0, 3, 0, 1, left, true}};
  sched.owners = {{all, 0}};
  std::vector<dsh::image_view<const dsh::rgba32f>> v;
  for (const auto& p : partials) v.push_back(p.const_view());
  const auto want = dsh::serial::run<dsh::rgba32f, dsh::rgba32f, dsh::rgba32f>(l, sched, std::span<const dsh::image_view<const dsh::rgba32f>>(v));
  for (const bool staged : {true, false}) {
    dsh::image<dsh::rgba32f> buffer;
    dsh::fill_working_buffer<dsh::rgba32f, dsh::rgba32f>(buffer, l, dsh::buffer_hulls(l, sched)[std::size_t(me)], me,
                                                         partials[std::size_t(me)].const_view());
    (void)dsh::mpi::exchange<dsh::rgba32f, dsh::rgba32f>(comm, l, sched, buffer,
                                                         {dsh::encoding::raw, 7000, dsh::mpi::min_max_message_bytes, staged});
    check(buffer == want[std::size_t(me)], std::string("one pair in four stages, ") + (staged ? "staged" : "posted ahead") +
                                               ": buffer differs from the in-process engine's");
  }
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 6;
  const int max_side = argc > 2 ? std::atoi(argv[2]) : 48;
  const bool all = argc > 3 ? std::atoi(argv[3]) != 0 : true;
  const int root = n - 1;  // where results are gathered and checked
  auto scene_for = [&](unsigned seed, int side, bool empty = false) {
    return dsh_mpi_test::make_scene(seed, n, side, empty, me == root ? -1 : me);
  };
  checker check{me, 0};
  try {
    for (int seed = 0; seed < seeds; ++seed)
      run_scene(scene_for(unsigned(1000 * n + seed), max_side), check, MPI_COMM_WORLD, "seed " + std::to_string(seed), true, all);
    run_scene(scene_for(7u, max_side, true), check, MPI_COMM_WORLD, "all empty", false, all);
    pair_in_several_stages(check, MPI_COMM_WORLD);
    roles_table(check);
    every_pixel_owned(check, MPI_COMM_WORLD);
    // Each rank replays the whole schedule in process here, 48 times per
    // scene: at 256 simulated ranks that alone ran past the test's timeout.
    // Native runs (n = 1..8) and SimGrid at 64 ranks cover it.
    const bool large = n > 64;
    if (!large)
      for (unsigned seed = 0; seed < 2; ++seed) direct_exchange(dsh_mpi_test::make_scene(300u + seed, n, 40), check, MPI_COMM_WORLD);
    // Only rank 0 has pixels.
    scene one = dsh_mpi_test::make_scene(8u, n, max_side, false, me == root ? -1 : 0);
    for (std::size_t q = 1; q < one.frames.size(); ++q) one.frames[q] = dsh::image<dsh::rgba32f>(one.width, one.height);
    run_scene(one, check, MPI_COMM_WORLD, "one contributor", false, all);
    // Automatic tiles: the cost model picks D the same on every rank.
    const scene s = scene_for(9u, 96);
    dsh::mpi::compositor c(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = dsh::mpi::auto_tiles,
                                            .result = dsh::mpi::result::gather(root), .width = s.width,
                                            .height = s.height, .validate = true});
    const auto f = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    check(!c.last_tile_estimates().empty(), "auto tiles: estimates");
    if (me == root) check(same_as_in_process<dsh::rgba32f>(c, s, f.final_image.as<dsh::rgba32f>(), true), "auto tiles: result");
    const auto again = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
    if (me == root) check(again.final_image == f.final_image, "auto tiles: second frame");
    if (me == root) std::printf("auto tiles chose %dx%d; stats %s\n", f.stats.tile_columns, f.stats.tile_rows, f.stats.to_json().c_str());
    // Frame after frame the search explores and refits from measured times
    // (dsh/tile_search.hpp): every rank must choose the same tiling and hold
    // the same estimates, and the image must be bitwise the one fixed tiles
    // with that tiling give.
    std::vector<int> seen;
    for (int frame = 0; frame < (large ? 4 : 12); ++frame) {
      const auto g = c.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
      std::vector<double> mine{double(g.stats.tile_columns), double(g.stats.tile_rows)};
      for (const auto& e : c.last_tile_estimates()) mine.push_back(e.seconds);
      std::vector<double> first = mine;
      MPI_Bcast(first.data(), int(first.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      int same = first == mine, all_same = 0;
      MPI_Allreduce(&same, &all_same, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      check(all_same == 1, "auto tiles: frame " + std::to_string(frame) + ": ranks differ in tiling or estimates");
      dsh::mpi::compositor fixed(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf,
                                                  .tiles = {g.stats.tile_columns, g.stats.tile_rows},
                                                  .result = dsh::mpi::result::gather(root), .width = s.width,
                                                  .height = s.height, .validate = true});
      const auto h = fixed.composite(s.frames[std::size_t(me)].const_view(), s.order[std::size_t(me)]);
      if (me == root)
        check(h.final_image == g.final_image, "auto tiles: frame " + std::to_string(frame) + ": differs from fixed " +
                                                  std::to_string(g.stats.tile_columns) + "x" + std::to_string(g.stats.tile_rows));
      seen.push_back(g.stats.tile_columns);
    }
    if (me == root) {
      std::printf("auto tiles, frames 2-%d chose sides", int(seen.size()) + 1);
      for (int side : seen) std::printf(" %d", side);
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: unexpected exception: %s\n", me, e.what());
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  const int failures = check.total(MPI_COMM_WORLD);
  if (me == 0) std::printf("test_compositor: %d ranks, %s\n", n, failures ? "FAILED" : "all checks passed");
  MPI_Finalize();
  return failures ? 1 : 0;
}
