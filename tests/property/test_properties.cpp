// Property tests (rapidcheck): over's algebra within its bounds, every
// planner's schedules valid on random layouts, DSH stage bounds, the engine
// against exact arithmetic, visibility order against ray casting, and dsh's
// own engine through dsh::testing::check_compositor (as another project would).
// Reproduce a failure with RC_PARAMS="seed=<printed seed>".
#include <catch2/catch.hpp>
#include <rapidcheck/catch.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <sstream>

#include "dsh/dsh.hpp"
#include "dsh/scene.hpp"
#include "support/exact.hpp"
#include "support/hand_schedule.hpp"
#include "dsh/testing.hpp"  // the generators and properties anyone can use (dsh::testing)

using dsh::testing::gen_layout;
using dsh::testing::gen_pixel;

namespace {

template <dsh::pixel_format P>
void over_algebra() {
  rc::prop(std::string("over is associative within its bound: ") + std::string(dsh::pixel_traits<P>::name), [] {
    const P a = *gen_pixel<P>(), b = *gen_pixel<P>(), c = *gen_pixel<P>();
    const P left = dsh::over(dsh::over(a, b), c);
    const P right = dsh::over(a, dsh::over(b, c));
    const auto exact = dsh_test::over_long(dsh_test::over_long(dsh_test::exact_long(a), dsh_test::exact_long(b)),
                                           dsh_test::exact_long(c));
    const long double bound = dsh::composite_error_bound<P>(3) + 1e-15L;
    RC_ASSERT(dsh_test::composite_norm_error(left, exact) <= bound);
    RC_ASSERT(dsh_test::composite_norm_error(right, exact) <= bound);
    // Hence |left - right| <= 2 * bound in the same norm.
    RC_ASSERT(dsh_test::composite_norm_error(left, dsh_test::exact_long(right)) <= 2 * bound);
  });
  rc::prop(std::string("transparent is the identity, opaque absorbs: ") + std::string(dsh::pixel_traits<P>::name), [] {
    const P a = *gen_pixel<P>(), b = *gen_pixel<P>();
    RC_ASSERT(dsh::over(dsh::transparent<P>(), a) == a);
    RC_ASSERT(dsh::over(a, dsh::transparent<P>()) == a);
    P opaque = a;
    opaque.a = dsh::pixel_traits<P>::encode(1.0f);
    RC_ASSERT(dsh::over(opaque, b) == opaque);
  });
}

// Ranks with empty rects, odd screens, 1..32 tiles per side: every method's schedule validates.
void all_planners_valid(const dsh::layout& l, int tx, int ty) {
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    try {
      dsh::validate(l, s);
    } catch (const dsh::schedule_error& e) {
      RC_FAIL(std::string(m.name) + ": " + e.what());
    }
  }
}

int ceil_log2(int m) {
  int s = 0;
  while ((1 << s) < m) ++s;
  return s;
}

// Random partial images over each rank's rect; some pixels transparent.
template <dsh::pixel_format P>
std::vector<dsh::image<P>> random_partials(const dsh::layout& l) {
  std::vector<dsh::image<P>> out;
  for (int q = 0; q < l.size(); ++q) {
    dsh::image<P> img(l.rects[std::size_t(q)]);
    const bool sparse = *rc::gen::arbitrary<bool>();
    for (auto& p : img.pixels())
      p = (sparse && *rc::gen::inRange(0, 3) == 0) ? dsh::transparent<P>() : *gen_pixel<P>();
    out.push_back(std::move(img));
  }
  return out;
}

template <dsh::pixel_format Accum, dsh::pixel_format Wire>
void engine_matches_exact(const dsh::layout& l, const dsh::schedule& s,
                          const std::vector<dsh::image<Accum>>& partials) {
  const auto result = dsh::serial::composite<Accum, Wire>(l, s, partials);
  const auto again = dsh::serial::composite<Accum, Wire>(l, s, partials);
  RC_ASSERT(result == again);  // bitwise reproducible
  // Active-pixel encoding changes the bytes on the wire, never the image.
  const auto runs = dsh::serial::composite<Accum, Wire>(l, s, partials, dsh::engine_options{.encoding = dsh::encoding::active_runs});
  RC_ASSERT(result == runs);
  const auto serial = dsh::serial::composite_front_to_back<Accum>(l, partials);
  const std::vector<int> ranks = dsh::front_to_back(l);
  for (int y = 0; y < l.height; ++y)
    for (int x = 0; x < l.width; ++x) {
      dsh_test::long_pixel exact;
      int m = 0, sends = 0;
      for (const dsh::task& t : s.tasks) sends += t.region.contains(x, y) ? 1 : 0;
      for (auto it = ranks.rbegin(); it != ranks.rend(); ++it) {  // back to front: exact = p over exact
        const int q = *it;
        if (!l.rects[std::size_t(q)].contains(x, y)) continue;
        exact = dsh_test::over_long(dsh_test::exact_long(partials[std::size_t(q)].at(x, y)), exact);
        ++m;
      }
      const long double bound = dsh::composite_error_bound<Accum, Wire>(m, sends) + 1e-15L;
      const long double err = dsh_test::composite_norm_error(result.at(x, y), exact);
      if (err > bound) {
        RC_FAIL(s.method + " pixel (" + std::to_string(x) + "," + std::to_string(y) +
                ") m=" + std::to_string(m) + " sends=" + std::to_string(sends) + " error " + std::to_string(double(err)) + " > bound " +
                std::to_string(double(bound)));
      }
      RC_ASSERT(dsh_test::composite_norm_error(serial.at(x, y), exact) <= dsh::composite_error_bound<Accum>(m) + 1e-15L);
    }
}

// Slab intersection of a ray with a box: entry and exit distances.
bool hit(const dsh::ray& r, const dsh::box& b, double& t0, double& t1) {
  t0 = -1e300;
  t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(r.direction[a]) < 1e-15) {
      if (r.origin[a] < b.lo[a] || r.origin[a] > b.hi[a]) return false;
      continue;
    }
    double u = (b.lo[a] - r.origin[a]) / r.direction[a], v = (b.hi[a] - r.origin[a]) / r.direction[a];
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
  }
  return t1 > t0 + 1e-9 && t1 > 0;
}

}  // namespace

TEST_CASE("over: associativity, identity and absorption", "[property][over]") {
  over_algebra<dsh::rgba32f>();
  over_algebra<dsh::rgba16f>();
  over_algebra<dsh::rgba8>();
}

