// dsh/cost_fit.hpp — corrections to the cost model (dsh/cost_model.hpp)
// fitted from measured frames, so that automatic tiles rank tilings by what
// they cost on this machine, not only by what the model says.
//
// The model misses per-tile work (bounds, planning, the rect exchange) and
// per-message costs beyond the ping-pong latency (contention, protocol
// switches), and both grow with D; so it tends to pick too many tiles. The
// fit keeps the model as one feature and adds those terms:
//
//   seconds ~ scale * model_seconds + per_tile * tiles + per_message * critical messages
//             + per_rect * tight rects + per_frame
//
// a ridge regression on relative errors, toward the model itself (scale 1,
// every correction 0), with every term non-negative (solved
// exactly by trying every set of clamped terms), over one point per tiling:
// the lower median of its recent observations. Pure and deterministic: identical
// observations give identical fits, bit for bit, which is what lets every
// MPI rank refit on its own (dsh/tile_search.hpp, dsh/mpi/auto_tiles.hpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "dsh/cost_model.hpp"
#include "dsh/layout.hpp"
#include "dsh/plan.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

// What the fit sees of one tiling on one layout.
struct tiling_features {
  int columns = 1, rows = 1;
  double model_seconds = 0;  // estimate_seconds under the prior model
  double tiles = 1;          // D = columns x rows of the schedule
  double messages = 0;       // message ends on the critical path (schedule_cost::critical_messages)
  double rects = 0;          // tight per-tile rects a frame exchanges (the tiles' participants)
};

// The features of strategy m planned with side x side tiles on l; the model
// seconds are exactly estimate_tilings()'s for that side.
[[nodiscard]] inline tiling_features features_of(const strategy& m, const layout& l, const cost_model& prior,
                                                 std::size_t wire_bytes_per_pixel, int side,
                                                 const std::vector<int>& k = {}) {
  const schedule s = make_plan(m, l, plan_options{side, side, k});
  const bool tiles = s.tile_columns * s.tile_rows > 1;
  const std::size_t rects =
      tiles ? participants(l, tiling(l.width, l.height, s.tile_columns, s.tile_rows)).ranks.size() : 0;
  const schedule_cost c = estimate_cost(s, l, prior, wire_bytes_per_pixel, rects);
  return {side, side, c.seconds, double(s.tile_columns) * double(s.tile_rows), c.critical_messages, double(rects)};
}

// The candidate sides of estimate_tilings(): 1, 2, 4, ... up to max_side and
// the screen for a tiled strategy; {1} otherwise.
[[nodiscard]] inline std::vector<int> candidate_sides(const strategy& m, const layout& l, int max_side = 32) {
  std::vector<int> sides;
  for (int side = 1; side <= max_side && side <= l.width && side <= l.height; side *= 2) {
    sides.push_back(side);
    if (!m.tiled) break;
  }
  return sides;
}

struct cost_fit {
  double scale = 1;  // on the prior model's estimate
  double per_tile = 0;
  double per_message = 0;  // per critical-path message end
  double per_rect = 0;
  double per_frame = 0;  // the same for every tiling: shifts estimates, not their ranking

  [[nodiscard]] double predict(const tiling_features& f) const noexcept {
    return scale * f.model_seconds + per_tile * f.tiles + per_message * f.messages + per_rect * f.rects + per_frame;
  }
  friend constexpr bool operator==(const cost_fit&, const cost_fit&) = default;
};

// One composited frame: the tiling's features on that frame's layout and the
// measured compositing seconds (max over ranks).
struct cost_observation {
  tiling_features features;
  double seconds = 0;
  long frame = 0;  // when it was measured (dsh::tile_search counts frames)
};

namespace detail {

// The lower median: of two timings the smaller (noise on a machine mostly
// slows a frame down, rarely speeds it up).
inline double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[(v.size() - 1) / 2];
}

// One point per tiling (in order of first appearance): the observation at
// the lower median seconds of its last `window` observations.
inline std::vector<cost_observation> median_points(std::span<const cost_observation> obs, std::size_t window) {
  std::vector<cost_observation> points;
  std::vector<std::pair<int, int>> seen;
  for (const cost_observation& o : obs) {
    const std::pair<int, int> key{o.features.columns, o.features.rows};
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
    seen.push_back(key);
    std::vector<const cost_observation*> mine;
    for (const cost_observation& p : obs)
      if (p.features.columns == key.first && p.features.rows == key.second && std::isfinite(p.seconds) && p.seconds > 0)
        mine.push_back(&p);
    if (mine.empty()) continue;
    if (mine.size() > window) mine.erase(mine.begin(), mine.end() - std::ptrdiff_t(window));
    std::stable_sort(mine.begin(), mine.end(), [](const auto* a, const auto* b) { return a->seconds < b->seconds; });
    points.push_back(*mine[(mine.size() - 1) / 2]);
  }
  return points;
}

inline constexpr int fit_terms = 5;  // scale, per tile, per message, per rect, per frame
using fit_vector = std::array<double, fit_terms>;

inline fit_vector feature_vector(const tiling_features& f) { return {f.model_seconds, f.tiles, f.messages, f.rects, 1.0}; }

