// The dataflow graph of dsh/detail/execution.hpp (plan_flow), the one the
// executor runs over MPI and in process: with every rank progressing in
// random orders (serial::run's progress_seed), the buffers must be the same
// bits as rank-by-rank progress, and the result within the composite's
// error bound of the long-double front-to-back composite (the independent
// reference). A missing edge shows as a send built too early or too late,
// or pieces on a pixel applied out of order (the binary16 wire and
// overlapping random rects make either change bits).
#include <catch2/catch.hpp>

#include <iterator>
#include <map>
#include <random>
#include <tuple>

#include "dsh/deliver.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/plan.hpp"
#include "dsh/serial/execute.hpp"
#include "dsh/wire.hpp"
#include "support/exact.hpp"
#include "support/toys.hpp"

namespace {

struct world {
  dsh::layout l;
  std::vector<dsh::image<dsh::rgba32f>> partials;
};

world random_world(std::mt19937& rng, int n) {
  world w;
  w.l.width = 24 + int(rng() % 20);
  w.l.height = 16 + int(rng() % 20);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);
  for (int q = 0; q < n; ++q) {
    const int x0 = int(rng() % unsigned(w.l.width)), y0 = int(rng() % unsigned(w.l.height));
    const int x1 = x0 + 1 + int(rng() % unsigned(w.l.width - x0)), y1 = y0 + 1 + int(rng() % unsigned(w.l.height - y0));
    const dsh::rect r = q % 5 == 4 ? dsh::rect{} : dsh::rect{x0, y0, x1, y1};
    w.l.rects.push_back(r);
    dsh::image<dsh::rgba32f> img(r);
    for (auto& p : img.pixels()) {
      const float a = u(rng);
      p = {a * u(rng), a * u(rng), a * u(rng), a};
    }
    w.partials.push_back(std::move(img));
  }
  w.l.order.resize(std::size_t(n));
  for (int q = 0; q < n; ++q) w.l.order[std::size_t(q)] = q;
  std::shuffle(w.l.order.begin(), w.l.order.end(), rng);
  return w;
}

// Runs s with the one executor (serial::run over the loopback), its ranks
// progressing in the order drawn from `seed` (0: rank by rank), with tags
// repeating every `tag_period` stages.
template <class Wire>
std::vector<dsh::image<dsh::rgba32f>> run_flow(const world& w, const dsh::schedule& s, unsigned seed, int tag_period) {
  // Sender and receiver must agree on every message: same stage, peer and tasks.
  const int n = w.l.size();
  std::map<std::tuple<int, int, int>, std::vector<int>> sent, received;
  for (int q = 0; q < n; ++q) {
    const dsh::detail::rank_flow f = dsh::detail::plan_flow(s, w.l.order, q, tag_period);
    for (const auto& m : f.out) sent[{m.stage, q, m.peer}] = m.tasks;
    for (const auto& m : f.in) received[{m.stage, m.peer, q}] = m.tasks;
  }
  REQUIRE(sent == received);
  std::vector<dsh::image_view<const dsh::rgba32f>> views;
  for (const auto& p : w.partials) views.push_back(p.const_view());
  dsh::engine_options o;
  o.progress_seed = seed;
  o.tag_period = tag_period;
  return dsh::serial::run<dsh::rgba32f, Wire>(w.l, s, std::span<const dsh::image_view<const dsh::rgba32f>>(views), o);
}

// The independent reference: max over pixels of the norm error of the
// assembled result against the long-double front-to-back composite, over
// the bound for m inputs (<= 1: within it).
template <class Wire>
double error_over_bound(const world& w, const dsh::schedule& s, const std::vector<dsh::image<dsh::rgba32f>>& buffers) {
  const dsh::image<dsh::rgba32f> img = dsh::serial::assemble<dsh::rgba32f>(s, buffers);
  const std::vector<int> ranks = dsh::front_to_back(w.l);
  const int n = w.l.size();
  double worst = 0;
  for (int y = 0; y < w.l.height; ++y)
    for (int x = 0; x < w.l.width; ++x) {
      dsh_test::long_pixel acc{0, 0, 0, 0};
      int m = 0;
      for (const int q : ranks) {
        if (!w.l.rects[std::size_t(q)].contains(dsh::rect{x, y, x + 1, y + 1})) continue;
        acc = dsh_test::over_long(acc, dsh_test::exact_long(w.partials[std::size_t(q)].at(x, y)));
        ++m;
      }
      m = std::max(m, 1);
      const double bound = dsh::composite_error_bound<dsh::rgba32f, Wire>(m, 2 * n * (1 + int(s.stage_count())));
      worst = std::max(worst, double(dsh_test::composite_norm_error(img.at(x, y), acc)) / bound);
    }
  return worst;
}

}  // namespace