TEST_CASE("every planner's schedule passes validate on random layouts", "[property][plan]") {
  rc::prop("random rect layouts, n 1..256, odd screens, 1..32 tiles per side", [] {
    const dsh::layout l = *gen_layout(256, 97);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    all_planners_valid(l, tx, ty);
  });
  rc::prop("block-grid layouts from random cameras", [] {
    const dsh::layout l = *dsh::testing::gen_block_layout(5, 80);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    all_planners_valid(l, tx, ty);
  });
}

TEST_CASE("DSH stages per tile: ceil(log2 m) <= stages <= f(m)", "[property][dsh]") {
  rc::prop("per-tile stage bounds, RF and SF", [] {
    const dsh::layout l = *rc::gen::weightedOneOf<dsh::layout>({{1, gen_layout(256, 97)}, {1, dsh::testing::gen_block_layout(6, 120)}});
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::tiling t(l.width, l.height, tx, ty);
    const dsh::tile_participants p = dsh::participants(l, t);
    for (auto scheme : {dsh::plan::dsh_scheme::receiver_first, dsh::plan::dsh_scheme::sender_first}) {
      const dsh::schedule s = dsh::plan::dsh(l, t, scheme);
      const dsh::schedule_stats st = dsh::compute_stats(s);
      for (int d = 0; d < t.count(); ++d) {
        const int m = p.count(d);
        const int stages = st.tile_stages[std::size_t(d)];
        RC_ASSERT(stages >= ceil_log2(m));
        RC_ASSERT(stages <= dsh::plan::dsh_stage_bound(m));
        // Stage numbers in a tile are 0..stages-1 without gaps.
        int top = -1;
        for (const dsh::task& task : s.tasks)
          if (task.tile == d) top = std::max(top, task.stage);
        RC_ASSERT(top + 1 == stages);
      }
    }
  });
}

TEST_CASE("the in-process engine equals the exact composite within the bound", "[property][execute]") {
  rc::prop("every method, float accumulation, wire rgba32f / rgba16f / rgba8", [] {
    const dsh::layout l = *gen_layout(24, 33);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const auto partials = random_partials<dsh::rgba32f>(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    engine_matches_exact<dsh::rgba32f, dsh::rgba32f>(l, s, partials);
    engine_matches_exact<dsh::rgba32f, dsh::rgba16f>(l, s, partials);
    engine_matches_exact<dsh::rgba32f, dsh::rgba8>(l, s, partials);
  });
  rc::prop("16-bit and 8-bit accumulation", [] {
    const dsh::layout l = *gen_layout(12, 25);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    engine_matches_exact<dsh::rgba16f, dsh::rgba16f>(l, s, random_partials<dsh::rgba16f>(l));
    engine_matches_exact<dsh::rgba8, dsh::rgba8>(l, s, random_partials<dsh::rgba8>(l));
  });
}

TEST_CASE("deliver_to: the root receives its tiles' last transfers; same image, valid schedule", "[property][deliver]") {
  rc::prop("tiled methods, random root", [] {
    const dsh::layout l = *gen_layout(24, 33);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const auto partials = random_partials<dsh::rgba32f>(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>{dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::direct});
    const int root = *rc::gen::inRange(0, l.size());
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    const dsh::schedule d = dsh::deliver_to(l, s, root);
    dsh::validate(l, d);
    const dsh::schedule reversed_only = dsh::deliver_to(l, s, root, false);  // as for lossy wires
    dsh::validate(l, reversed_only);
    RC_ASSERT(reversed_only.tasks.size() <= s.tasks.size());
    RC_ASSERT(reversed_only.stage_count() <= s.stage_count());
    RC_ASSERT((dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, reversed_only, partials)) ==
              (dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, s, partials)));
    // For a root that plans only its tiles: the same image; a tile no task
    // or pixel of the root is in keeps its tasks and its owner.
    const dsh::schedule own = dsh::deliver_to(l, s, root, true, true);
    dsh::validate(l, own);
    RC_ASSERT((dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, own, partials)) ==
              (dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, s, partials)));
    {
      const dsh::tiling tt(l.width, l.height, tx, ty);
      const dsh::tile_participants pp = dsh::participants(l, tt);
      std::vector<char> roots(std::size_t(tt.count()), 0);
      for (int tile = 0; tile < tt.count(); ++tile)
        for (int j = pp.offsets[std::size_t(tile)]; j < pp.offsets[std::size_t(tile) + 1]; ++j)
          roots[std::size_t(tile)] = roots[std::size_t(tile)] || pp.ranks[std::size_t(j)] == root;
      for (const dsh::task& k : s.tasks)
        if (k.src == root || k.dst == root) roots[std::size_t(k.tile)] = 1;
      auto rootless_part = [&](const dsh::schedule& x) {
        std::pair<std::vector<dsh::task>, std::vector<dsh::owner_region>> out;
        for (const dsh::task& k : x.tasks)
          if (!roots[std::size_t(k.tile)]) out.first.push_back(k);
        for (const dsh::owner_region& o : x.owners)
          if (!roots[std::size_t(tt.tile_of(o.region.x0, o.region.y0))]) out.second.push_back(o);
        return out;
      };
      RC_ASSERT(rootless_part(own) == rootless_part(s));
    }
    // Reversed, dropped where the owner adds nothing, or one added per tile the root has no pixels in.
    const dsh::tiling tl(l.width, l.height, tx, ty);
    const dsh::tile_participants parts = dsh::participants(l, tl);
    auto root_in = [&](int tile) {
      for (int j = parts.offsets[std::size_t(tile)]; j < parts.offsets[std::size_t(tile) + 1]; ++j)
        if (parts.ranks[std::size_t(j)] == root) return true;
      return false;
    };
    std::size_t rootless = 0;
    for (const dsh::owner_region& o : s.owners) rootless += root_in(tl.tile_of(o.region.x0, o.region.y0)) ? 0 : 1;
    RC_ASSERT(d.tasks.size() <= s.tasks.size() + rootless);
    RC_ASSERT(d.owners.size() == s.owners.size());
    RC_ASSERT(d.stage_count() <= s.stage_count() + 1);
    std::int64_t root_owned_before = 0, root_owned_after = 0;
    for (std::size_t i = 0; i < s.owners.size(); ++i) {
      RC_ASSERT(d.owners[i].region == s.owners[i].region);
      if (s.owners[i].owner == root) RC_ASSERT(d.owners[i].owner == root);  // never taken away
      root_owned_before += s.owners[i].owner == root ? s.owners[i].region.area() : 0;
      root_owned_after += d.owners[i].owner == root ? d.owners[i].region.area() : 0;
    }
    RC_ASSERT(root_owned_after >= root_owned_before);
    for (const dsh::owner_region& o : d.owners)  // every tile without root pixels ends at the root
      if (!root_in(tl.tile_of(o.region.x0, o.region.y0))) RC_ASSERT(o.owner == root);
    // Lossless wire: bit for bit the same image.
    RC_ASSERT((dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, d, partials)) ==
              (dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, s, partials)));
    // Lossy wire: within the bound for the new schedule's sends.
    engine_matches_exact<dsh::rgba32f, dsh::rgba16f>(l, d, partials);
    // No tile is left whose last transfer leaves the root for the owner.
    for (const dsh::owner_region& o : d.owners) {
      if (o.owner == root) continue;
      const int tile = tl.tile_of(o.region.x0, o.region.y0);
      int last = -1, into = 0, from_root = 0;
      for (const dsh::task& t : d.tasks)
        if (t.tile == tile) last = std::max(last, t.stage);
      for (const dsh::task& t : d.tasks)
        if (t.tile == tile && t.stage == last && t.dst == o.owner) {
          ++into;
          from_root += t.src == root ? 1 : 0;
        }
      RC_ASSERT(!(into == 1 && from_root == 1));
    }
  });
  rc::prop("owners that are not whole tiles (binary swap, radix-k) are left alone", [] {
    const dsh::layout l = *gen_layout(16, 33);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>{dsh::method::bswap, dsh::method::radixk});
    const dsh::schedule s = dsh::make_plan(m, l);
    bool whole = false;
    for (const dsh::owner_region& o : s.owners) whole = whole || o.region == l.screen();
    RC_PRE(!whole);
    RC_ASSERT(dsh::deliver_to(l, s, *rc::gen::inRange(0, l.size())) == s);
  });
  rc::prop("a binary tree's whole-screen owner: reshaped from the schedule's data alone, same image", [] {
    const dsh::layout l = *gen_layout(16, 33);
    const auto partials = random_partials<dsh::rgba32f>(l);
    const int root = *rc::gen::inRange(0, l.size());
    const dsh::schedule s = dsh::make_plan(dsh::method::tree, l);
    const dsh::schedule d = dsh::deliver_to(l, s, root);
    dsh::validate(l, d);
    RC_ASSERT(d.stage_count() <= s.stage_count() + 1);
    RC_ASSERT((dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, d, partials)) ==
              (dsh::serial::composite<dsh::rgba32f, dsh::rgba32f>(l, s, partials)));
  });
}

