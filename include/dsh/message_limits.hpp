// dsh/message_limits.hpp — what the wire format cannot carry, checked before
// anything is sent. Messages of any size go through (the MPI layer splits
// those above its chunk limit, dsh/mpi/chunked.hpp), but a piece's payload
// size is a 32-bit field (dsh/wire.hpp): one region can carry at most
// 2^32 - 1 bytes, a task region in the wire format and an owner region
// gathered to the root in the final format. The verdict depends only on the
// schedule, so every rank reaches the same one with no communication.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "dsh/error.hpp"
#include "dsh/schedule.hpp"

namespace dsh {

inline constexpr std::int64_t max_piece_bytes = 0xffffffffll;

// Throws dsh::error (naming the sender, the region, the receiver and the
// stage, or the owner) if a piece of s would not fit its size field.
// gather_root: the rank owner regions are gathered to (its own do not
// travel), or -1 when none travel (a distributed result).
inline void check_piece_sizes(const schedule& s, std::size_t wire_bytes, std::size_t final_bytes, int gather_root) {
  const std::string advice = "; use more tiles or a narrower format";
  for (const task& t : s.tasks) {
    const std::int64_t bytes = t.region.area() * std::int64_t(wire_bytes);
    if (bytes > max_piece_bytes)
      throw error(t.src, "task region " + to_string(t.region) + " to rank " + std::to_string(t.dst) + " in stage " +
                             std::to_string(t.stage),
                  std::to_string(bytes) + " bytes",
                  "larger than one piece can carry (2^32 - 1 bytes, its 32-bit size field)" + advice);
  }
  if (gather_root < 0) return;
  for (const owner_region& o : s.owners) {
    const std::int64_t bytes = o.region.area() * std::int64_t(final_bytes);
    if (o.owner != gather_root && bytes > max_piece_bytes)
      throw error(o.owner, "owner region " + to_string(o.region) + " gathered to rank " + std::to_string(gather_root),
                  std::to_string(bytes) + " bytes",
                  "larger than one piece can carry (2^32 - 1 bytes, its 32-bit size field)" + advice);
  }
}

}  // namespace dsh
