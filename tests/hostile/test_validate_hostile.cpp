// validate(layout, schedule) on hostile input: screens far larger than the
// pixels that move, a thousand full-screen ranks, and broken schedules from
// the seeded generator, held to the old per-pixel validator (pixel_oracle.hpp).
// These assert results only; their times are in the report of issue 10
// (the old code took minutes or gigabytes on the same cases; ctest's
// timeout and an address-space limit make it fail here).
#include <catch2/catch.hpp>

#include <sys/resource.h>

#include <string>
#include <vector>

#include "dsh/dsh.hpp"
#include "hostile.hpp"
#include "pixel_oracle.hpp"

namespace {

using dsh::rect;

// Lowers the address-space limit for one test (memory must stay bounded:
// the old validator allocated per screen column). Not under sanitizers,
// which reserve terabytes of address space.
class address_space_limit {
 public:
  explicit address_space_limit(rlim_t bytes) {
#if !defined(__SANITIZE_ADDRESS__)
    if (getrlimit(RLIMIT_AS, &saved_) == 0) {
      rlimit lower = saved_;
      lower.rlim_cur = std::min<rlim_t>(bytes, saved_.rlim_max);
      active_ = setrlimit(RLIMIT_AS, &lower) == 0;
    }
#else
    (void)bytes;
#endif
  }
  ~address_space_limit() {
    if (active_) setrlimit(RLIMIT_AS, &saved_);
  }
  address_space_limit(const address_space_limit&) = delete;
  address_space_limit& operator=(const address_space_limit&) = delete;

 private:
  rlimit saved_{};
  bool active_ = false;
};

constexpr rlim_t one_gib = rlim_t(1) << 30;

struct plan_case {
  dsh::strategy method;
  int tx, ty;
};

const std::vector<plan_case> every_method{{dsh::method::dsh_rf, 1, 1}, {dsh::method::dsh_rf, 8, 8},
                                          {dsh::method::dsh_sf, 8, 8}, {dsh::method::direct, 8, 8},
                                          {dsh::method::bswap, 1, 1},  {dsh::method::radixk, 1, 1},
                                          {dsh::method::tree, 1, 1}};

std::string name_of(const plan_case& c) {
  return std::string(c.method.name) + " " + std::to_string(c.tx) + "x" + std::to_string(c.ty);
}

std::string error_of(const dsh::layout& l, const dsh::schedule& s) {
  try {
    dsh::validate(l, s);
    return "";
  } catch (const dsh::schedule_error& e) {
    return e.what();
  }
}

// The first pixel (row-major) of the union of rects, clipped to `within`.
std::pair<int, int> first_pixel(const std::vector<rect>& rects, const rect& within) {
  int best_y = INT_MAX, best_x = INT_MAX;
  for (const rect& r0 : rects) {
    const rect r = dsh::intersect(r0, within);
    if (!r.empty() && r.y0 < best_y) best_y = r.y0;
  }
  for (const rect& r0 : rects) {
    const rect r = dsh::intersect(r0, within);
    if (!r.empty() && r.y0 <= best_y && best_y < r.y1) best_x = std::min(best_x, r.x0);
  }
  return {best_x, best_y};
}

std::string pixel(int x, int y) { return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ")"; }

}  // namespace

TEST_CASE("1000 full-screen ranks on a 1000x1000 screen validate exactly", "[hostile][validate][scale]") {
  dsh_hostile::rng r(dsh_hostile::base_seed());
  dsh::layout l;
  l.width = l.height = 1000;
  l.order.resize(1000);
  std::iota(l.order.begin(), l.order.end(), 0);
  std::shuffle(l.order.begin(), l.order.end(), r.engine());
  l.rects.assign(1000, rect{0, 0, 1000, 1000});
  for (const plan_case& c : every_method) {
    INFO(name_of(c));
    const dsh::schedule s = dsh::make_plan(c.method, l, {c.tx, c.ty, {}});
    REQUIRE_NOTHROW(dsh::validate(l, s));

    // The first owner loses its last column: its top pixel there is the first error.
    dsh::schedule lost = s;
    const rect o = lost.owners[0].region;
    lost.owners[0].region.x1 -= 1;
    CHECK_THAT(error_of(l, lost), Catch::StartsWith("owners: " + pixel(o.x1 - 1, o.y0) + " has 1000 contributions but no owner"));

    // Dropping the last task of the last stage: its first pixel is the first error.
    dsh::schedule dropped = s;
    std::size_t last = 0;
    for (std::size_t i = 0; i < s.tasks.size(); ++i)
      if (s.tasks[i].stage >= s.tasks[last].stage) last = i;
    const rect region = s.tasks[last].region;
    dropped.tasks.erase(dropped.tasks.begin() + std::ptrdiff_t(last));
    CHECK_THAT(error_of(l, dropped), Catch::Contains(pixel(region.x0, region.y0) + ": "));
  }
}