TEST_CASE("partial fill: buffers hold only plan_fill's regions, sends read the partials; same image and traffic",
          "[property][fill]") {
  rc::prop("every method, every wire, raw and runs, with deliver_to", [] {
    const dsh::layout l = *gen_layout(24, 33);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    if (*rc::gen::arbitrary<bool>()) s = dsh::deliver_to(l, std::move(s), *rc::gen::inRange(0, l.size()));
    // Whole-screen partials: NaN outside the rank's rect (never to be read),
    // random inside, some pixels subnormal (to be flushed on every path).
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<dsh::image<dsh::rgba32f>> partials;
    for (const dsh::image<dsh::rgba32f>& inside : random_partials<dsh::rgba32f>(l)) {
      dsh::image<dsh::rgba32f> img(l.width, l.height);
      std::fill(img.pixels().begin(), img.pixels().end(), dsh::rgba32f{nan, nan, nan, nan});
      dsh::copy_pixels(inside.const_view(), img.view());
      const dsh::rect r = inside.bounds();
      for (int k = 0, count = r.empty() ? 0 : *rc::gen::inRange(0, 4); k < count; ++k)
        img.view().at(*rc::gen::inRange(r.x0, r.x1), *rc::gen::inRange(r.y0, r.y1)) = dsh::rgba32f{1e-40f, 0, 0, 1e-39f};
      partials.push_back(std::move(img));
    }
    std::vector<dsh::image_view<const dsh::rgba32f>> views;
    for (const auto& p : partials) views.push_back(p.const_view());
    const bool runs = *rc::gen::arbitrary<bool>();
    auto check = [&]<class W>() {
      std::vector<dsh::traffic> full_traffic, part_traffic;
      const auto full = dsh::serial::run<dsh::rgba32f, W, const dsh::rgba32f>(
          l, s, views, dsh::engine_options{.encoding = runs ? dsh::encoding::active_runs : dsh::encoding::raw}, &full_traffic);
      const auto part = dsh::serial::run<dsh::rgba32f, W, const dsh::rgba32f>(
          l, s, views, dsh::engine_options{.encoding = runs ? dsh::encoding::active_runs : dsh::encoding::raw, .partial_fill = true}, &part_traffic);
      RC_ASSERT(dsh::serial::assemble(s, full) == dsh::serial::assemble(s, part));
      for (std::size_t q = 0; q < full_traffic.size(); ++q) {
        RC_ASSERT(full_traffic[q].bytes_sent == part_traffic[q].bytes_sent);
        RC_ASSERT(full_traffic[q].pixels_received == part_traffic[q].pixels_received);
      }
    };
    check.template operator()<dsh::rgba32f>();
    check.template operator()<dsh::rgba16f>();
    check.template operator()<dsh::rgba8>();
  });
}

TEST_CASE("tight per-tile rects from real images give valid, exact schedules", "[property][bounds]") {
  rc::prop("active_bounds_per_tile -> layout.tight -> dsh / direct", [] {
    dsh::layout l = *gen_layout(16, 40);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::tiling t(l.width, l.height, tx, ty);
    auto partials = random_partials<dsh::rgba32f>(l);
    l.tight_columns = tx;
    l.tight_rows = ty;
    l.tight.clear();
    for (int q = 0; q < l.size(); ++q) {
      l.rects[std::size_t(q)] = dsh::active_bounds(partials[std::size_t(q)].const_view());
      l.tight.push_back(dsh::active_bounds_per_tile(partials[std::size_t(q)].const_view(), t));
      RC_ASSERT(l.rects[std::size_t(q)].empty() == l.tight.back().empty());
    }
    dsh::validate(l);
    for (int q = 0; q < l.size(); ++q) dsh::validate_partial(l, q, partials[std::size_t(q)].const_view());
    for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::direct, dsh::method::bswap}) {
      const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
      dsh::validate(l, s);
      engine_matches_exact<dsh::rgba32f, dsh::rgba32f>(l, s, partials);
    }
  });
}

