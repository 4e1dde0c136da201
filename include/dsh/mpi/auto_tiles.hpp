// dsh/mpi/auto_tiles.hpp — tiles = auto: the tiling chosen by dsh::tile_search
// (dsh/tile_search.hpp) from the cost model's features of every candidate
// tiling (dsh/cost_fit.hpp), planned on the first frame and, for the
// tilings near the settled one, every auto_interval frames after, and fitted
// to the compositing times of the frames already composited (the reduced,
// same-everywhere frame_stats::composite.max, fed back by observe()); and
// every rank's tight per-tile rects for it. Frames that estimate (or
// calibrate) are not measured: they also plan every candidate. With
// options.cost_model the model is given, not measured, and the choice
// ignores timings, so identical runs choose identical tilings.
#pragma once

#include <mpi.h>

#include <cstdlib>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/bounds.hpp"
#include "dsh/cost_fit.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/tile_search.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

// The scene's size for tile_search: the ranks' rects' areas, summed (from
// the shared layout, so the same on every rank).
[[nodiscard]] inline double scene_pixels(const layout& l) {
  double sum = 0;
  for (const rect& r : l.rects) sum += double(r.area());
  return sum;
}

struct auto_tiles_state {
  tile_search search;
  std::vector<tiles_estimate> estimates;  // the latest score of every candidate tiling
  int frames_since = 0;
  bool estimated = false;  // this frame planned candidates: its time is not a measurement
  bool learn = true;       // fit to measured times (false with a given cost model)

  // Whether this frame estimates afresh (the same answer on every rank, as
  // long as every rank resets after a failed frame).
  [[nodiscard]] bool due(int interval) { return search.candidates().empty() || ++frames_since >= interval; }
  void reset() noexcept {
    search.reset();
    estimates.clear();
    frames_since = 0;
    estimated = false;
  }

  // After the frame's statistics: its compositing time, max over ranks (the
  // same on every rank).
  void observe(double composite_seconds) {
    search.observe(composite_seconds, learn && !estimated);
    estimates = search.estimates();
  }

  // Collective: this frame's tiling and, with tight tiles, the tight rects
  // for it in l that this rank plans with (metadata.hpp). Estimating plans every candidate tiling, which
  // may run out of memory on one rank: held in `failure` and, with tight
  // tiles, told to every rank by the MPI_Allgather of the rect counts (a
  // count of -1), which throws the same error everywhere; otherwise the
  // caller agrees on it with the rest of planning.
  template <blend_policy Blend, class In>
  tiling choose(MPI_Comm comm, const options& o, layout& l, image_view<const In> view,
                const std::vector<frame_record>& records, const cost_model& model, bool estimate,
                std::vector<tile_rect>& my_tiles, held_failure& failure) {
    int me = 0;
    detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
    tiling t(l.width, l.height, 1, 1);
    attempt(failure, me, "automatic tiles", [&] {
      estimated = estimate;
      learn = !o.cost_model;
      if (estimate) {
        // First frame: every candidate; later, the settled tiling's
        // neighbours within 16x either way (the others keep older features).
        const int settled = search.settled();
        const std::vector<int> sides = candidate_sides(o.method, l, 32);
        std::vector<tiling_features> fresh;
        for (int i = 0; i < int(sides.size()); ++i)
          if (settled < 0 || std::abs(i - settled) <= 2)
            fresh.push_back(features_of(o.method, l, model, bytes_per_pixel(o.wire), sides[std::size_t(i)], o.k));
        search.set_candidates(fresh, scene_pixels(l));
        frames_since = 0;
      }
      const int chosen = search.choose(scene_pixels(l), learn);
      if (estimate && learn) search.recheck();
      estimates = search.estimates();
      const tiling_features& c = search.candidates()[std::size_t(chosen)];
      t = tiling(l.width, l.height, c.columns, c.rows);
      if (o.tight_tiles) my_tiles = active_bounds_per_tile<Blend>(view, t);
    }, -1);  // planning errors are the same on every rank: about no rank
    if (!o.tight_tiles) return t;
    const int count = failure.own ? -1 : int(my_tiles.size());
    std::vector<int> all(records.size());
    detail::check(MPI_Allgather(&count, 1, MPI_INT, all.data(), 1, MPI_INT, comm), "MPI_Allgather");
    std::vector<frame_record> counts = records;
    for (std::size_t q = 0; q < counts.size(); ++q) {
      if (all[q] < 0) throw_everywhere(comm, int(q), failure.own);
      counts[q].tile_rects = all[q];
    }
    (void)share_tight_rects(comm, l, counts, my_tiles, t, o);  // sparse where ranks plan their own tiles
    return t;
  }
};

}  // namespace dsh::mpi
