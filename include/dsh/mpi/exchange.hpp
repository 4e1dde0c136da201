// dsh/mpi/exchange.hpp — runs any schedule over an MPI communicator.
//
// The executor (dsh/executor.hpp) runs this rank's compiled part of the
// schedule (dsh/program.hpp) as a dataflow over MPI: each rank posts a
// message (one per (me, dst, stage), holding all of that pair's regions,
// dsh/wire.hpp) as soon as every pixel it carries is final for its stage,
// and composites pieces as they arrive (MPI_Waitsome; MPI_Waitany under
// SimGrid, dsh/mpi/chunked.hpp), in the order the
// schedule fixes per pixel. The in-process engine (dsh/serial/execute.hpp)
// runs the same executor over a loopback, so the two give the same bits for
// the same schedule, options and blend policy. Stages have their own tags,
// so a message of any size goes through, in chunks above the options' limit
// (dsh/mpi/chunked.hpp), beside messages of other stages. A rank that fails
// inside the exchange (a message that does not parse, a dsh::error of the
// blend policy's input) keeps the schedule going: it receives everything it
// is sent, sends empty messages instead of its own and composites no more;
// the ranks then agree on the failure (dsh/mpi/agreement.hpp), so every rank
// throws the same error.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <span>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/byte_buffer.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/encoding.hpp"
#include "dsh/executor.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/program.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/tags.hpp"
#include "dsh/schedule.hpp"
#include "dsh/traffic.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh::mpi {

struct exchange_options {
  dsh::encoding encoding = dsh::encoding::active_runs;  // the most a piece may use
  int tag_base = exchange_tag_base;                     // tags tag_base + stage mod exchange_tag_period (tags.hpp)
  std::size_t max_message_bytes = default_max_message_bytes;  // larger messages go in chunks of this size
  // The wire stage by stage: a rank's sends of stage k leave once all of
  // its sends of earlier stages have been posted and have left, and its
  // receives of stage k are posted once all of its earlier ones have
  // arrived (their buffers are reserved ahead either way); pieces still
  // composite as they arrive and sends still leave once their pixels are
  // final. Off, everything is posted as early as the pixels allow:
  // messages of several stages then share a rank's links, and the one a
  // peer waits for gets a fraction of them (docs/design.md measures both).
  bool wire_in_stage_order = true;
};

// The compiled program of this rank's part of a schedule (dsh/program.hpp),
// the state and message buffers of its runs and the MPI requests, kept
// between calls (so a frame with an unchanged plan allocates and zeroes nothing).
struct exchange_workspace {
  exchange_program program;
  exchange_state state;
  chunked_receives receives;
  chunked_sends sends;
  double waited = 0;  // seconds the last run spent blocked waiting for messages
};

namespace detail {
// Tags are tag_base + stage modulo this: below MPI's guaranteed MPI_TAG_UB
// (32767) with the default tag_base.
inline constexpr int tag_period = exchange_tag_period;
using dsh::detail::message_capacity;
using dsh::detail::pixels_of;

// The executor's transport over MPI (chunked messages) and its failures,
// held for the agreement after the exchange.
struct mpi_transport {
  chunked_receives& in;
  chunked_sends& out;
  void post_receive(std::byte* data, std::size_t capacity, int peer, int tag) { in.post(data, capacity, peer, tag); }
  void post_send(const std::byte* data, std::size_t bytes, int peer, int tag) { out.post(data, bytes, peer, tag); }
  void wait_sends() { out.wait(); }
};
struct held_failures {
  held_failure& held;
  int me;
  [[nodiscard]] bool any() const noexcept { return held.any(); }
  template <class Fn>
  void attempt(Fn&& fn, int blame) {
    dsh::mpi::attempt(held, me, "exchange", fn, blame);
  }
  void peer_failed() noexcept { held.peer = true; }
  void stalled() { held.own = error(me, "exchange", "", "internal: the dataflow stalled with pieces or sends left"); }
};
}  // namespace detail