namespace {

// The tasks and owners of tile d, in list order.
std::pair<std::vector<dsh::task>, std::vector<dsh::owner_region>> tile_part(const dsh::schedule& s, const dsh::tiling& t,
                                                                              int d) {
  std::pair<std::vector<dsh::task>, std::vector<dsh::owner_region>> out;
  for (const dsh::task& k : s.tasks)
    if (k.tile == d) out.first.push_back(k);
  for (const dsh::owner_region& o : s.owners)
    if (!o.region.empty() && t.tile_of(o.region.x0, o.region.y0) == d) out.second.push_back(o);
  return out;
}

// The tasks of one message (stage, src, dst), in list order.
std::vector<dsh::task> message_tasks(const dsh::schedule& s, int stage, int src, int dst) {
  std::vector<dsh::task> out;
  for (const dsh::task& k : s.tasks)
    if (k.stage == stage && k.src == src && k.dst == dst) out.push_back(k);
  return out;
}

// Per-rank plans against the whole screen's: every rank's plan of its own
// tiles (from its own tight rects and what share_tiles says the others send
// it) has exactly the whole plan's tasks and owners in those tiles; the
// union over ranks is the whole plan; every message has the same pieces in
// the same order in the sender's plan, the receiver's and the whole one.
void per_rank_plans_match(const dsh::layout& l, const dsh::strategy& m, int tx, int ty, int root) {
  const dsh::tiling t(l.width, l.height, tx, ty);
  dsh::schedule whole = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
  dsh::sort_tasks_by_tile(whole);
  dsh::schedule whole_delivered = dsh::deliver_to(l, whole, root);
  dsh::sort_tasks_by_tile(whole_delivered);
  dsh::schedule whole_root_tiles = dsh::deliver_to(l, whole, root, true, true);
  dsh::sort_tasks_by_tile(whole_root_tiles);
  const int n = l.size();
  std::vector<dsh::tile_sharing> share;
  for (int q = 0; q < n; ++q) share.push_back(dsh::share_tiles(m, l, t, q));
  std::vector<dsh::schedule> mine(static_cast<std::size_t>(n)), delivered(static_cast<std::size_t>(n)),
      root_tiles(static_cast<std::size_t>(n));
  std::vector<std::vector<char>> plans_own(static_cast<std::size_t>(n), std::vector<char>(std::size_t(t.count()), 0));
  for (int q = 0; q < n; ++q) {
    const dsh::tile_sharing& sh = share[std::size_t(q)];
    RC_ASSERT(sh.mine == dsh::tiles_taking_part(m, l, t, q));
    for (const int d : sh.mine) plans_own[std::size_t(q)][std::size_t(d)] = 1;
    // What rank q knows: its own tight rects, the others' in the tiles they send it.
    dsh::layout lq = l;
    if (l.has_tight())
      for (int r = 0; r < n; ++r) {
        if (r == q) continue;
        RC_ASSERT(share[std::size_t(r)].send[std::size_t(q)] == sh.receive[std::size_t(r)]);  // both ends agree
        const std::vector<int>& from_r = sh.receive[std::size_t(r)];
        std::vector<dsh::tile_rect> kept;
        for (const dsh::tile_rect& tr : l.tight[std::size_t(r)])
          if (std::binary_search(from_r.begin(), from_r.end(), tr.tile)) kept.push_back(tr);
        lq.tight[std::size_t(r)] = std::move(kept);
      }
    dsh::plan_options po{.tile_columns = tx, .tile_rows = ty, .k = {}};
    po.only_tiles = sh.mine;
    mine[std::size_t(q)] = dsh::make_plan(m, lq, po);
    dsh::sort_tasks_by_tile(mine[std::size_t(q)]);
    delivered[std::size_t(q)] = dsh::deliver_to(lq, mine[std::size_t(q)], root);
    dsh::sort_tasks_by_tile(delivered[std::size_t(q)]);
    root_tiles[std::size_t(q)] = dsh::deliver_to(lq, mine[std::size_t(q)], root, true, true);
    dsh::sort_tasks_by_tile(root_tiles[std::size_t(q)]);
  }
  // Gathering to a root that validates: it knows every tight rect and plans
  // every tile; the others plan their own. Otherwise the root plans its own
  // tiles like any rank, and only those are reshaped (root_tiles_only).
  delivered[std::size_t(root)] = whole_delivered;
  std::vector<std::vector<char>> plans_delivered = plans_own;
  plans_delivered[std::size_t(root)].assign(std::size_t(t.count()), 1);
  for (const int mode : {0, 1, 2}) {
    const dsh::schedule& w = mode == 0 ? whole : mode == 1 ? whole_delivered : whole_root_tiles;
    const auto& part = mode == 0 ? mine : mode == 1 ? delivered : root_tiles;
    const auto& plans = mode == 1 ? plans_delivered : plans_own;
    dsh::schedule united = w;
    united.tasks.clear();
    united.owners.clear();
    for (int d = 0; d < t.count(); ++d) {
      const auto want = tile_part(w, t, d);
      int planner = -1;
      for (int q = 0; q < n; ++q) {
        const auto got = tile_part(part[std::size_t(q)], t, d);
        if (!plans[std::size_t(q)][std::size_t(d)]) {
          RC_ASSERT(got.first.empty() && got.second.empty());  // nothing of tiles it takes no part in
          continue;
        }
        RC_ASSERT(got == want);  // task for task, owner for owner
        if (planner < 0) planner = q;
      }
      // Every rank a task or an owner names plans its tile.
      for (const dsh::task& k : want.first) RC_ASSERT(plans[std::size_t(k.src)][std::size_t(d)] && plans[std::size_t(k.dst)][std::size_t(d)]);
      for (const dsh::owner_region& o : want.second) RC_ASSERT(plans[std::size_t(o.owner)][std::size_t(d)]);
      if (planner < 0) {
        RC_ASSERT(want.first.empty() && want.second.empty());
        continue;
      }
      const auto got = tile_part(part[std::size_t(planner)], t, d);
      united.tasks.insert(united.tasks.end(), got.first.begin(), got.first.end());
      united.owners.insert(united.owners.end(), got.second.begin(), got.second.end());
    }
    RC_ASSERT(united.tasks == w.tasks);
    RC_ASSERT(std::is_permutation(united.owners.begin(), united.owners.end(), w.owners.begin(), w.owners.end()));
    for (const dsh::task& k : w.tasks) {
      const auto want = message_tasks(w, k.stage, k.src, k.dst);
      RC_ASSERT(message_tasks(part[std::size_t(k.src)], k.stage, k.src, k.dst) == want);
      RC_ASSERT(message_tasks(part[std::size_t(k.dst)], k.stage, k.src, k.dst) == want);
    }
  }
}

}  // namespace

