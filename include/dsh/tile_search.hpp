// dsh/tile_search.hpp — which tiling to composite the next frame with, from
// the cost model's estimates and the frames measured so far: the policy
// behind automatic tiles (dsh/mpi/auto_tiles.hpp), pure and deterministic.
//
//  * First frame: the model's best tiling D0 (no measurement yet).
//  * Exploration: D0 / 4 (side / 2), then D0, one frame each: the model
//    omits per-tile and per-message work and errs toward too many tiles.
//  * Then the best score: for a tiling measured, its fitted estimate on the
//    latest layout plus the lower median of its own recent residuals (so it tracks
//    what was measured); for one not measured, the fitted estimate alone
//    (dsh/cost_fit.hpp). If the best has never been measured it is tried
//    next (at most max_explored tilings in all; one far from every measured
//    tiling is approached a neighbour at a time), else the search settles; it
//    moves off the settled tiling only for a score switch_margin lower.
//  * Re-check (recheck(), at every re-estimate): one tiling is measured once
//    more on the next frame: a neighbour of the settled tiling (side x 2 or
//    / 2) measured at most once, else the closest rival (by the lower of its
//    score and its fitted estimate) when it comes within probe_within of the
//    settled tiling's score and has not been measured for probe_age frames:
//    a few noisy frames cannot rule a tiling out for good, and a scene that
//    changes moves the choice. Residuals older than residual_age frames no
//    longer count.
//  * Between re-estimates the candidates' features are those of the last
//    estimate; a frame's scene size (choose(scene_pixels), e.g. the sum of
//    the ranks' rect areas) scales the model seconds of its measurement, so
//    that a scene that grows is not mistaken for a worse tiling.
// Every input is a value that is the same on every MPI rank (features of
// schedules planned from the shared layout, reduced frame times), so every
// rank makes the same choice, frame after frame.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "dsh/cost_fit.hpp"
#include "dsh/cost_model.hpp"

namespace dsh {

struct tile_search_options {
  int max_explored = 5;          // distinct tilings measured before settling
  double switch_margin = 0.03;   // leave the settled tiling only for a score this much lower
  double probe_within = 0.15;    // re-measure a rival scored within this of the settled one
  long probe_age = 8;            // ... last measured at least this many frames ago (or only once)
  long residual_age = 24;        // a tiling's own residuals count for this many frames
  std::size_t window = 5;        // recent measurements per tiling (medians)
  std::size_t memory = 64;       // measurements kept in all (the oldest go first)
  double ridge = 0.01;           // fit_costs()'s pull toward the prior model
};

class tile_search {
 public:
  explicit tile_search(tile_search_options o = {}) : options_(o) {}

  // Candidate features on the latest layout, in increasing side; a tiling
  // given replaces its old features, the others keep theirs.
  void set_candidates(const std::vector<tiling_features>& fresh, double scene_pixels = 0) {
    scene_ = scene_pixels;
    for (const tiling_features& f : fresh) {
      auto it = std::find_if(candidates_.begin(), candidates_.end(), [&](const tiling_features& c) { return same(c, f); });
      if (it != candidates_.end()) *it = f;
      else candidates_.push_back(f);
    }
    std::stable_sort(candidates_.begin(), candidates_.end(),
                     [](const tiling_features& a, const tiling_features& b) { return a.columns * a.rows < b.columns * b.rows; });
  }
  [[nodiscard]] const std::vector<tiling_features>& candidates() const noexcept { return candidates_; }
  [[nodiscard]] const std::vector<cost_observation>& observations() const noexcept { return observations_; }
  [[nodiscard]] const cost_fit& fit() const noexcept { return fit_; }
  // The settled tiling (an index into candidates(); -1 before the first choice).
  [[nodiscard]] int settled() const noexcept { return current_; }

