// dsh/mpi/auto_tiles.hpp — tiles = auto: the tiling the cost model
// recommends (dsh/cost_model.hpp), estimated on the first frame and every
// auto_interval frames after, and every rank's tight per-tile rects for it.
// With options.cost_model the model is given, not measured, so identical
// runs choose identical tilings.
#pragma once

#include <mpi.h>

#include <vector>

#include "dsh/blend.hpp"
#include "dsh/bounds.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

struct auto_tiles_state {
  std::vector<tiles_estimate> estimates;  // the latest, for every candidate tiling
  int frames_since = 0;

  // Whether this frame estimates afresh (the same answer on every rank, as
  // long as every rank resets after a failed frame).
  [[nodiscard]] bool due(int interval) { return estimates.empty() || ++frames_since >= interval; }
  void reset() noexcept {
    estimates.clear();
    frames_since = 0;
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
      if (estimate) {
        estimates = estimate_tilings(o.method, l, model, bytes_per_pixel(o.wire), 32, o.k);
        frames_since = 0;
      }
      const tiles_estimate best = best_tiles(estimates);
      t = tiling(l.width, l.height, best.columns, best.rows);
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
