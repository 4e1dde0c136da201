// dsh/cost_model.hpp — a latency/bandwidth/compute model of a schedule's
// compositing time, and the tile count it recommends.
//
// Model (per stage, the slowest rank decides; stages add up):
//   T = sum over stages s of  max over ranks r of
//         latency * (messages_sent + messages_received)
//       + seconds_per_byte * max(bytes_sent, bytes_received)     (full duplex)
//       + seconds_per_pixel * pixels_received                     (compositing)
//       + seconds_per_piece * (pieces_sent + pieces_received)     (per-region work)
//   plus, once per frame, what every rank pays before the exchange: planning
//   every task (seconds_per_piece each) and receiving everybody's per-tile
//   rects (20 bytes each, seconds_per_byte).
// with bytes counted raw in the wire format (headers included), i.e. before
// active-pixel encoding, which can only shrink them. latency and
// seconds_per_byte come from a ping-pong on the communicator,
// seconds_per_pixel from timing the over kernel and seconds_per_piece from
// timing messages of many one-pixel pieces (dsh/mpi/compositor.hpp measures
// them once per communicator). It ignores contention and the
// overlap of sends with compositing, so it is an estimate, not a bound.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/wire.hpp"

namespace dsh {

struct cost_model {
  double latency = 0;            // seconds per message end
  double seconds_per_byte = 0;   // 1 / bandwidth
  double seconds_per_pixel = 0;  // compositing one received pixel
  double seconds_per_piece = 0;  // packing, parsing and applying one region, beyond its pixels
};

// The estimate and, beside it, the messages on its critical path (per stage
// the most message ends of any rank, summed over stages): what a fitted
// per-message term multiplies (dsh/cost_fit.hpp).
struct schedule_cost {
  double seconds = 0;
  double critical_messages = 0;
};

[[nodiscard]] inline schedule_cost estimate_cost(const schedule& s, const layout& l, const cost_model& m,
                                                 std::size_t wire_bytes_per_pixel, std::size_t tile_rects = 0) {
  const detail::execution_plan plan = detail::plan_execution(s, l.order);
  const std::size_t n = std::size_t(s.ranks);
  std::vector<double> msgs(n), sent(n), received(n), pixels(n), pieces(n);
  double total = m.seconds_per_piece * double(s.tasks.size()) + m.seconds_per_byte * 20.0 * double(tile_rects);
  double critical = 0;
  for (const detail::stage_plan& st : plan.stages) {
    std::fill(msgs.begin(), msgs.end(), 0.0);
    std::fill(sent.begin(), sent.end(), 0.0);
    std::fill(received.begin(), received.end(), 0.0);
    std::fill(pixels.begin(), pixels.end(), 0.0);
    std::fill(pieces.begin(), pieces.end(), 0.0);
    for (const detail::message_plan& mp : st.messages) {
      double px = 0;
      for (int t : mp.tasks) px += double(s.tasks[std::size_t(t)].region.area());
      const double bytes = double(raw_message_bytes(std::int64_t(mp.tasks.size()), std::int64_t(px),
                                                    std::int64_t(wire_bytes_per_pixel)));
      msgs[std::size_t(mp.src)] += 1;
      msgs[std::size_t(mp.dst)] += 1;
      sent[std::size_t(mp.src)] += bytes;
      received[std::size_t(mp.dst)] += bytes;
      pixels[std::size_t(mp.dst)] += px;
      pieces[std::size_t(mp.src)] += double(mp.tasks.size());
      pieces[std::size_t(mp.dst)] += double(mp.tasks.size());
    }
    double slowest = 0, most = 0;
    for (std::size_t r = 0; r < n; ++r) {
      slowest = std::max(slowest, m.latency * msgs[r] + m.seconds_per_byte * std::max(sent[r], received[r]) +
                                      m.seconds_per_pixel * pixels[r] + m.seconds_per_piece * pieces[r]);
      most = std::max(most, msgs[r]);
    }
    total += slowest;
    critical += most;
  }
  return {total, critical};
}

[[nodiscard]] inline double estimate_seconds(const schedule& s, const layout& l, const cost_model& m,
                                             std::size_t wire_bytes_per_pixel, std::size_t tile_rects = 0) {
  return estimate_cost(s, l, m, wire_bytes_per_pixel, tile_rects).seconds;
}

struct tiles_estimate {
  int columns = 1, rows = 1;
  double seconds = 0;
};

// The square tilings 1x1, 2x2, 4x4, ... up to max_side (and the screen) for
// strategy m, each with its estimated time (pick with best_tiles()); one
// candidate for a strategy that does not tile. The per-tile rects counted are
// the schedule's participants (what a tight-rect exchange would move).
[[nodiscard]] inline std::vector<tiles_estimate> estimate_tilings(const strategy& m, const layout& l,
                                                                  const cost_model& model,
                                                                  std::size_t wire_bytes_per_pixel, int max_side = 32,
                                                                  const std::vector<int>& k = {}) {
  std::vector<tiles_estimate> out;
  for (int side = 1; side <= max_side && side <= l.width && side <= l.height; side *= 2) {
    const schedule s = make_plan(m, l, plan_options{side, side, k});
    const bool tiles = s.tile_columns * s.tile_rows > 1;
    const std::size_t rects =
        tiles ? participants(l, tiling(l.width, l.height, s.tile_columns, s.tile_rows)).ranks.size() : 0;
    out.push_back({side, side, estimate_seconds(s, l, model, wire_bytes_per_pixel, rects)});
    if (!m.tiled) break;
  }
  return out;
}

// The candidate with the smallest estimate (ties: fewer tiles).
[[nodiscard]] inline tiles_estimate best_tiles(const std::vector<tiles_estimate>& candidates) {
  tiles_estimate best{1, 1, std::numeric_limits<double>::infinity()};
  for (const tiles_estimate& c : candidates)
    if (c.seconds < best.seconds) best = c;
  return best;
}

}  // namespace dsh