TEST_CASE("per-rank plans of their own tiles: their union is the whole screen's plan", "[property][participation]") {
  rc::prop("dsh-rf, dsh-sf, direct; with and without tight rects; with deliver_to", [] {
    dsh::layout l = *gen_layout(40, 48);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    if (*rc::gen::arbitrary<bool>()) {
      const dsh::tiling t(l.width, l.height, tx, ty);
      const auto partials = random_partials<dsh::rgba32f>(l);
      l.tight_columns = tx;
      l.tight_rows = ty;
      for (int q = 0; q < l.size(); ++q) {
        l.rects[std::size_t(q)] = dsh::active_bounds(partials[std::size_t(q)].const_view());
        l.tight.push_back(dsh::active_bounds_per_tile(partials[std::size_t(q)].const_view(), t));
      }
    }
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>{dsh::method::dsh_rf, dsh::method::dsh_sf, dsh::method::direct});
    per_rank_plans_match(l, m, tx, ty, *rc::gen::inRange(0, l.size()));
  });
  rc::prop("block-grid layouts from random cameras", [] {
    const dsh::layout l = *dsh::testing::gen_block_layout(5, 80);
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>{dsh::method::dsh_rf, dsh::method::direct});
    per_rank_plans_match(l, m, tx, ty, *rc::gen::inRange(0, l.size()));
  });
}

TEST_CASE("visibility order never puts a block in front of one that occludes it", "[property][order]") {
  rc::prop("rays through random pixels meet blocks in visibility order", [] {
    const int bx = *rc::gen::inRange(1, 6), by = *rc::gen::inRange(1, 6), bz = *rc::gen::inRange(1, 6);
    const dsh::box b{{0, 0, 0}, {double(*rc::gen::inRange(5, 100)), double(*rc::gen::inRange(5, 100)), double(*rc::gen::inRange(5, 100))}};
    dsh::orbit o;
    o.azimuth_deg = *rc::gen::inRange(-360, 360) + *rc::gen::inRange(0, 100) / 100.0;
    o.elevation_deg = *rc::gen::inRange(-90, 91);
    o.zoom = 0.3 + *rc::gen::inRange(0, 40) / 10.0;
    o.kind = *rc::gen::arbitrary<bool>() ? dsh::projection::perspective : dsh::projection::orthographic;
    o.fov_deg = *rc::gen::inRange(5, 120);
    const dsh::block_grid g = dsh::uniform_grid(b, bx, by, bz);
    const dsh::camera cam = dsh::orbit_camera(b.lo, b.hi, 64, 48, o);
    const std::vector<int> order = dsh::visibility_order(g, cam);
    std::vector<int> position(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) position[std::size_t(order[k])] = int(k);
    const dsh::layout l = dsh::block_layout(g, cam);
    for (int i = 0; i < 40; ++i) {
      // Half the rays through pixel centres (whose blocks must lie in the block's rect).
      const int x = *rc::gen::inRange(0, 64), y = *rc::gen::inRange(0, 48);
      const bool centre = i % 2 == 0;
      const double px = centre ? x + 0.5 : x + *rc::gen::inRange(0, 100) / 100.0;
      const double py = centre ? y + 0.5 : y + *rc::gen::inRange(0, 100) / 100.0;
      const dsh::ray r = cam.ray_through(px, py);
      std::vector<std::pair<double, int>> hits;
      for (int blk = 0; blk < g.size(); ++blk) {
        double t0, t1;
        if (!hit(r, g.block_box(blk), t0, t1)) continue;
        hits.emplace_back(std::max(t0, 0.0), blk);
        if (centre) RC_ASSERT(l.rects[std::size_t(blk)].contains(x, y));
      }
      std::sort(hits.begin(), hits.end());
      for (std::size_t k = 1; k < hits.size(); ++k) {
        if (hits[k].first - hits[k - 1].first < 1e-7) continue;  // entered together (along a shared face/edge)
        RC_ASSERT(position[std::size_t(hits[k - 1].second)] < position[std::size_t(hits[k].second)]);
      }
    }
  });
}

// explain_pixel walks one pixel by the rules validate() checks for all of them:
// on valid schedules every pixel's owner holds all its contributions; after a
// random mutation, the pixel validate() names is one explain_pixel() rejects.
TEST_CASE("explain_pixel agrees with validate", "[property][explain]") {
  rc::prop("valid schedules: random pixels are composited right; mutated ones: the named pixel is explained as broken", [] {
    const dsh::layout l = *rc::gen::weightedOneOf<dsh::layout>({{1, gen_layout(64, 61)}, {1, dsh::testing::gen_block_layout(4, 60)}});
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    for (int k = 0; k < 8; ++k) {
      const int x = *rc::gen::inRange(0, l.width), y = *rc::gen::inRange(0, l.height);
      const dsh::pixel_explanation e = dsh::explain_pixel(l, s, x, y);
      RC_ASSERT(e.valid());
      int covering = 0;
      for (const dsh::rect& r : l.rects) covering += r.contains(dsh::rect{x, y, x + 1, y + 1}) ? 1 : 0;
      RC_ASSERT(int(e.contributors.size()) == covering);
      for (std::size_t i = 1; i < e.contributors.size(); ++i) RC_ASSERT(e.contributors[i - 1].position < e.contributors[i].position);
    }
    if (s.tasks.empty()) return;
    const std::size_t i = std::size_t(*rc::gen::inRange(0, int(s.tasks.size())));
    switch (*rc::gen::inRange(0, 3)) {
      case 0: s.tasks.erase(s.tasks.begin() + std::ptrdiff_t(i)); break;
      case 1: s.tasks[i].src_in_front = !s.tasks[i].src_in_front; break;
      default: std::swap(s.tasks[i].src, s.tasks[i].dst); break;
    }
    try {
      dsh::validate(l, s);
      RC_TAG("mutation harmless");
    } catch (const dsh::schedule_error& err) {
      RC_TAG("mutation caught");
      RC_ASSERT(err.has_pixel());
      const dsh::pixel_explanation e = dsh::explain_pixel(l, s, err.pixel_x(), err.pixel_y());
      RC_ASSERT(!e.valid());
    }
  });
}

