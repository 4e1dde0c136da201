// dsh/mpi/metadata.hpp — what ranks tell each other before pixels move: the
// frame records (one MPI_Allgather: every rank's rect, position and verdict)
// and, for tiled methods, the tight per-tile rects. Those go only where they
// are planned with (share_tight_rects_sparse, dsh/participation.hpp): each
// rank sends its rect in a tile to the ranks that take part in the tile, point
// to point, with sizes both ends know from the records (a gathering root
// too: it plans its own tiles, unless it validates, and then it gets them
// all in one MPI_Gatherv). Strategies that
// plan the whole screen on every rank get every rank's (MPI_Allgatherv,
// share_tight_rects). Buffers whose size follows from the records are
// allocated under agreement when large (many ranks, many tiles), so that a
// rank out of memory does not leave the others waiting (agreement.hpp).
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
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/mpi/roles.hpp"
#include "dsh/mpi/tags.hpp"
#include "dsh/participation.hpp"
#include "dsh/strategy.hpp"
#include "dsh/tiling.hpp"

namespace dsh::mpi {

// Collective: every rank's record, in rank order, into `records`, with
// `all` for the packed ints (both keep their allocations from frame to frame:
// the first frame allocates under agreement, dsh/mpi/agreement.hpp).
inline void exchange_records(MPI_Comm comm, const frame_record& mine, std::vector<int>& all,
                             std::vector<frame_record>& records) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const auto packed = mine.pack();
  const std::size_t ints = std::size_t(n) * frame_record::ints;
  records.clear();
  if (all.size() != ints)  // the same on every rank: it follows from n and the frames before
    allocate_agreed(comm, me, ints * sizeof(int) + std::size_t(n) * sizeof(frame_record), "frame records", [&] {
      all.resize(ints);
      records.reserve(std::size_t(n));
    });
  detail::check(MPI_Allgather(packed.data(), frame_record::ints, MPI_INT, all.data(), frame_record::ints, MPI_INT, comm),
                "MPI_Allgather");
  for (int q = 0; q < n; ++q) records.push_back(frame_record::unpack(all.data() + std::size_t(q) * frame_record::ints));
}
[[nodiscard]] inline std::vector<frame_record> exchange_records(MPI_Comm comm, const frame_record& mine) {
  std::vector<int> all;
  std::vector<frame_record> records;
  exchange_records(comm, mine, all, records);
  return records;
}

// The layout the records describe (identical on every rank), into l (its
// vectors keep their allocations; no tight rects); throws the same
// dsh::error on every rank if the visibility positions are not a permutation.
inline void layout_from_records(const std::vector<frame_record>& records, int width, int height, layout& l,
                                std::vector<int>& seen) {
  l.width = width;
  l.height = height;
  l.order.clear();
  l.rects.clear();
  l.tight.clear();
  l.tight_columns = l.tight_rows = 0;
  for (const frame_record& r : records) {
    l.order.push_back(r.visibility_position);
    l.rects.push_back(r.active);
  }
  check_permutation(l.order, [](int) { return std::string("visibility_position"); }, seen);
}
[[nodiscard]] inline layout layout_from_records(const std::vector<frame_record>& records, int width, int height) {
  layout l;
  std::vector<int> seen;
  layout_from_records(records, width, height, l, seen);
  return l;
}

// Collective: every rank's tight per-tile rects (counts from the records)
// into l.tight, for t's tiling. Returns the bytes this rank sent and received.
inline std::int64_t share_tight_rects(MPI_Comm comm, layout& l, const std::vector<frame_record>& records,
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
  return std::int64_t(sizeof(int)) * (std::int64_t(send.size()) + total - counts[std::size_t(me)]);
}