TEST_CASE("plan_flow: any order its edges allow gives the in-process engine's bits", "[execution]") {
  std::mt19937 rng(11);
  for (int round = 0; round < 12; ++round) {
    const int n = 2 + round % 7;
    const world w = random_world(rng, n);
    std::vector<dsh::strategy> methods(std::begin(dsh::strategies), std::end(dsh::strategies));
    methods.push_back(dsh_test::sequential);  // one stage per sender: many stages, piled-up pieces
    for (const dsh::strategy& m : methods) {
      const dsh::schedule s = dsh::make_plan(m, w.l, {.tile_columns = 1 + round % 3, .tile_rows = 1 + round % 2});
      for (const dsh::schedule& t : {s, dsh::deliver_to(w.l, s, n - 1)}) {
        std::vector<dsh::image_view<const dsh::rgba32f>> views;
        for (const auto& p : w.partials) views.push_back(p.const_view());
        const auto want = run_flow<dsh::rgba16f>(w, t, 0, dsh::exchange_tag_period);
        INFO("round " << round << " " << m.name);
        REQUIRE(error_over_bound<dsh::rgba16f>(w, t, want) <= 1.0);
        for (int trial = 0; trial < 3; ++trial) {
          INFO("trial " << trial);
          // A tag period of 2 makes stages share tags: the chains must order them.
          const auto got = run_flow<dsh::rgba16f>(w, t, unsigned(rng() | 1u), trial == 2 ? 2 : dsh::exchange_tag_period);
          for (int q = 0; q < n; ++q) REQUIRE(got[std::size_t(q)] == want[std::size_t(q)]);
        }
      }
    }
  }
}

TEST_CASE("plan_flow: a send reads its stage's start even where a piece of that stage lands", "[execution]") {
  // Both ranks send each other their overlap in stage 0, and rank 0 sends it
  // on to rank 2 in stage 1: each send must leave before the piece on its pixels.
  std::mt19937 rng(3);
  world w = random_world(rng, 3);
  w.l.rects = {{0, 0, 8, 4}, {4, 0, 12, 4}, {0, 0, 12, 4}};
  w.l.width = 12;
  w.l.height = 4;
  for (int q = 0; q < 3; ++q) {
    dsh::image<dsh::rgba32f> img(w.l.rects[std::size_t(q)]);
    for (auto& p : img.pixels()) p = {0.1f * float(q + 1), 0.2f, 0.3f, 0.5f};
    w.partials[std::size_t(q)] = std::move(img);
  }
  w.l.order = {1, 0, 2};
  dsh::schedule s;
  s.ranks = 3;
  s.width = 12;
  s.height = 4;
  const dsh::rect overlap{4, 0, 8, 4};
  s.tasks = {dsh::task{0, 0, 0, 1, overlap, false}, dsh::task{0, 0, 1, 0, overlap, true},
             dsh::task{0, 1, 0, 2, overlap, true}};
  s.owners = {{overlap, 2}};
  std::vector<dsh::image_view<const dsh::rgba32f>> views;
  for (const auto& p : w.partials) views.push_back(p.const_view());
  const auto want = run_flow<dsh::rgba32f>(w, s, 0, dsh::exchange_tag_period);
  // Rank 2's result is rank 1's overlap over rank 0's, as they were before
  // stage 0 (each send read its stage's start), over rank 2's own.
  for (int y = 0; y < 4; ++y)
    for (int x = 4; x < 8; ++x) {
      const dsh::rgba32f front = dsh::over(w.partials[1].at(x, y), w.partials[0].at(x, y));
      const dsh::rgba32f b = w.partials[2].at(x, y);
      REQUIRE(want[2].at(x, y) == dsh::over(front, b));
    }
  for (int trial = 0; trial < 20; ++trial) {
    const auto got = run_flow<dsh::rgba32f>(w, s, unsigned(rng() | 1u), dsh::exchange_tag_period);
    for (int q = 0; q < 3; ++q) REQUIRE(got[std::size_t(q)] == want[std::size_t(q)]);
  }
}

TEST_CASE("plan_flow: same-tag chains link messages of one peer whose stages share a tag", "[execution]") {
  dsh::schedule s;
  s.ranks = 2;
  s.width = 4;
  s.height = 1;
  for (int stage = 0; stage < 5; ++stage) s.tasks.push_back(dsh::task{0, stage, 0, 1, dsh::rect{stage % 4, 0, stage % 4 + 1, 1}, true});
  const std::vector<int> order{0, 1};
  const dsh::detail::rank_flow a = dsh::detail::plan_flow(s, order, 0, 2);
  CHECK(a.out_after == std::vector<int>{-1, -1, 0, 1, 2});
  const dsh::detail::rank_flow b = dsh::detail::plan_flow(s, order, 1, 2);
  CHECK(b.in_after == std::vector<int>{-1, -1, 0, 1, 2});
  CHECK(b.pieces.size() == 5);
  // Stage 4 writes pixel 0 again after stage 0: one edge between them.
  CHECK(b.piece_then_piece[0] == std::vector<int>{4});
  CHECK(dsh::detail::plan_flow(s, order, 0, 16000).out_after == std::vector<int>{-1, -1, -1, -1, -1});
}