// f() with what rapidcheck prints (on stdout and stderr) captured into text.
template <class F>
bool captured(std::string& text, F f) {
  std::ostringstream out;
  auto* old_out = std::cout.rdbuf(out.rdbuf());
  auto* old_err = std::cerr.rdbuf(out.rdbuf());
  const bool ok = f();
  std::cout.rdbuf(old_out);
  std::cerr.rdbuf(old_err);
  text = out.str();
  return ok;
}

// dsh's in-process engine as a user's compositor would be checked
// (dsh/testing/check_compositor.hpp), and the property's own power: a
// compositor with its order swapped at one step fails, with a report.
TEST_CASE("dsh::testing::check_compositor on dsh's engine, and on a broken one", "[property][testing]") {
  for (const dsh::strategy& m : dsh::strategies) {
    const bool ok = dsh::testing::check_compositor<dsh::rgba32f>(
        "dsh's in-process engine, " + std::string(m.name),
        [&m](const dsh::layout& l, const std::vector<dsh::image<dsh::rgba32f>>& partials) {
          const auto [tx, ty] = std::pair<int, int>{std::min(4, l.width), std::min(3, l.height)};
          const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
          return dsh::serial::composite(l, s, partials);
        },
        {.max_ranks = 12, .max_side = 32, .tolerance = {}, .hard_cases = true, .deep_stacks = m.name == std::string_view("dsh-rf"),
         .max_deep_ranks = 2000});
    CHECK(ok);
  }
  CHECK(dsh::testing::check_compositor<dsh::rgba8>(
      "dsh's in-process engine, dsh-rf, 8-bit throughout",
      [](const dsh::layout& l, const std::vector<dsh::image<dsh::rgba8>>& partials) {
        const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 1, .tile_rows = 1, .k = {}});
        return dsh::serial::composite<dsh::rgba8, dsh::rgba8>(l, s, partials);
      }));
  // Back to front instead of front to back: wrong wherever two layers meet.
  std::string report;
  const bool broken = captured(report, [] {
    return dsh::testing::check_compositor<dsh::rgba32f>(
      "a compositor that blends back to front",
      [](const dsh::layout& l, const std::vector<dsh::image<dsh::rgba32f>>& partials) {
        dsh::layout reversed = l;
        for (int& k : reversed.order) k = l.size() - 1 - k;
        return dsh::serial::composite_front_to_back(reversed, partials);
      },
      {.max_ranks = 6, .max_side = 8, .tolerance = {}, .hard_cases = false, .deep_stacks = false, .max_deep_ranks = 0});
  });
  INFO(report);
  CHECK_FALSE(broken);
  CHECK(report.find("differs from the front-to-back composite") != std::string::npos);
  CHECK(report.find("contributors front to back:") != std::string::npos);
  CHECK(report.find("layout: screen ") != std::string::npos);
}

// dsh/testing/check_planner.hpp: dsh's planners pass; one whose last task is
// on the wrong side is rejected, with the pixel's account in the report.
TEST_CASE("dsh::testing::check_planner on dsh's planners, and on a broken one", "[property][testing]") {
  for (const dsh::strategy& m : dsh::strategies)
    CHECK(dsh::testing::check_planner("dsh's planner " + std::string(m.name), [&m](const dsh::layout& l) {
      return dsh::make_plan(m, l, {.tile_columns = std::min(3, l.width), .tile_rows = std::min(2, l.height), .k = {}});
    }));
  std::string report;
  const bool broken = captured(report, [] {
    return dsh::testing::check_planner("dsh-rf with its last task flipped", [](const dsh::layout& l) {
      dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 1, .tile_rows = 1, .k = {}});
      if (!s.tasks.empty()) s.tasks.back().src_in_front = !s.tasks.back().src_in_front;
      return s;
    });
  });
  INFO(report);
  CHECK_FALSE(broken);
  CHECK(report.find("invalid schedule: ") != std::string::npos);
  CHECK(report.find("rule broken: ") != std::string::npos);
  CHECK(report.find("contribution 0: rank ") != std::string::npos);
}

// --- the z-buffer (dsh/zbuffer.hpp) and the unordered rule