// Collective: the tight per-tile rects rank me plans with, into l.tight, for
// t's tiling and strategy s (which plans tile subsets): its own, and from
// every other rank r its rects in the tiles of r's rect that me takes part
// in (tiles_taking_part). With root >= 0 (a gathered result), the root gets
// every rank's instead, by one MPI_Gatherv (it plans every tile), and nobody
// sends it the point-to-point ones. Messages hold 4 ints per shared tile (an
// empty rect where the sender has no pixels), so their sizes follow from the
// records' rects on both ends. Returns the bytes this rank sent and received.
inline std::int64_t share_tight_rects_sparse(MPI_Comm comm, layout& l, const std::vector<frame_record>& records,
                                             const std::vector<tile_rect>& mine, const tiling& t, const strategy& s,
                                             int root, int tag = tight_rects_tag) {
  const int n = int(records.size());
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  l.tight_columns = t.columns();
  l.tight_rows = t.rows();
  const tile_sharing share = share_tiles(s, l, t, me);
  // Sizes every rank computes alike: the root's gather (all tight rects) and
  // a bound on any rank's point-to-point buffers.
  std::int64_t total = 0;
  for (const frame_record& r : records) total += 5 * std::int64_t(r.tile_rects);
  if (root >= 0 && total > INT_MAX)
    throw error(-1, "tight tile rects", std::to_string(total / 5), "too many to gather (more than 2^31 - 1 ints)");
  if (4 * std::int64_t(t.count()) > INT_MAX)
    throw error(-1, "tiles", std::to_string(t.count()), "too many tiles to share tight rects of");
  const std::int64_t bound = 2 * 4 * std::int64_t(n) * most_tiles_taking_part(s, l, t);
  std::vector<int> out, in, gathered, gather_counts, gather_displs;
  std::vector<std::size_t> out_at(std::size_t(n) + 1, 0), in_at(std::size_t(n) + 1, 0);
  for (int q = 0; q < n; ++q) {
    const bool to_root = root >= 0 && q == root, from_root_only = root >= 0 && me == root;
    out_at[std::size_t(q) + 1] = out_at[std::size_t(q)] + (to_root ? 0 : 4 * share.send[std::size_t(q)].size());
    in_at[std::size_t(q) + 1] = in_at[std::size_t(q)] + (from_root_only ? 0 : 4 * share.receive[std::size_t(q)].size());
  }
  const bool gathering_root = root >= 0 && me == root;
  allocate_agreed(comm, me, std::size_t(bound) * sizeof(int) + (root >= 0 ? std::size_t(total) * sizeof(int) : 0),
                  "tight tile rects", [&] {
    out.resize(out_at.back());
    in.resize(in_at.back());
    l.tight.assign(std::size_t(n), {});
    if (gathering_root) {
      gathered.resize(std::size_t(std::max<std::int64_t>(total, 1)));
      gather_counts.resize(std::size_t(n));
      gather_displs.resize(std::size_t(n));
      for (int q = 0; q < n; ++q) l.tight[std::size_t(q)].reserve(std::size_t(records[std::size_t(q)].tile_rects));
    }
  });
  // My rect in each shared tile (mine is ascending by tile, like every list).
  for (int q = 0; q < n; ++q) {
    if (out_at[std::size_t(q) + 1] == out_at[std::size_t(q)]) continue;
    int* v = out.data() + out_at[std::size_t(q)];
    auto it = mine.begin();
    for (const int d : share.send[std::size_t(q)]) {
      while (it != mine.end() && it->tile < d) ++it;
      const rect r = it != mine.end() && it->tile == d ? it->bounds : rect{};
      *v++ = r.x0, *v++ = r.y0, *v++ = r.x1, *v++ = r.y1;
    }
  }
  std::vector<MPI_Request> requests;
  for (int q = 0; q < n; ++q)
    if (const std::size_t c = in_at[std::size_t(q) + 1] - in_at[std::size_t(q)]; c != 0) {
      requests.emplace_back();
      detail::check(MPI_Irecv(in.data() + in_at[std::size_t(q)], int(c), MPI_INT, q, tag, comm, &requests.back()),
                    "MPI_Irecv");
    }
  for (int q = 0; q < n; ++q)
    if (const std::size_t c = out_at[std::size_t(q) + 1] - out_at[std::size_t(q)]; c != 0) {
      requests.emplace_back();
      detail::check(MPI_Isend(out.data() + out_at[std::size_t(q)], int(c), MPI_INT, q, tag, comm, &requests.back()),
                    "MPI_Isend");
    }
  std::int64_t bytes = std::int64_t(sizeof(int)) * std::int64_t(out.size() + in.size());
  if (root >= 0) {
    std::vector<int> send;
    send.reserve(mine.size() * 5);
    for (const tile_rect& tr : mine) send.insert(send.end(), {tr.tile, tr.bounds.x0, tr.bounds.y0, tr.bounds.x1, tr.bounds.y1});
    if (gathering_root) {
      std::int64_t at = 0;
      for (int q = 0; q < n; ++q) {
        gather_counts[std::size_t(q)] = 5 * records[std::size_t(q)].tile_rects;
        gather_displs[std::size_t(q)] = int(at);
        at += gather_counts[std::size_t(q)];
      }
      bytes += std::int64_t(sizeof(int)) * (total - std::int64_t(send.size()));
    } else {
      bytes += std::int64_t(sizeof(int)) * std::int64_t(send.size());
    }
    detail::check(MPI_Gatherv(send.data(), int(send.size()), MPI_INT, gathered.data(), gather_counts.data(),
                              gather_displs.data(), MPI_INT, root, comm),
                  "MPI_Gatherv");
    if (gathering_root)
      for (int q = 0; q < n; ++q)
        for (int e = 0; e < gather_counts[std::size_t(q)]; e += 5) {
          const int* v = gathered.data() + gather_displs[std::size_t(q)] + e;
          l.tight[std::size_t(q)].push_back(tile_rect{v[0], rect{v[1], v[2], v[3], v[4]}});
        }
  }
  detail::check(MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  if (!gathering_root) {
    l.tight[std::size_t(me)] = mine;
    for (int q = 0; q < n; ++q) {
      const int* v = in.data() + in_at[std::size_t(q)];
      for (const int d : share.receive[std::size_t(q)]) {
        const rect r{v[0], v[1], v[2], v[3]};
        v += 4;
        if (!r.empty()) l.tight[std::size_t(q)].push_back(tile_rect{d, r});
      }
    }
  }
  return bytes;
}

// Collective: the tight rects each rank plans with under o, sparse or to
// every rank (above). Returns the bytes this rank sent and received.
inline std::int64_t share_tight_rects(MPI_Comm comm, layout& l, const std::vector<frame_record>& records,
                                      const std::vector<tile_rect>& mine, const tiling& t, const options& o) {
  if (!plans_own_tiles(o)) return share_tight_rects(comm, l, records, mine, t);
  return share_tight_rects_sparse(comm, l, records, mine, t, o.method,
                                  root_plans_every_tile(o) ? o.result.root : -1);
}

}  // namespace dsh::mpi
