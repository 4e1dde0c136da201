// The fitted cost model (dsh/cost_fit.hpp) and the tile search on top of it
// (dsh/tile_search.hpp), on synthetic frame times made from hidden per-tile,
// per-message and per-rect terms the prior model does not know about.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "dsh/cost_fit.hpp"
#include "dsh/scene/order.hpp"
#include "dsh/tile_search.hpp"

namespace {

// A 4x4x2 block grid (32 ranks) seen at an angle on a 256x256 screen, the
// camera turning `degrees` per frame as an interactive renderer's would.
// Between re-estimates the search sees the candidates' features of the last
// estimate: while the scene turns, the best tiling can change in between.
double degrees = 0;
dsh::layout frame_layout(int frame) {
  const dsh::block_grid g = dsh::uniform_grid({{0, 0, 0}, {4, 4, 2}}, 4, 4, 2);
  return dsh::block_layout(g, dsh::orbit_camera({0, 0, 0}, {4, 4, 2}, 256, 256, dsh::orbit{20.0 + degrees * frame, 25.0}));
}

double scene_pixels(const dsh::layout& l) {
  double sum = 0;
  for (const dsh::rect& r : l.rects) sum += double(r.area());
  return sum;
}

// The prior: a latency/bandwidth model of a fast network.
constexpr dsh::cost_model prior{.latency = 2e-6, .seconds_per_byte = 1e-10, .seconds_per_pixel = 2e-9,
                                .seconds_per_piece = 5e-8};

std::vector<dsh::tiling_features> candidates(const dsh::layout& l) {
  std::vector<dsh::tiling_features> out;
  for (int side : dsh::candidate_sides(dsh::method::dsh_rf, l, 32))
    out.push_back(dsh::features_of(dsh::method::dsh_rf, l, prior, 16, side));
  return out;
}

// The machine's real cost, which the prior model does not know.
struct hidden {
  double scale, per_tile, per_message, per_rect, per_frame;
  [[nodiscard]] double seconds(const dsh::tiling_features& f) const {
    return scale * f.model_seconds + per_tile * f.tiles + per_message * f.messages + per_rect * f.rects + per_frame;
  }
};

// Per-tile heavy (the model's blind spot: it picks too many tiles), message
// heavy, and one where the model is right up to a factor.
const std::vector<hidden> machines{{1.0, 4e-6, 0, 2e-7, 1e-4}, {1.3, 0, 8e-6, 0, 5e-5}, {2.0, 0, 0, 0, 0},
                                   {0.7, 1e-6, 2e-6, 1e-7, 2e-4}};

// Runs the search frame by frame as dsh/mpi/auto_tiles.hpp does (candidates
// re-planned every `interval` frames, those frames not measured), each
// frame's time the hidden cost of its tiling on its layout times noise().
// Returns, as dsh-bench reports auto-D, the median over frames 1.. of the
// hidden cost of the tiling chosen, divided by the best fixed tiling's
// median over the same frames; `choices` gets every frame's tiling.
template <class Noise>
double run(const hidden& h, int frames, Noise noise, std::vector<int>& choices, int interval = 8) {
  dsh::tile_search search;
  std::vector<double> got;
  std::vector<std::vector<double>> fixed;
  for (int f = 0; f < frames; ++f) {
    const bool estimate = f % interval == 0;
    const dsh::layout l = frame_layout(f);
    const auto c = candidates(l);
    if (estimate) search.set_candidates(c, scene_pixels(l));
    const int i = search.choose(scene_pixels(l));
    if (estimate) search.recheck();
    choices.push_back(i);
    search.observe(h.seconds(c[std::size_t(i)]) * noise(), !estimate);
    if (f == 0) continue;
    got.push_back(h.seconds(c[std::size_t(i)]));
    fixed.resize(c.size());
    for (std::size_t k = 0; k < c.size(); ++k) fixed[k].push_back(h.seconds(c[k]));
  }
  double best = INFINITY;
  for (const auto& v : fixed) best = std::min(best, dsh::detail::median_of(v));
  return dsh::detail::median_of(got) / best;
}

}  // namespace

TEST_CASE("fit_costs: no observation is the prior; candidates have the model's seconds exactly", "[cost_fit]") {
  CHECK(dsh::fit_costs({}) == dsh::cost_fit{});
  const dsh::layout l = frame_layout(0);
  const auto want = dsh::estimate_tilings(dsh::method::dsh_rf, l, prior, 16);
  const auto got = candidates(l);
  REQUIRE(got.size() == want.size());
  dsh::tile_search s;
  s.set_candidates(got);
  const auto e = s.estimates();
  for (std::size_t i = 0; i < want.size(); ++i) {
    CHECK(got[i].columns == want[i].columns);
    CHECK(got[i].model_seconds == want[i].seconds);
    CHECK(e[i].seconds == want[i].seconds);
  }
  // The first choice is the model's best.
  CHECK(s.candidates()[std::size_t(s.choose())].columns == dsh::best_tiles(want).columns);
  // Features grow with D as they should: tiles exactly, rects and messages not down.
  for (std::size_t i = 1; i < got.size(); ++i) {
    CHECK(got[i].tiles == 4 * got[i - 1].tiles);
    CHECK(got[i].rects >= got[i - 1].rects);
  }
}

TEST_CASE("fit_costs: exact times over every tiling predict every tiling within 5 %", "[cost_fit]") {
  const dsh::layout l = frame_layout(0);
  const auto c = candidates(l);
  for (const hidden& h : machines) {
    std::vector<dsh::cost_observation> obs;
    for (const auto& f : c) obs.push_back({f, h.seconds(f)});
    const dsh::cost_fit fit = dsh::fit_costs(obs);
    CHECK(fit.scale >= 0);
    CHECK(fit.per_tile >= 0);
    CHECK(fit.per_message >= 0);
    CHECK(fit.per_rect >= 0);
    for (const auto& f : c) CHECK(fit.predict(f) == Approx(h.seconds(f)).epsilon(0.05));
  }
}

