// dsh/mpi/metadata.hpp — what ranks tell each other before pixels move: the
// frame records (one MPI_Allgather) and, for tiled methods, the tight
// per-tile rects (one MPI_Allgatherv); from them, the layout every rank plans.
// Their buffers have the same size on every rank; a large one (many ranks,
// many tiles) is allocated under agreement first, so that a rank out of
// memory does not leave the others in the collective (agreement.hpp).
#pragma once

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

// Collective: every rank's record, in rank order.
[[nodiscard]] inline std::vector<frame_record> exchange_records(MPI_Comm comm, const frame_record& mine) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const auto packed = mine.pack();
  const std::size_t ints = std::size_t(n) * frame_record::ints;
  std::vector<int> all;
  std::vector<frame_record> records;
  allocate_agreed(comm, me, ints * sizeof(int) + std::size_t(n) * sizeof(frame_record), "frame records", [&] {
    all.resize(ints);
    records.reserve(std::size_t(n));
  });
  detail::check(MPI_Allgather(packed.data(), frame_record::ints, MPI_INT, all.data(), frame_record::ints, MPI_INT, comm),
                "MPI_Allgather");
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
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  std::int64_t total = 0;
  for (int q = 0; q < n; ++q) {
    counts[std::size_t(q)] = 5 * records[std::size_t(q)].tile_rects;
    displs[std::size_t(q)] = int(std::min<std::int64_t>(total, INT_MAX));
    total += counts[std::size_t(q)];
  }
  if (total > INT_MAX)  // the same verdict on every rank: it follows from the records
    throw error(-1, "tight tile rects", std::to_string(total / 5), "too many to share (more than 2^31 - 1 ints)");
  std::vector<int> send, all;
  allocate_agreed(comm, me, std::size_t(total) * sizeof(int) * 2, "tight tile rects", [&] {
    send.reserve(mine.size() * 5);
    all.resize(std::size_t(std::max<std::int64_t>(total, 1)));
    l.tight.assign(std::size_t(n), {});
    for (int q = 0; q < n; ++q) l.tight[std::size_t(q)].reserve(std::size_t(counts[std::size_t(q)] / 5));
  });
  for (const tile_rect& tr : mine) send.insert(send.end(), {tr.tile, tr.bounds.x0, tr.bounds.y0, tr.bounds.x1, tr.bounds.y1});
  detail::check(MPI_Allgatherv(send.data(), int(send.size()), MPI_INT, all.data(), counts.data(), displs.data(), MPI_INT,
                               comm),
                "MPI_Allgatherv");
  l.tight_columns = t.columns();
  l.tight_rows = t.rows();
  for (int q = 0; q < n; ++q)
    for (int e = 0; e < counts[std::size_t(q)]; e += 5) {
      const int* v = all.data() + displs[std::size_t(q)] + e;
      l.tight[std::size_t(q)].push_back(tile_rect{v[0], rect{v[1], v[2], v[3], v[4]}});
    }
}

}  // namespace dsh::mpi