// Solves the k x k system a x = b (row-major, partial pivoting); false if singular.
inline bool solve_small(std::vector<double> a, std::vector<double> b, std::size_t k, std::vector<double>& x) {
  for (std::size_t c = 0; c < k; ++c) {
    std::size_t p = c;
    for (std::size_t r = c + 1; r < k; ++r)
      if (std::abs(a[r * k + c]) > std::abs(a[p * k + c])) p = r;
    if (!(std::abs(a[p * k + c]) > 1e-300)) return false;
    if (p != c) {
      for (std::size_t j = 0; j < k; ++j) std::swap(a[c * k + j], a[p * k + j]);
      std::swap(b[c], b[p]);
    }
    for (std::size_t r = c + 1; r < k; ++r) {
      const double f = a[r * k + c] / a[c * k + c];
      for (std::size_t j = c; j < k; ++j) a[r * k + j] -= f * a[c * k + j];
      b[r] -= f * b[c];
    }
  }
  x.assign(k, 0.0);
  for (std::size_t c = k; c-- > 0;) {
    double v = b[c];
    for (std::size_t j = c + 1; j < k; ++j) v -= a[c * k + j] * x[j];
    x[c] = v / a[c * k + c];
  }
  return true;
}

}  // namespace detail

// The fit over every tiling observed (one median point each, of the last
// `window` observations). ridge weighs the pull toward the prior model: a
// term that changes a typical estimate by a fraction f costs ridge * f^2,
// against the squared relative residuals of the points; the per-frame term
// is pulled a hundred times more weakly. No usable observation: the prior.
[[nodiscard]] inline cost_fit fit_costs(std::span<const cost_observation> observations, double ridge = 0.01,
                                        std::size_t window = 5) {
  using detail::fit_terms;
  const std::vector<cost_observation> points = detail::median_points(observations, window);
  if (points.empty()) return {};
  // Unknowns u_j = theta_j * s_j, s_j = the mean of feature j / seconds: each
  // unknown is the fraction of a typical frame its term explains.
  detail::fit_vector s{};
  for (const cost_observation& p : points) {
    const detail::fit_vector x = detail::feature_vector(p.features);
    for (int j = 0; j < fit_terms; ++j) s[std::size_t(j)] += x[std::size_t(j)] / p.seconds / double(points.size());
  }
  const detail::fit_vector prior{1, 0, 0, 0, 0};
  const detail::fit_vector weight{ridge, ridge, ridge, ridge, ridge / 100};
  // Normal equations (A^T A + W) u = A^T 1 + W u0, rows a_j = x_j / (seconds s_j).
  std::vector<double> ata(fit_terms * fit_terms, 0.0), atb(fit_terms, 0.0);
  for (const cost_observation& p : points) {
    const detail::fit_vector x = detail::feature_vector(p.features);
    detail::fit_vector a{};
    for (int j = 0; j < fit_terms; ++j)
      a[std::size_t(j)] = s[std::size_t(j)] > 0 ? x[std::size_t(j)] / (p.seconds * s[std::size_t(j)]) : 0.0;
    for (int i = 0; i < fit_terms; ++i) {
      atb[std::size_t(i)] += a[std::size_t(i)];
      for (int j = 0; j < fit_terms; ++j) ata[std::size_t(i * fit_terms + j)] += a[std::size_t(i)] * a[std::size_t(j)];
    }
  }
  detail::fit_vector u0{};
  for (int j = 0; j < fit_terms; ++j) u0[std::size_t(j)] = prior[std::size_t(j)] * s[std::size_t(j)];
  auto objective = [&](const detail::fit_vector& u) {
    double v = 0;
    for (const cost_observation& p : points) {
      const detail::fit_vector x = detail::feature_vector(p.features);
      double pred = 0;
      for (int j = 0; j < fit_terms; ++j)
        if (s[std::size_t(j)] > 0) pred += x[std::size_t(j)] / (p.seconds * s[std::size_t(j)]) * u[std::size_t(j)];
      v += (1 - pred) * (1 - pred);
    }
    for (int j = 0; j < fit_terms; ++j) {
      const double d = u[std::size_t(j)] - u0[std::size_t(j)];
      v += weight[std::size_t(j)] * d * d;
    }
    return v;
  };
  // Every term is >= 0 (a negative per-frame term would let the scale
  // explode to fit two noisy points): the optimum of this strictly convex
  // problem is the unconstrained optimum over its free terms with the rest at
  // zero, so try every set of terms held at zero and keep the best feasible.
  detail::fit_vector best_u = u0;
  double best = objective(u0);
  for (unsigned clamped = 0; clamped < 32u; ++clamped) {
    std::vector<int> free;
    for (int j = 0; j < fit_terms; ++j)
      if (s[std::size_t(j)] > 0 && !((clamped >> j) & 1u)) free.push_back(j);
    if (free.empty()) continue;
    const std::size_t k = free.size();
    std::vector<double> a(k * k), b(k), x;
    for (std::size_t r = 0; r < k; ++r) {
      const std::size_t i = std::size_t(free[r]);
      b[r] = atb[i] + weight[i] * u0[i];
      for (std::size_t c = 0; c < k; ++c) a[r * k + c] = ata[i * fit_terms + std::size_t(free[c])];
      a[r * k + r] += weight[i];
    }
    if (!detail::solve_small(a, b, k, x)) continue;
    detail::fit_vector u{};  // held terms are zero; a feature never seen keeps the prior
    for (int j = 0; j < fit_terms; ++j)
      if (!(s[std::size_t(j)] > 0)) u[std::size_t(j)] = u0[std::size_t(j)];
    bool feasible = true;
    for (std::size_t r = 0; r < k; ++r) {
      u[std::size_t(free[r])] = x[r];
      if (x[r] < 0) feasible = false;
      if (!std::isfinite(x[r])) feasible = false;
    }
    if (!feasible) continue;
    if (const double v = objective(u); v < best) {
      best = v;
      best_u = u;
    }
  }
  detail::fit_vector theta{};
  for (int j = 0; j < fit_terms; ++j)
    theta[std::size_t(j)] = s[std::size_t(j)] > 0 ? best_u[std::size_t(j)] / s[std::size_t(j)] : prior[std::size_t(j)];
  return {theta[0], theta[1], theta[2], theta[3], theta[4]};
}

}  // namespace dsh