TEST_CASE("a 10^6 x 10^6 screen with tiny rects validates in bounded memory", "[hostile][validate][scale]") {
  const address_space_limit limit(one_gib);
  dsh_hostile::rng r(dsh_hostile::base_seed() + 1);
  dsh::layout l;
  l.width = l.height = 1000000;
  for (int q = 0; q < 64; ++q) {
    // Clusters of overlapping 3x3 rects, some on tile edges (multiples of 125000).
    const int cx = 125000 * r.in(0, 7) + r.in(-4, 4), cy = 125000 * r.in(0, 7) + r.in(-4, 4);
    const int x = std::clamp(cx, 0, l.width - 3), y = std::clamp(cy, 0, l.height - 3);
    l.rects.push_back({x, y, x + 3, y + 3});
    l.order.push_back(q);
  }
  std::shuffle(l.order.begin(), l.order.end(), r.engine());
  for (plan_case c : every_method) {
    if (c.tx > 1) c.tx = c.ty = 1024;  // 2^20 tiles, the most a tiling may have
    INFO(name_of(c));
    const dsh::schedule s = dsh::make_plan(c.method, l, {c.tx, c.ty, {}});
    REQUIRE_NOTHROW(dsh::validate(l, s));
    // Without its first owner region, the first contributed pixel inside it has no owner.
    dsh::schedule lost = s;
    std::size_t which = 0;
    while (which < s.owners.size() && first_pixel(l.rects, s.owners[which].region).first == INT_MAX) ++which;
    REQUIRE(which < s.owners.size());
    const auto [x, y] = first_pixel(l.rects, s.owners[which].region);
    lost.owners.erase(lost.owners.begin() + std::ptrdiff_t(which));
    CHECK_THAT(error_of(l, lost), Catch::StartsWith("owners: " + pixel(x, y) + " has "));
  }
}

TEST_CASE("a 5e8 x 1 screen validates in bounded memory (empty and full)", "[hostile][validate][scale]") {
  const address_space_limit limit(one_gib);
  dsh::layout empty{.width = 500000000, .height = 1, .order = {1, 0, 2}, .rects = {{}, {}, {}}};
  for (const plan_case& c : every_method) {
    INFO(name_of(c));
    REQUIRE_NOTHROW(dsh::validate(empty, dsh::make_plan(c.method, empty, {c.tx, 1, {}})));
  }
  dsh::schedule s;
  s.method = "tree";
  s.ranks = 3;
  s.width = empty.width;
  s.height = 1;
  s.owners = {{{0, 0, 500000000, 1}, 0}, {{100000000, 0, 100000001, 1}, 1}};
  CHECK(error_of(empty, s) == "rank 1: owners[1] = [100000000,0,100000001,1]: pixel (100000000,0) is also owned by rank 0");

  dsh::layout full = empty;
  full.rects = {{0, 0, 500000000, 1}, {1, 0, 499999999, 1}, {250000000, 0, 250000001, 1}};
  for (const plan_case& c : every_method) {
    INFO(name_of(c));
    const dsh::schedule p = dsh::make_plan(c.method, full, {c.tx, 1, {}});
    REQUIRE_NOTHROW(dsh::validate(full, p));
    dsh::schedule flipped = p;
    for (dsh::task& t : flipped.tasks) t.src_in_front = !t.src_in_front;
    CHECK(!error_of(full, flipped).empty());
  }
}

TEST_CASE("a 46341 x 46341 screen (more than 2^31 pixels) with full-screen ranks validates", "[hostile][validate][scale]") {
  const address_space_limit limit(one_gib);
  const dsh::layout l{.width = 46341, .height = 46341, .order = {2, 0, 1, 3},
                      .rects = {{0, 0, 46341, 46341}, {0, 0, 46341, 46341}, {1, 1, 46340, 46340}, {0, 0, 46341, 46341}}};
  for (const plan_case& c : every_method) {
    INFO(name_of(c));
    REQUIRE_NOTHROW(dsh::validate(l, dsh::make_plan(c.method, l, {c.tx, c.ty, {}})));
  }
}

// The generator's schedules, broken at random: the sweep and the per-pixel
// oracle agree on every one, to the last character of the message.
TEST_CASE("the sweep and the per-pixel oracle agree on hostile schedules", "[hostile][validate][oracle]") {
  const std::vector<dsh::strategy> methods(std::begin(dsh::strategies), std::end(dsh::strategies));
  int planned = 0, rejected = 0;
  const int count = dsh_hostile::cases(1500);
  for (int i = 0; i < count; ++i) {
    const std::uint64_t seed = dsh_hostile::base_seed() + 1000 + std::uint64_t(i);
    INFO("DSH_HOSTILE_SEED=" << seed << " (case " << i << ")");
    dsh_hostile::rng r(seed);
    dsh::layout l = dsh_hostile::hostile_layout(r, 16, 40);
    const dsh::strategy m = r.pick(methods);
    const bool tiled = m.tiled;
    const int tx = tiled ? r.in(1, std::min(l.width, 6)) : 1, ty = tiled ? r.in(1, std::min(l.height, 6)) : 1;
    if (tiled && r.chance(0.3)) dsh_hostile::add_tight(r, l, tx, ty);
    dsh::schedule s;
    try {
      s = dsh::make_plan(m, l, {tx, ty, {}});
    } catch (const dsh::error&) {
      continue;  // e.g. tight rects for a method that does not take them
    }
    ++planned;
    REQUIRE_NOTHROW(dsh::validate(l, s));
    for (int k = r.chance(0.15) ? 0 : r.in(1, 3); k > 0; --k) dsh_hostile::mutate(r, s);
    std::string expected, got;
    try {
      dsh_hostile::pixel_by_pixel_validate(l, s);
    } catch (const dsh::schedule_error& e) {
      expected = std::string("schedule_error: ") + e.what();
    } catch (const dsh::error& e) {
      expected = std::string("error: ") + e.what();
    }
    try {
      dsh::validate(l, s);
    } catch (const dsh::schedule_error& e) {
      got = std::string("schedule_error: ") + e.what();
    } catch (const dsh::error& e) {
      got = std::string("error: ") + e.what();
    }
    REQUIRE(got == expected);
    if (!got.empty()) ++rejected;
  }
  INFO("planned " << planned << ", rejected after mutation " << rejected);
  CHECK(planned > count / 2);
  CHECK(rejected > planned / 3);
}