// Sizes ws for this rank's part of s in wire format Wire: compiles it
// (ws.program, dsh/program.hpp) and reserves one receive and one send buffer
// per message of the rank, every stage (the exchange runs stages ahead, so
// messages of several stages are in flight at once), and the dataflow's
// lists. After it, a run of the exchange allocates nothing (but a message of
// more than one chunk, or an error), so running out of memory can happen
// here, where the ranks agree on it (the compositor together with its
// working buffer), not halfway. A compositor calls it only when the plan changes.
template <compositing_pixel Wire>
void reserve_exchange(exchange_workspace& ws, const layout& l, const schedule& s, int me) {
  compile_exchange<Wire>(ws.program, l, s, me, detail::tag_period);
  ws.state.template reserve<Wire>(ws.program);
  ws.receives.reserve(ws.program.flow.in.size());
  ws.sends.reserve(ws.program.flow.out.size());
}

// This rank's part of running s, holding its failures in `failure` instead
// of throwing them: `buffer` is its working buffer (it must cover
// buffer_hulls(l, s)[rank]; with `source`, only the regions of plan_fill
// need be filled) and ws must be reserved for s (reserve_exchange). Every
// rank of comm calls this with the same layout, schedule and options; the
// caller must then agree on the failures (the compositor does so in its
// frame statistics). Returns this rank's traffic.
//
// Dataflow (dsh::detail::plan_flow): a send is built and posted as soon as
// the pieces it depends on are applied (and, with wire_in_stage_order, the
// rank's sends of earlier stages have left); a piece is composited as soon
// as its message has arrived and the sends and pieces before it on its
// pixels are done. A rank waits only when nothing it holds is ready.
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
traffic exchange(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer, const exchange_options& o,
                 exchange_workspace& ws, const partial_source<Accum>* source, held_failure& failure) {
  (void)l;  // compiled into ws.program
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  const dsh::detail::flush_guard no_subnormals;  // as the in-process engine does
  ws.receives.reset(comm, o.tag_base, o.max_message_bytes);
  ws.sends.reset(comm, o.tag_base, o.max_message_bytes);
  detail::mpi_transport transport{ws.receives, ws.sends};
  detail::held_failures failures{failure, me};
  const executor_options eo{o.encoding, o.tag_base, detail::tag_period, o.wire_in_stage_order};
  exchange_run<Wire, Accum, Blend, detail::mpi_transport, detail::held_failures> run(
      ws.program, ws.state, s, buffer.view(), source, eo, transport, failures);
  run.start();
  while (ws.receives.wait_some([&](std::size_t slot, std::size_t bytes) { run.arrived(slot, bytes); })) run.resume();
  const traffic t = run.finish();
  ws.waited = ws.receives.waited_seconds() + ws.sends.waited_seconds();
  return t;
}

// Collective: this rank's part of running s (as above), with errors made
// collective: a failure on any rank — out of memory for its message buffers,
// a message that does not parse — is thrown as the same dsh::error on every
// rank (two one-int MPI_Allreduce per call: before the first message and
// after the last). Returns this rank's traffic.
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
traffic exchange(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer,
                 const exchange_options& o = {}, exchange_workspace* workspace = nullptr,
                 const partial_source<Accum>* source = nullptr) {
  exchange_workspace local;
  exchange_workspace& ws = workspace ? *workspace : local;
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  held_failure failure;
  attempt(failure, me, "exchange buffers", [&] {
    detail::check_chunk_limit(o.max_message_bytes);
    reserve_exchange<Wire>(ws, l, s, me);
  });
  agree(comm, failure.own);
  const traffic t = exchange<Wire, Accum, Blend>(comm, l, s, buffer, o, ws, source, failure);
  agree(comm, failure.own);
  return t;
}

}  // namespace dsh::mpi
