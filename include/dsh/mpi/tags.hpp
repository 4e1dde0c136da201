// dsh/mpi/tags.hpp — every MPI tag dsh uses, in one place.
//
// The compositor works on a duplicate of the caller's communicator by
// default, so these never meet the caller's messages; with
// options::duplicate_communicator = false they share the caller's
// communicator, and the caller must keep clear of them.
#pragma once

#include "dsh/program.hpp"

namespace dsh::mpi {

inline constexpr int tight_rects_tag = 5001;   // tight per-tile rects, point to point (metadata.hpp)
inline constexpr int gather_tag = 6001;        // gather messages to the root (gather.hpp)
inline constexpr int calibration_tag = 6002;   // the cost model's ping-pong (calibration.hpp)
inline constexpr int exchange_tag_base = 7000; // the exchange: this + stage mod exchange_tag_period (exchange.hpp)
inline constexpr int exchange_tag_last = exchange_tag_base + exchange_tag_period - 1;  // 22999

static_assert(exchange_tag_last <= 32767, "MPI guarantees tags up to 32767 (MPI_TAG_UB at least)");
static_assert(tight_rects_tag < exchange_tag_base && gather_tag < exchange_tag_base && calibration_tag < exchange_tag_base);

}  // namespace dsh::mpi