namespace {

template <dsh::depth_pixel_format P>
bool same_bits(const P& a, const P& b) {
  return std::memcmp(&a, &b, sizeof(P)) == 0;
}

template <dsh::depth_pixel_format P>
void zbuffer_algebra() {
  const std::string name(dsh::depth_traits<P>::name);
  rc::prop("zmin is commutative, associative and idempotent, bit for bit: " + name, [] {
    const P a = *dsh::testing::gen_depth_pixel<P>(), b = *dsh::testing::gen_depth_pixel<P>(),
            c = *dsh::testing::gen_depth_pixel<P>();
    RC_ASSERT(same_bits(dsh::zmin(a, b), dsh::zmin(b, a)));
    RC_ASSERT(same_bits(dsh::zmin(dsh::zmin(a, b), c), dsh::zmin(a, dsh::zmin(b, c))));
    RC_ASSERT(same_bits(dsh::zmin(a, a), a));
    // The winner is one of the two, and no farther than the other.
    const P w = dsh::zmin(a, b);
    RC_ASSERT(same_bits(w, a) || same_bits(w, b));
    RC_ASSERT(!(w.z > a.z) && !(w.z > b.z));
  });
  rc::prop("the far pixel is the identity and the only inactive pixel: " + name, [] {
    const P a = *dsh::testing::gen_depth_pixel<P>();
    const P far = dsh::zbuffer_blend::identity<P>();
    RC_ASSERT(same_bits(dsh::zmin(far, a), a));
    RC_ASSERT(same_bits(dsh::zmin(a, far), a));
    RC_ASSERT(dsh::zbuffer_blend::is_active(a) == !same_bits(a, far));
    dsh::check_depth_pixel(a, 0, 0, 0);  // the generator draws valid input only
  });
}

// A random pairing of the ranks of l (the z-buffer needs no visibility
// order): each stage pairs the ranks still holding pixels at random, the
// one of each pair that receives chosen at random; the sender sends the
// bounding rect of what it holds. One tile; the last holder owns its rect.
dsh::schedule random_pairing(const dsh::layout& l) {
  dsh::schedule s = dsh_test::schedule_of(l, {}, {}, "random-pairing");
  s.ordered = false;
  std::vector<int> holders;
  std::vector<dsh::rect> holds(l.rects.begin(), l.rects.end());
  for (int q = 0; q < l.size(); ++q)
    if (!holds[std::size_t(q)].empty()) holders.push_back(q);
  for (int stage = 0; holders.size() > 1; ++stage) {
    for (std::size_t i = holders.size(); i > 1; --i)  // Fisher-Yates, drawn through rapidcheck (shrinks)
      std::swap(holders[i - 1], holders[std::size_t(*rc::gen::inRange(0, int(i)))]);
    std::vector<int> next;
    for (std::size_t i = 0; i + 1 < holders.size(); i += 2) {
      int src = holders[i], dst = holders[i + 1];
      if (*rc::gen::arbitrary<bool>()) std::swap(src, dst);
      s.tasks.push_back({0, stage, src, dst, holds[std::size_t(src)], *rc::gen::arbitrary<bool>()});
      holds[std::size_t(dst)] = dsh::unite(holds[std::size_t(dst)], holds[std::size_t(src)]);
      next.push_back(dst);
    }
    if (holders.size() % 2 == 1) next.push_back(holders.back());
    holders = next;
  }
  if (!holders.empty()) s.owners.push_back({holds[std::size_t(holders[0])], holders[0]});
  return s;
}

// Runs schedule s on whole-screen z-buffers, one per rank (an independent
// little executor: stages in order, every sender's pixels as they were at
// the stage's start), and returns the screen as the owners hold it (the far
// pixel where no owner is).
template <dsh::depth_pixel_format P>
std::vector<P> run_zbuffer(const dsh::layout& l, const dsh::schedule& s, const std::vector<std::vector<P>>& partials) {
  const std::size_t W = std::size_t(l.width), H = std::size_t(l.height);
  std::vector<std::vector<P>> buf(std::size_t(l.size()), std::vector<P>(W * H, dsh::far_pixel<P>()));
  for (int q = 0; q < l.size(); ++q) {
    const dsh::rect& r = l.rects[std::size_t(q)];
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x)
        buf[std::size_t(q)][std::size_t(y) * W + std::size_t(x)] =
            partials[std::size_t(q)][std::size_t(y - r.y0) * std::size_t(r.width()) + std::size_t(x - r.x0)];
  }
  for (int stage = 0; stage < s.stage_count(); ++stage) {
    const std::vector<std::vector<P>> start = buf;
    for (const dsh::task& t : s.tasks)
      if (t.stage == stage)
        for (int y = t.region.y0; y < t.region.y1; ++y)
          for (int x = t.region.x0; x < t.region.x1; ++x) {
            P& d = buf[std::size_t(t.dst)][std::size_t(y) * W + std::size_t(x)];
            d = dsh::zmin(start[std::size_t(t.src)][std::size_t(y) * W + std::size_t(x)], d);
          }
  }
  std::vector<P> out(W * H, dsh::far_pixel<P>());
  for (const dsh::owner_region& o : s.owners)
    for (int y = o.region.y0; y < o.region.y1; ++y)
      for (int x = o.region.x0; x < o.region.x1; ++x)
        out[std::size_t(y) * W + std::size_t(x)] = buf[std::size_t(o.owner)][std::size_t(y) * W + std::size_t(x)];
  return out;
}

}  // namespace

TEST_CASE("z-buffer: commutativity, associativity and the far pixel's identity", "[property][zbuffer]") {
  zbuffer_algebra<dsh::rgbz32f>();
  zbuffer_algebra<dsh::rgb8z32f>();
  zbuffer_algebra<dsh::rgb8z24>();
}

TEST_CASE("the unordered rule: planners' schedules, random pairings, and their mutations", "[property][zbuffer][validate]") {
  rc::prop("every planner's (ordered) schedule is valid under the unordered rule too", [] {
    const dsh::layout l = *rc::gen::weightedOneOf<dsh::layout>({{2, gen_layout(128, 97)}, {1, dsh::testing::gen_block_layout(4, 80)}});
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    for (const dsh::strategy& m : dsh::strategies) {
      dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
      s.ordered = false;
      try {
        dsh::validate(l, s);
      } catch (const dsh::schedule_error& e) {
        RC_FAIL(std::string(m.name) + ", unordered: " + e.what());
      }
    }
  });
  rc::prop("a random pairing is valid unordered, and composites the same z-buffer as a direct fold", [] {
    const dsh::layout l = *gen_layout(24, 23);
    const dsh::schedule s = random_pairing(l);
    dsh::validate(l, s);
    std::vector<std::vector<dsh::rgbz32f>> partials;
    for (const dsh::rect& r : l.rects)
      partials.push_back(*rc::gen::container<std::vector<dsh::rgbz32f>>(std::size_t(r.area()), dsh::testing::gen_depth_pixel<dsh::rgbz32f>()));
    const std::vector<dsh::rgbz32f> got = run_zbuffer(l, s, partials);
    // The direct fold, in rank order.
    for (int y = 0; y < l.height; ++y)
      for (int x = 0; x < l.width; ++x) {
        dsh::rgbz32f want = dsh::far_pixel<dsh::rgbz32f>();
        for (int q = 0; q < l.size(); ++q) {
          const dsh::rect& r = l.rects[std::size_t(q)];
          if (x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1)
            want = dsh::zmin(want, partials[std::size_t(q)][std::size_t(y - r.y0) * std::size_t(r.width()) + std::size_t(x - r.x0)]);
        }
        RC_ASSERT(same_bits(got[std::size_t(y) * std::size_t(l.width) + std::size_t(x)], want));
      }
    // The same as an ordered schedule is usually wrong: it pairs non-neighbours.
    dsh::schedule as_ordered = s;
    as_ordered.ordered = true;
    try {
      dsh::validate(l, as_ordered);
      RC_TAG("valid ordered too");
    } catch (const dsh::schedule_error&) {
      RC_TAG("needs the unordered rule");
    }
  });
  rc::prop("a pairing with a task repeated or dropped is rejected, and explain_pixel agrees at the named pixel", [] {
    const dsh::layout l = *gen_layout(24, 23);
    dsh::schedule s = random_pairing(l);
    RC_PRE(!s.tasks.empty());
    const std::size_t i = std::size_t(*rc::gen::inRange(0, int(s.tasks.size())));
    if (*rc::gen::arbitrary<bool>()) {
      dsh::task again = s.tasks[i];
      again.stage = s.stage_count();
      s.tasks.push_back(again);  // src's pixels reach dst a second time
    } else {
      s.tasks.erase(s.tasks.begin() + std::ptrdiff_t(i));  // src's pixels never reach the owner
    }
    try {
      dsh::validate(l, s);
      RC_FAIL("a repeated or dropped task was not caught");
    } catch (const dsh::schedule_error& err) {
      RC_ASSERT(err.has_pixel());
      const dsh::pixel_explanation e = dsh::explain_pixel(l, s, err.pixel_x(), err.pixel_y());
      RC_ASSERT(!e.valid());
      RC_ASSERT(!e.ordered);
    }
  });
}

