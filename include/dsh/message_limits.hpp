// dsh/message_limits.hpp — the largest message a schedule will send, checked
// before anything is sent: MPI counts are ints, so a message over 2^31 - 1
// bytes cannot go as one. The answer depends only on the schedule, so every
// rank reaches the same verdict with no communication.
#pragma once

#include <climits>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/wire.hpp"

namespace dsh {

// Throws dsh::error (naming the sender, receiver and stage, or the owner) if a
// message of s, in the wire format or the gather in the final format, would
// exceed MPI's int count.
inline void check_message_sizes(const layout& l, const schedule& s, std::size_t wire_bytes, std::size_t final_bytes) {
  for (const detail::stage_plan& st : detail::plan_execution(s, l.order).stages)
    for (const detail::message_plan& mp : st.messages) {
      std::int64_t pixels = 0;
      for (int t : mp.tasks) pixels += s.tasks[std::size_t(t)].region.area();
      const std::int64_t bytes = raw_message_bytes(std::int64_t(mp.tasks.size()), pixels, std::int64_t(wire_bytes));
      if (bytes > INT_MAX)
        throw error(mp.src, "message to rank " + std::to_string(mp.dst) + " in stage " + std::to_string(st.stage),
                    std::to_string(bytes) + " bytes", "larger than MPI's int count (2^31 - 1 bytes)");
    }
  std::vector<std::int64_t> owned(std::size_t(s.ranks), 0), pieces(std::size_t(s.ranks), 0);
  for (const owner_region& o : s.owners) owned[std::size_t(o.owner)] += o.region.area(), ++pieces[std::size_t(o.owner)];
  for (int q = 0; q < s.ranks; ++q) {
    const std::int64_t bytes = raw_message_bytes(pieces[std::size_t(q)], owned[std::size_t(q)], std::int64_t(final_bytes));
    if (bytes > INT_MAX)
      throw error(q, "gathered regions", std::to_string(bytes) + " bytes", "larger than MPI's int count (2^31 - 1 bytes)");
  }
}

}  // namespace dsh
