// dsh/mpi/calibration.hpp — measuring the cost model's parameters on a
// communicator (dsh/cost_model.hpp), for automatic tiles.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "dsh/cost_model.hpp"
#include "dsh/image.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/tags.hpp"
#include "dsh/over.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"

namespace dsh::mpi {

// Collective. Latency and bandwidth from a ping-pong between ranks 0 and 1,
// compositing cost from timing the over kernel on rank 0, per-piece cost from
// timing messages of many one-pixel pieces; broadcast from rank 0, so every
// rank gets the same numbers (and so picks the same tiling). Timings vary
// from run to run: the model is an estimate.
[[nodiscard]] inline cost_model calibrate_cost_model(MPI_Comm comm, int tag = calibration_tag) {
  std::array<double, 4> m{0, 0, 0, 0};
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  if (n >= 2 && me < 2) {
    const int peer = 1 - me;
    auto pingpong = [&](std::size_t bytes, int rounds) {
      std::vector<char> buf(bytes);
      double best = 1e300;
      for (int rep = 0; rep < 3; ++rep) {
        const double start = MPI_Wtime();
        for (int i = 0; i < rounds; ++i) {
          if (me == 0) {
            detail::check(MPI_Send(buf.data(), int(bytes), MPI_BYTE, peer, tag, comm), "MPI_Send");
            detail::check(MPI_Recv(buf.data(), int(bytes), MPI_BYTE, peer, tag, comm, MPI_STATUS_IGNORE), "MPI_Recv");
          } else {
            detail::check(MPI_Recv(buf.data(), int(bytes), MPI_BYTE, peer, tag, comm, MPI_STATUS_IGNORE), "MPI_Recv");
            detail::check(MPI_Send(buf.data(), int(bytes), MPI_BYTE, peer, tag, comm), "MPI_Send");
          }
        }
        best = std::min(best, (MPI_Wtime() - start) / (2.0 * rounds));
      }
      return best;
    };
    const double small = pingpong(8, 50);
    const std::size_t big_bytes = std::size_t(1) << 20;
    const double big = pingpong(big_bytes, 5);
    m[0] = small;
    m[1] = std::max(0.0, (big - small) / double(big_bytes));
  }
  if (me == 0) {
    std::vector<rgba32f> back(65536, rgba32f{0.1f, 0.1f, 0.1f, 0.5f});
    const std::vector<rgba32f> front(65536, rgba32f{0.2f, 0.1f, 0.0f, 0.4f});
    double best = 1e300;
    for (int rep = 0; rep < 5; ++rep) {
      const double start = MPI_Wtime();
      over_into_back<rgba32f, rgba32f>(front, back);
      best = std::min(best, MPI_Wtime() - start);
    }
    m[2] = best / 65536.0;
    // Per-piece overhead: messages of 256 one-pixel pieces, built, parsed, applied.
    image<rgba32f> src(rect{0, 0, 16, 16}), dst(rect{0, 0, 16, 16});
    std::vector<rect> regions;
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) regions.push_back({x, y, x + 1, y + 1});
    byte_buffer msg;
    std::vector<rgba32f> scratch;
    best = 1e300;
    for (int rep = 0; rep < 5; ++rep) {
      const double start = MPI_Wtime();
      build_message<rgba32f, rgba32f>(msg, src.const_view(), regions, encoding::active_runs, scratch);
      for (const piece_view& p : parse_message<rgba32f>(std::span<const std::byte>(msg), regions))
        composite_piece<rgba32f, rgba32f>(dst.view(), p, true);
      best = std::min(best, MPI_Wtime() - start);
    }
    m[3] = best / 256.0;
  }
  detail::check(MPI_Bcast(m.data(), 4, MPI_DOUBLE, 0, comm), "MPI_Bcast");
  return cost_model{m[0], m[1], m[2], m[3]};
}

}  // namespace dsh::mpi