namespace {

// The in-process engine (the one executor over a loopback) with the
// z-buffer: every pixel equals the direct fold of its contributors, bit for
// bit, whatever the schedule's pairing, encoding or arrival order.
template <dsh::depth_pixel_format P>
void zbuffer_engine_exact(const dsh::layout& l, const dsh::schedule& s, const std::vector<dsh::image<P>>& parts) {
  std::vector<dsh::image_view<const P>> views;
  for (const dsh::image<P>& p : parts) views.push_back(p.view());
  dsh::engine_options eo;
  eo.encoding = *rc::gen::element(dsh::encoding::raw, dsh::encoding::active_runs);
  eo.progress_seed = *rc::gen::inRange(0u, 1000u);
  eo.wire_in_stage_order = *rc::gen::arbitrary<bool>();
  const dsh::image<P> got = dsh::serial::composite<P, P, P, dsh::zbuffer_blend>(l, s, std::span<const dsh::image_view<const P>>(views), eo);
  for (int y = 0; y < l.height; ++y)
    for (int x = 0; x < l.width; ++x) {
      P want = dsh::far_pixel<P>();
      for (int q = 0; q < l.size(); ++q)
        if (l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1})) want = dsh::zmin(want, parts[std::size_t(q)].at(x, y));
      RC_ASSERT(same_bits(got.at(x, y), want));
    }
}

template <dsh::depth_pixel_format P>
std::vector<dsh::image<P>> gen_depth_partials(const dsh::layout& l) {
  std::vector<dsh::image<P>> parts;
  for (const dsh::rect& r : l.rects) {
    dsh::image<P> im(r);
    for (P& p : im.pixels()) p = *dsh::testing::gen_depth_pixel<P>();
    parts.push_back(std::move(im));
  }
  return parts;
}

}  // namespace

TEST_CASE("the in-process engine composites the z-buffer exactly with every schedule", "[property][zbuffer][execute]") {
  rc::prop("every method's schedule as an unordered one, rgbz32f and rgb8z32f, raw and runs, any arrival order", [] {
    const dsh::layout l = *rc::gen::weightedOneOf<dsh::layout>({{2, gen_layout(16, 29)}, {1, dsh::testing::gen_block_layout(3, 30)}});
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    s.ordered = false;
    if (*rc::gen::arbitrary<bool>())
      zbuffer_engine_exact(l, s, gen_depth_partials<dsh::rgbz32f>(l));
    else
      zbuffer_engine_exact(l, s, gen_depth_partials<dsh::rgb8z32f>(l));
  });
  rc::prop("random pairings (valid only unordered, most of them)", [] {
    const dsh::layout l = *gen_layout(16, 23);
    const dsh::schedule s = random_pairing(l);
    zbuffer_engine_exact(l, s, gen_depth_partials<dsh::rgbz32f>(l));
  });
  rc::prop("tight rects from active_bounds of depth partials (far pixels are inactive)", [] {
    dsh::layout l = *gen_layout(12, 23);
    std::vector<dsh::image<dsh::rgbz32f>> parts = gen_depth_partials<dsh::rgbz32f>(l);
    for (std::size_t q = 0; q < parts.size(); ++q) {
      const dsh::rect tight = dsh::active_bounds<dsh::zbuffer_blend>(parts[q].view());
      for (int y = parts[q].bounds().y0; y < parts[q].bounds().y1; ++y)
        for (int x = parts[q].bounds().x0; x < parts[q].bounds().x1; ++x)
          if (!tight.contains(dsh::rect{x, y, x + 1, y + 1})) RC_ASSERT(dsh::zbuffer_blend::is_identity(parts[q].at(x, y)));
      dsh::image<dsh::rgbz32f> cut(tight);
      if (!tight.empty()) dsh::copy_pixels(parts[q].view().subview(tight), cut.view());
      parts[q] = std::move(cut);
      l.rects[q] = tight;
    }
    const dsh::strategy m = *rc::gen::elementOf(std::vector<dsh::strategy>(std::begin(dsh::strategies), std::end(dsh::strategies)));
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = tx, .tile_rows = ty, .k = {}});
    s.ordered = false;
    zbuffer_engine_exact(l, s, parts);
  });
}

TEST_CASE("DSH for the z-buffer (any pairing): ceil(log2 m) stages per tile, valid unordered, exact", "[property][dsh][zbuffer]") {
  rc::prop("per-tile stages, the unordered rule, and the engine against a direct fold", [] {
    const dsh::layout l = *rc::gen::weightedOneOf<dsh::layout>({{1, gen_layout(128, 61)}, {1, dsh::testing::gen_block_layout(5, 80)}});
    const auto [tx, ty] = *dsh::testing::gen_tiles(l);
    const dsh::tiling t(l.width, l.height, tx, ty);
    const dsh::tile_participants p = dsh::participants(l, t);
    for (const dsh::strategy& m : {dsh::method::dsh_rf, dsh::method::dsh_sf}) {
      dsh::plan_options o{.tile_columns = tx, .tile_rows = ty, .k = {}};
      o.ordered = false;
      const dsh::schedule s = dsh::make_plan(m, l, o);
      RC_ASSERT(!s.ordered);
      try {
        dsh::validate(l, s);
      } catch (const dsh::schedule_error& e) {
        RC_FAIL(std::string(m.name) + " unordered: " + e.what());
      }
      const dsh::schedule_stats st = dsh::compute_stats(s);
      for (int d = 0; d < t.count(); ++d) RC_ASSERT(st.tile_stages[std::size_t(d)] == ceil_log2(p.count(d)));
      // The same tiles' plan alone (an MPI rank's part) is the full plan's part.
      if (t.count() > 1) {
        o.only_tiles = std::vector<int>{0, t.count() - 1};
        const dsh::schedule part = dsh::make_plan(m, l, o);
        std::vector<dsh::task> want;
        for (const dsh::task& task : s.tasks)
          if (task.tile == 0 || task.tile == t.count() - 1) want.push_back(task);
        RC_ASSERT(part.tasks == want);
      }
      if (l.size() <= 24 && std::int64_t(l.width) * l.height <= 4096) zbuffer_engine_exact(l, s, gen_depth_partials<dsh::rgbz32f>(l));
    }
  });
}
