// dsh/mpi/metadata.hpp — what ranks tell each other before pixels move: the
// frame records (one MPI_Allgather) and, for tiled methods, the tight
// per-tile rects (one MPI_Allgatherv); from them, the layout every rank plans.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

// Collective: every rank's record, in rank order.
[[nodiscard]] inline std::vector<frame_record> exchange_records(MPI_Comm comm, const frame_record& mine) {
  int n = 1;
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const auto packed = mine.pack();
  std::vector<int> all(std::size_t(n) * frame_record::ints);
  detail::check(MPI_Allgather(packed.data(), frame_record::ints, MPI_INT, all.data(), frame_record::ints, MPI_INT, comm),
                "MPI_Allgather");
  std::vector<frame_record> records;
  records.reserve(std::size_t(n));
  for (int q = 0; q < n; ++q) records.push_back(frame_record::unpack(all.data() + std::size_t(q) * frame_record::ints));
  return records;
}

// The layout the records describe (identical on every rank); throws the same
// dsh::error on every rank if the visibility positions are not a permutation.
[[nodiscard]] inline layout layout_from_records(const std::vector<frame_record>& records, int width, int height) {
  layout l;
  l.width = width;
  l.height = height;
  for (const frame_record& r : records) {
    l.order.push_back(r.visibility_position);
    l.rects.push_back(r.active);
  }
  check_permutation(l.order, [](int) { return std::string("visibility_position"); });
  return l;
}

// Collective: every rank's tight per-tile rects (counts from the records)
// into l.tight, for t's tiling.
inline void share_tight_rects(MPI_Comm comm, layout& l, const std::vector<frame_record>& records,
                              const std::vector<tile_rect>& mine, const tiling& t) {
  const int n = int(records.size());
  std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  int total = 0;
  for (int q = 0; q < n; ++q) {
    counts[std::size_t(q)] = 5 * records[std::size_t(q)].tile_rects;
    displs[std::size_t(q)] = total;
    total += counts[std::size_t(q)];
  }
  std::vector<int> send;
  send.reserve(mine.size() * 5);
  for (const tile_rect& tr : mine) send.insert(send.end(), {tr.tile, tr.bounds.x0, tr.bounds.y0, tr.bounds.x1, tr.bounds.y1});
  std::vector<int> all(std::size_t(std::max(total, 1)));
  detail::check(MPI_Allgatherv(send.data(), int(send.size()), MPI_INT, all.data(), counts.data(), displs.data(), MPI_INT,
                               comm),
                "MPI_Allgatherv");
  l.tight_columns = t.columns();
  l.tight_rows = t.rows();
  l.tight.assign(std::size_t(n), {});
  for (int q = 0; q < n; ++q)
    for (int e = 0; e < counts[std::size_t(q)]; e += 5) {
      const int* v = all.data() + displs[std::size_t(q)] + e;
      l.tight[std::size_t(q)].push_back(tile_rect{v[0], rect{v[1], v[2], v[3], v[4]}});
    }
}

}  // namespace dsh::mpi
