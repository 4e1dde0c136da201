// The dataflow graph of dsh/detail/execution.hpp (plan_flow), the one the MPI
// exchange runs: executed in process with every rank's sends and pieces
// interleaved in random orders that respect only the graph's edges and
// message arrival, it must give the in-process engine's buffers bit for bit.
// A missing edge shows as a send built too early or too late, or pieces on a
// pixel applied out of order (the binary16 wire and overlapping random
// rects make either change bits).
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

// Runs s the dataflow way, choosing at random among whatever is ready on any rank.
template <class Wire>
std::vector<dsh::image<dsh::rgba32f>> run_flow(const world& w, const dsh::schedule& s, std::mt19937& rng, int tag_period) {
  const int n = w.l.size();
  const std::vector<dsh::rect> hull = dsh::buffer_hulls(w.l, s);
  std::vector<dsh::image<dsh::rgba32f>> buf(static_cast<std::size_t>(n));
  std::vector<dsh::detail::rank_flow> flow;
  for (int q = 0; q < n; ++q) {
    dsh::fill_working_buffer<dsh::rgba32f, dsh::rgba32f>(buf[std::size_t(q)], w.l, hull[std::size_t(q)], q,
                                                                w.partials[std::size_t(q)].const_view());
    flow.push_back(dsh::detail::plan_flow(s, w.l.order, q, tag_period));
  }
  // Sender and receiver must agree on every message: same stage, peer and tasks.
  std::map<std::tuple<int, int, int>, std::vector<int>> sent, received;
  for (int q = 0; q < n; ++q) {
    for (const auto& m : flow[std::size_t(q)].out) sent[{m.stage, q, m.peer}] = m.tasks;
    for (const auto& m : flow[std::size_t(q)].in) received[{m.stage, m.peer, q}] = m.tasks;
  }
  REQUIRE(sent == received);
  struct state {
    std::vector<int> send_waits, piece_waits;
    std::vector<char> sent, applied;
  };
  std::vector<state> st(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) {
    const auto& f = flow[std::size_t(q)];
    st[std::size_t(q)] = {f.send_waits, f.piece_waits, std::vector<char>(f.out.size(), 0), std::vector<char>(f.pieces.size(), 0)};
    for (int& waits : st[std::size_t(q)].piece_waits) ++waits;  // and for its message
  }
  std::map<std::tuple<int, int, int>, std::pair<dsh::byte_buffer, std::vector<dsh::piece_view>>> wire;
  std::vector<Wire> scratch;
  const dsh::detail::flush_guard no_subnormals;
  for (;;) {
    std::vector<std::pair<int, int>> ready;  // (rank, send m) or (rank, -1 - piece p)
    for (int q = 0; q < n; ++q) {
      const auto& f = flow[std::size_t(q)];
      state& x = st[std::size_t(q)];
      for (std::size_t m = 0; m < f.out.size(); ++m)
        if (!x.sent[m] && x.send_waits[m] == 0) ready.emplace_back(q, int(m));
      for (std::size_t p = 0; p < f.pieces.size(); ++p)
        if (!x.applied[p] && x.piece_waits[p] == 0) ready.emplace_back(q, -1 - int(p));
    }
    if (ready.empty()) break;
    const auto [q, what] = ready[rng() % ready.size()];
    const auto& f = flow[std::size_t(q)];
    state& x = st[std::size_t(q)];
    if (what >= 0) {
      const auto& m = f.out[std::size_t(what)];
      const std::vector<dsh::rect> regions = dsh::detail::message_regions(s, m.tasks);
      auto& [bytes, pieces] = wire[{m.stage, q, m.peer}];
      dsh::build_message<Wire, dsh::rgba32f>(bytes, buf[std::size_t(q)].const_view(), regions, dsh::encoding::active_runs,
                                             scratch);
      pieces = dsh::parse_message<Wire>(bytes, regions, q);
      x.sent[std::size_t(what)] = 1;
      for (int p : f.send_then_piece[std::size_t(what)]) --x.piece_waits[std::size_t(p)];
      // Arrival at the receiver.
      const auto& g = flow[std::size_t(m.peer)];
      for (std::size_t p = 0; p < g.pieces.size(); ++p) {
        const auto& in = g.in[std::size_t(g.pieces[p].message)];
        if (in.stage == m.stage && in.peer == q) --st[std::size_t(m.peer)].piece_waits[p];
      }
    } else {
      const std::size_t p = std::size_t(-1 - what);
      const auto& fp = f.pieces[p];
      const auto& in = f.in[std::size_t(fp.message)];
      const dsh::task& tk = s.tasks[std::size_t(fp.task)];
      dsh::composite_piece<dsh::rgba32f, Wire>(buf[std::size_t(q)].view(),
                                               wire.at({in.stage, in.peer, q}).second[std::size_t(fp.piece)], tk.src_in_front);
      x.applied[p] = 1;
      for (int m : f.piece_then_send[p]) --x.send_waits[std::size_t(m)];
      for (int r : f.piece_then_piece[p]) --x.piece_waits[std::size_t(r)];
    }
  }
  for (int q = 0; q < n; ++q) {
    for (char c : st[std::size_t(q)].sent) REQUIRE(c);
    for (char c : st[std::size_t(q)].applied) REQUIRE(c);
  }
  return buf;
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
        const auto want = dsh::serial::run<dsh::rgba32f, dsh::rgba16f>(
            w.l, t, std::span<const dsh::image_view<const dsh::rgba32f>>(views));
        for (int trial = 0; trial < 3; ++trial) {
          INFO("round " << round << " " << m.name << " trial " << trial);
          // A tag period of 2 makes stages share tags: the chains must order them.
          const auto got = run_flow<dsh::rgba16f>(w, t, rng, trial == 2 ? 2 : 16000);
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
  const auto want = dsh::serial::run<dsh::rgba32f, dsh::rgba32f>(w.l, s, std::span<const dsh::image_view<const dsh::rgba32f>>(views));
  for (int trial = 0; trial < 20; ++trial) {
    const auto got = run_flow<dsh::rgba32f>(w, s, rng, 16000);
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