  // The tiling (index into candidates()) for this frame; observe() records
  // its time. Requires candidates.
  // learning = false: the model's best, always (nothing will be measured).
  [[nodiscard]] int choose(double scene_pixels = 0, bool learning = true) {
    pending_scale_ = scene_ > 0 && scene_pixels > 0 ? scene_pixels / scene_ : 1.0;
    if (candidates_.empty()) return pending_ = -1;
    if (!learning) return pending_ = current_ = prior_best();
    if (current_ < 0 || current_ >= int(candidates_.size())) {
      current_ = prior_best();
      queue_.clear();
      // The model leaves out per-tile and per-message work, so it errs
      // toward too many tiles: D0 / 4 first, then D0; D0 x 4 only if the
      // fit then says so (a short run spends few frames exploring).
      for (int i : {current_ - 1, current_})
        if (i >= 0 && i < int(candidates_.size())) queue_.push_back(i);
      return pending_ = current_;
    }
    if (probe_ >= 0 && probe_ < int(candidates_.size())) {
      const int p = probe_;
      probe_ = -1;
      return pending_ = p;
    }
    probe_ = -1;
    while (!queue_.empty() && measured(queue_.front()) > 0) queue_.erase(queue_.begin());
    if (!queue_.empty()) return pending_ = queue_.front();
    const std::vector<double> score = scores();
    int best = argmin(score, false);
    if (measured(best) == 0 && !(measured(best - 1) > 0 || measured(best + 1) > 0)) {
      // A fitted best far from every measurement is an extrapolation: step
      // toward it instead, to the unmeasured neighbour of a measured tiling
      // with the lowest score (if that beats every measured one).
      int step = -1;
      for (int i = 0; i < int(candidates_.size()); ++i)
        if (measured(i) == 0 && (measured(i - 1) > 0 || measured(i + 1) > 0) &&
            (step < 0 || score[std::size_t(i)] < score[std::size_t(step)]))
          step = i;
      const int known = argmin(score, true);
      best = step >= 0 && score[std::size_t(step)] < score[std::size_t(known)] ? step : known;
    }
    if (measured(best) == 0) {
      if (explored() < options_.max_explored) return pending_ = best;
      best = argmin(score, true);
    }
    if (best != current_ && measured(current_) > 0 && !(score[std::size_t(best)] < score[std::size_t(current_)] * (1 - options_.switch_margin)))
      best = current_;
    current_ = best;
    return pending_ = current_;
  }

  // Schedules a re-measurement of a close rival for the next frame.
  void recheck() {
    if (current_ < 0 || candidates_.size() < 2 || observations_.empty()) return;
    const std::vector<double> score = scores();
    int neighbour = -1;
    for (int i : {current_ - 1, current_ + 1})
      if (i >= 0 && i < int(candidates_.size()) && measured(i) <= 1 &&
          (neighbour < 0 || std::min(score[std::size_t(i)], fit_.predict(candidates_[std::size_t(i)])) <
                                std::min(score[std::size_t(neighbour)], fit_.predict(candidates_[std::size_t(neighbour)]))))
        neighbour = i;
    if (neighbour >= 0) {
      probe_ = neighbour;
      return;
    }
    int rival = -1;
    double rival_score = 0;
    for (int i = 0; i < int(candidates_.size()); ++i) {
      if (i == current_ || measured(i) == 0) continue;
      const double v = std::min(score[std::size_t(i)], fit_.predict(candidates_[std::size_t(i)]));
      if (rival < 0 || v < rival_score) {
        rival = i;
        rival_score = v;
      }
    }
    if (rival < 0 || !(rival_score <= score[std::size_t(current_)] * (1 + options_.probe_within))) return;
    long newest = -1;
    for (const cost_observation& o : observations_)
      if (same(o.features, candidates_[std::size_t(rival)])) newest = std::max(newest, o.frame);
    if (measured(rival) < 2 || clock_ - newest >= options_.probe_age) probe_ = rival;
  }