TEST_CASE("fit_costs: the median of repeated observations, not one outlier", "[cost_fit]") {
  const dsh::layout l = frame_layout(0);
  const auto c = candidates(l);
  const hidden& h = machines[0];
  std::vector<dsh::cost_observation> obs;
  for (const auto& f : c)
    for (int rep = 0; rep < 3; ++rep) obs.push_back({f, h.seconds(f) * (rep == 1 ? 10.0 : 1.0)});
  const dsh::cost_fit fit = dsh::fit_costs(obs);
  for (const auto& f : c) CHECK(fit.predict(f) == Approx(h.seconds(f)).epsilon(0.05));
}

TEST_CASE("tile_search: within 10 % of the best fixed tiling, frame by frame", "[cost_fit]") {
  for (const double turn : {0.0, 1.0}) {
    degrees = turn;
    for (std::size_t m = 0; m < machines.size(); ++m) {
      std::vector<int> choices;
      const double lost = run(machines[m], 24, [] { return 1.0; }, choices);
      INFO("machine " << m << ", " << turn << " degrees per frame: " << lost << "x the best fixed tiling's median");
      // A still scene: within 10 %. Turning one degree a frame, the best
      // tiling of machine 0 flips between D = 4 and 16 inside an interval;
      // measured 1.12x there.
      CHECK(lost <= (turn == 0 ? 1.10 : 1.15));
      // Exploring is bounded: at most max_explored distinct tilings (5) ever.
      std::vector<int> distinct = choices;
      std::sort(distinct.begin(), distinct.end());
      CHECK(std::unique(distinct.begin(), distinct.end()) - distinct.begin() <= 5);
    }
  }
  degrees = 0;
}

TEST_CASE("tile_search: the model's blind spot (per-tile work) moves it off the model's pick", "[cost_fit]") {
  const hidden& h = machines[0];
  const dsh::layout l = frame_layout(0);
  const auto c = candidates(l);
  const int prior_pick = int(std::log2(dsh::best_tiles(dsh::estimate_tilings(dsh::method::dsh_rf, l, prior, 16)).columns));
  int hidden_best = 0;
  for (int i = 1; i < int(c.size()); ++i)
    if (h.seconds(c[std::size_t(i)]) < h.seconds(c[std::size_t(hidden_best)])) hidden_best = i;
  REQUIRE(hidden_best < prior_pick);  // the scenario tests what it claims
  std::vector<int> choices;
  (void)run(h, 24, [] { return 1.0; }, choices);
  CHECK(choices.back() < prior_pick);
}

TEST_CASE("tile_search: deterministic; identical inputs, identical choices and estimates", "[cost_fit]") {
  for (const hidden& h : machines) {
    std::mt19937 ga(7), gb(7);
    std::uniform_real_distribution<double> u(0.8, 1.25);
    std::vector<int> a, b;
    const double la = run(h, 30, [&] { return u(ga); }, a);
    const double lb = run(h, 30, [&] { return u(gb); }, b);
    CHECK(la == lb);
    CHECK(a == b);
  }
  dsh::tile_search x, y;
  for (dsh::tile_search* s : {&x, &y}) {
    s->set_candidates(candidates(frame_layout(0)));
    for (int f = 0; f < 6; ++f) {
      const int i = s->choose();
      s->observe(1e-3 * (1 + 0.1 * i) + 1e-5 * f);
    }
  }
  CHECK(x.fit() == y.fit());
  const auto ex = x.estimates(), ey = y.estimates();
  REQUIRE(ex.size() == ey.size());
  for (std::size_t i = 0; i < ex.size(); ++i) CHECK(ex[i].seconds == ey[i].seconds);
}

TEST_CASE("tile_search: noisy times (+-25 %, one frame in eight 3x) never settle on an absurd tiling", "[cost_fit]") {
  degrees = 1;  // absurd: the worst candidates here cost 2-20x the best
  for (std::size_t m = 0; m < machines.size(); ++m) {
    const hidden& h = machines[m];
    for (unsigned seed = 1; seed <= 8; ++seed) {
      std::mt19937 g(seed);
      std::uniform_real_distribution<double> u(0.8, 1.25);
      std::uniform_int_distribution<int> spike(0, 7);
      std::vector<int> choices;
      const double lost = run(h, 40, [&] { return u(g) * (spike(g) == 0 ? 3.0 : 1.0); }, choices);
      INFO("machine " << m << ", seed " << seed << ": " << lost << "x the best fixed tiling's median");
      CHECK(lost <= 1.6);
    }
  }
  degrees = 0;
}

TEST_CASE("tile_search: a given-model run that never observes keeps the model's pick", "[cost_fit]") {
  dsh::tile_search s;
  const dsh::layout l = frame_layout(0);
  s.set_candidates(candidates(l));
  const int first = s.choose(0, false);
  CHECK(s.candidates()[std::size_t(first)].columns ==
        dsh::best_tiles(dsh::estimate_tilings(dsh::method::dsh_rf, l, prior, 16)).columns);
  for (int f = 0; f < 10; ++f) {
    s.observe(1.0, false);
    CHECK(s.choose(0, false) == first);
  }
  CHECK(s.observations().empty());
  s.reset();
  CHECK(s.candidates().empty());
  CHECK(s.choose() == -1);
}