  // The measured compositing seconds of the frame choose() was last asked
  // for (max over ranks); counted = false (a frame that also did other work,
  // such as estimating) only clears it.
  void observe(double seconds, bool counted = true) {
    const int i = pending_;
    pending_ = -1;
    ++clock_;
    if (!counted || i < 0 || i >= int(candidates_.size()) || !std::isfinite(seconds) || !(seconds > 0)) return;
    tiling_features f = candidates_[std::size_t(i)];
    f.model_seconds *= pending_scale_;
    observations_.push_back({f, seconds, clock_});
    if (observations_.size() > options_.memory)
      observations_.erase(observations_.begin(), observations_.end() - std::ptrdiff_t(options_.memory));
    fit_ = fit_costs(observations_, options_.ridge, options_.window);
  }

  // Every candidate with its score (before any measurement: the model's estimate, exactly).
  [[nodiscard]] std::vector<tiles_estimate> estimates() const {
    const std::vector<double> score = scores();
    std::vector<tiles_estimate> out;
    for (std::size_t i = 0; i < candidates_.size(); ++i) out.push_back({candidates_[i].columns, candidates_[i].rows, score[i]});
    return out;
  }

  void reset() noexcept {
    candidates_.clear();
    observations_.clear();
    queue_.clear();
    fit_ = {};
    current_ = pending_ = probe_ = -1;
    clock_ = 0;
    scene_ = 0;
    pending_scale_ = 1;
  }

 private:
  static bool same(const tiling_features& a, const tiling_features& b) { return a.columns == b.columns && a.rows == b.rows; }

  // Recent measurements of candidate i.
  [[nodiscard]] int measured(int i) const {
    if (i < 0 || i >= int(candidates_.size())) return 0;
    int count = 0;
    for (const cost_observation& o : observations_) count += same(o.features, candidates_[std::size_t(i)]);
    return std::min(count, int(options_.window));
  }
  [[nodiscard]] int explored() const {
    int count = 0;
    for (int i = 0; i < int(candidates_.size()); ++i) count += measured(i) > 0;
    return count;
  }
  [[nodiscard]] int prior_best() const {
    int best = 0;
    for (int i = 1; i < int(candidates_.size()); ++i)
      if (candidates_[std::size_t(i)].model_seconds < candidates_[std::size_t(best)].model_seconds) best = i;
    return best;
  }
  // Smallest score (ties: fewer tiles), among measured tilings only if asked.
  [[nodiscard]] int argmin(const std::vector<double>& score, bool measured_only) const {
    int best = -1;
    for (int i = 0; i < int(score.size()); ++i) {
      if (measured_only && measured(i) == 0) continue;
      if (best < 0 || score[std::size_t(i)] < score[std::size_t(best)]) best = i;
    }
    return best < 0 ? 0 : best;
  }
  [[nodiscard]] std::vector<double> scores() const {
    std::vector<double> out;
    for (const tiling_features& c : candidates_) {
      double s = fit_.predict(c);
      std::vector<double> residuals;
      for (const cost_observation& o : observations_)
        if (same(o.features, c) && clock_ - o.frame < options_.residual_age) residuals.push_back(o.seconds - fit_.predict(o.features));
      if (residuals.size() > options_.window)
        residuals.erase(residuals.begin(), residuals.end() - std::ptrdiff_t(options_.window));
      if (!residuals.empty()) s += detail::median_of(residuals);
      out.push_back(s);
    }
    return out;
  }

  tile_search_options options_;
  std::vector<tiling_features> candidates_;
  std::vector<cost_observation> observations_;
  std::vector<int> queue_;  // tilings to measure before trusting the fit
  cost_fit fit_;
  int current_ = -1, pending_ = -1, probe_ = -1;
  long clock_ = 0;  // frames observed (counted or not)
  double scene_ = 0, pending_scale_ = 1;  // scene size at the last estimate; this frame's over it
};

}  // namespace dsh
