// dsh/mpi/exchange.hpp — runs any schedule over an MPI communicator.
//
// As a dataflow, not stage by stage: each rank builds and posts a message
// (one per (me, dst, stage), holding all of that pair's regions,
// dsh/wire.hpp) as soon as every pixel it carries is final for its stage,
// and composites pieces as they arrive (MPI_Waitsome), in the order the
// schedule fixes per pixel. The dependencies come once from the schedule
// (dsh::detail::plan_flow); a rank waits only when nothing it holds is
// ready. By default the wire itself stays in stage order (a rank's sends of
// stage k leave after its earlier ones have left, its receives of stage k
// are posted once its earlier ones are in: posting everything ahead made
// messages of several stages share links, see exchange_options); with
// wire_in_stage_order off, every receive of every stage is posted first. Pieces that cover the same pixels are applied in the schedule's
// canonical order whatever the arrival order, which makes the result bitwise
// identical to the in-process engine's (dsh/serial/execute.hpp) for the same
// schedule, options and blend policy. Stages have their own tags, so a
// message of any size goes through, in chunks above the options' limit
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
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/schedule.hpp"
#include "dsh/traffic.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh::mpi {

struct exchange_options {
  dsh::encoding encoding = dsh::encoding::active_runs;  // the most a piece may use
  int tag_base = 7000;                                  // tags tag_base + stage % 16000 (detail::tag_period)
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

// Message buffers kept between calls (so a frame allocates and zeroes nothing).
struct exchange_workspace {
  std::vector<byte_buffer> in, out;
};

// Where a rank's outgoing pieces come from when its buffer holds only
// plan_fill's regions: the tasks the fill plan marks are read from `partial`,
// the rank's own float image restricted to its layout rect.
template <pixel_format Accum>
struct partial_source {
  image_view<const Accum> partial;
  const fill_plan* fill = nullptr;
};

namespace detail {
// What building a message of these regions may take: its raw size, plus
// what active runs can pass raw by within one row of a piece before the
// writer falls back to raw (dsh/wire.hpp).
template <pixel_format Wire>
[[nodiscard]] std::size_t message_capacity(std::span<const rect> regions) {
  int widest = 0;
  for (const rect& r : regions) widest = std::max(widest, r.width());
  return max_message_bytes<Wire>(regions) + (sizeof(Wire) + 4) * std::size_t(widest) + 32;
}

// Tags are tag_base + stage modulo this: below MPI's guaranteed MPI_TAG_UB
// (32767) with the default tag_base.
inline constexpr int tag_period = 16000;

inline std::int64_t pixels_of(std::span<const rect> regions) {
  std::int64_t pixels = 0;
  for (const rect& r : regions) pixels += r.area();
  return pixels;
}
}  // namespace detail

// Sizes ws for this rank's part of s in wire format Wire: one receive and
// one send buffer per message of the rank, every stage (the exchange runs
// stages ahead, so messages of several stages are in flight at once).
// After it, the exchange allocates no message buffer, so running out of
// memory can happen here, where the ranks agree on it (the compositor
// together with its working buffer), not halfway.
template <pixel_format Wire>
void reserve_exchange(exchange_workspace& ws, const layout& l, const schedule& s, int me) {
  const dsh::detail::rank_flow flow = dsh::detail::plan_flow(s, l.order, me, detail::tag_period);
  if (ws.in.size() < flow.in.size()) ws.in.resize(flow.in.size());
  if (ws.out.size() < flow.out.size()) ws.out.resize(flow.out.size());
  for (std::size_t i = 0; i < flow.in.size(); ++i)
    ws.in[i].reserve(max_message_bytes<Wire>(dsh::detail::message_regions(s, flow.in[i].tasks)));
  for (std::size_t i = 0; i < flow.out.size(); ++i)
    ws.out[i].reserve(detail::message_capacity<Wire>(dsh::detail::message_regions(s, flow.out[i].tasks)));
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
template <pixel_format Wire, pixel_format Accum, blend_policy Blend = over_blend>
traffic exchange(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer, const exchange_options& o,
                 exchange_workspace& ws, const partial_source<Accum>* source, held_failure& failure) {
  const fill_plan* fill = source ? source->fill : nullptr;
  const image_view<const Accum> partial = source ? source->partial : image_view<const Accum>{};
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  const dsh::detail::rank_flow flow = dsh::detail::plan_flow(s, l.order, me, detail::tag_period);
  const std::size_t n_in = flow.in.size(), n_out = flow.out.size(), n_pieces = flow.pieces.size();
  auto tag_of = [&](int stage) { return o.tag_base + ((stage % detail::tag_period) + detail::tag_period) % detail::tag_period; };
  traffic t;
  std::vector<Wire> scratch;
  const dsh::detail::flush_guard no_subnormals;  // as the in-process engine does
  if (ws.in.size() < n_in) ws.in.resize(n_in);
  if (ws.out.size() < n_out) ws.out.resize(n_out);

  // Counters of what each send and piece still waits for (a piece also for
  // its message; a send also for the earlier send with its peer and tag).
  std::vector<int> send_waits = flow.send_waits, piece_waits = flow.piece_waits;
  std::vector<int> next_out(n_out, -1), next_in(n_in, -1);
  for (std::size_t m = 0; m < n_out; ++m)
    if (flow.out_after[m] >= 0) {
      next_out[std::size_t(flow.out_after[m])] = int(m);
      ++send_waits[m];
    }
  for (std::size_t m = 0; m < n_in; ++m)
    if (flow.in_after[m] >= 0) next_in[std::size_t(flow.in_after[m])] = int(m);
  std::vector<std::vector<int>> pieces_of(n_in);
  for (std::size_t p = 0; p < n_pieces; ++p) {
    pieces_of[std::size_t(flow.pieces[p].message)].push_back(int(p));
    ++piece_waits[p];
  }
  std::vector<int> ready_sends, ready_pieces;
  for (std::size_t m = 0; m < n_out; ++m)
    if (send_waits[m] == 0) ready_sends.push_back(int(m));
  std::reverse(ready_sends.begin(), ready_sends.end());  // popped from the back: stage order first

  // Receives first, each bounded by the raw size of its regions; one with
  // the same peer and tag as an earlier one is posted when that completes.
  std::vector<std::vector<rect>> in_regions(n_in);
  std::vector<int> in_of_slot;
  std::vector<char> in_posted(n_in, 0);
  chunked_receives in(comm, o.tag_base, o.max_message_bytes);
  auto post_receive = [&](std::size_t m) {
    if (in_posted[m]) return;
    in_posted[m] = 1;
    in_regions[m] = dsh::detail::message_regions(s, flow.in[m].tasks);
    const std::size_t bytes = max_message_bytes<Wire>(in_regions[m]);
    ws.in[m].resize(bytes);  // within what reserve_exchange reserved
    in.post(ws.in[m].data(), bytes, flow.in[m].peer, tag_of(flow.in[m].stage));
    in_of_slot.push_back(int(m));
  };
  // With wire_in_stage_order, the receives of one stage at a time (flow.in
  // is in stage order): next_stage_in is the first not yet posted.
  std::size_t next_stage_in = 0, in_arrived = 0;
  auto post_next_stage = [&] {
    if (next_stage_in >= n_in) return;
    const int stage = flow.in[next_stage_in].stage;
    for (; next_stage_in < n_in && flow.in[next_stage_in].stage == stage; ++next_stage_in) post_receive(next_stage_in);
  };
  if (o.wire_in_stage_order) {
    post_next_stage();
  } else {
    for (std::size_t m = 0; m < n_in; ++m)
      if (flow.in_after[m] < 0) post_receive(m);
  }

  chunked_sends out(comm, o.tag_base, o.max_message_bytes);
  std::vector<char> posted(n_out, 0);
  std::size_t sends_left = n_out, pieces_left = n_pieces;
  // Builds send m from the buffer as it is now (its pixels are final for
  // its stage) and posts it; empty once this rank has failed.
  auto post_send = [&](std::size_t m) {
    const dsh::detail::flow_message& fm = flow.out[m];
    byte_buffer& msg = ws.out[m];
    if (!failure.any())
      attempt(failure, me, "exchange", [&] {
        const std::vector<rect> regions = dsh::detail::message_regions(s, fm.tasks);
        if (fill != nullptr) {
          build_message<Wire, Accum, Blend>(msg, buffer.const_view(), partial, regions,
                                            dsh::detail::message_flags(fm.tasks, fill->from_partial), o.encoding, scratch);
        } else {
          build_message<Wire, Accum, Blend>(msg, buffer.const_view(), regions, o.encoding, scratch);
        }
        t.note_sent(detail::pixels_of(regions), std::int64_t(msg.size()));
      });
    if (failure.any())
      out.post(nullptr, 0, fm.peer, tag_of(fm.stage));
    else
      out.post(msg.data(), msg.size(), fm.peer, tag_of(fm.stage));
    posted[m] = 1;
    --sends_left;
    for (int p : flow.send_then_piece[m])
      if (--piece_waits[std::size_t(p)] == 0) ready_pieces.push_back(p);
    if (next_out[m] >= 0 && --send_waits[std::size_t(next_out[m])] == 0) ready_sends.push_back(next_out[m]);
  };
  std::vector<std::vector<piece_view>> parsed(n_in);
  auto apply_piece = [&](std::size_t p) {
    const dsh::detail::flow_piece& fp = flow.pieces[p];
    const task& tk = s.tasks[std::size_t(fp.task)];
    attempt(failure, me, "exchange", [&] {  // a corrupt run is the sender's
      composite_piece<Accum, Wire, Blend>(buffer.view(), parsed[std::size_t(fp.message)][std::size_t(fp.piece)],
                                          tk.src_in_front);
    }, tk.src);
    --pieces_left;
    for (int m : flow.piece_then_send[p])
      if (--send_waits[std::size_t(m)] == 0) ready_sends.push_back(m);
    for (int q : flow.piece_then_piece[p])
      if (--piece_waits[std::size_t(q)] == 0) ready_pieces.push_back(q);
  };
  // With wire_in_stage_order, a ready send of stage k may go when every
  // send of an earlier stage has been posted (first_unposted is in stage k)
  // and has left (waited for when the stage changes).
  std::size_t first_unposted = 0;
  int posting_stage = n_out ? flow.out[0].stage : 0;
  auto may_post = [&](int m, bool block) {
    if (!o.wire_in_stage_order) return true;
    while (first_unposted < n_out && posted[first_unposted]) ++first_unposted;
    const int stage = flow.out[std::size_t(m)].stage;
    if (first_unposted < n_out && flow.out[first_unposted].stage < stage) return false;
    if (stage == posting_stage) return true;
    // Ready pieces go first; then the earlier sends are waited for (no
    // MPI_Test polling: under SimGrid each test costs simulated time).
    if (!block) return false;
    out.wait();
    posting_stage = stage;
    return true;
  };
  // Posts the latest ready send that may go now (waiting for the wire if
  // `wait`); false if none may.
  auto post_one = [&](bool wait) {
    for (std::size_t i = ready_sends.size(); i-- > 0;)
      if (may_post(ready_sends[i], wait)) {
        const int m = ready_sends[i];
        ready_sends.erase(ready_sends.begin() + std::ptrdiff_t(i));
        post_send(std::size_t(m));
        return true;
      }
    return false;
  };
  // Sends first (a peer waits for them), then pieces, until nothing is ready;
  // a send held back only by its rank's earlier sends still on the wire is
  // waited for when nothing else is ready. After a failure every send left
  // goes out empty, in order.
  auto run_ready = [&] {
    while (!failure.any() && (!ready_sends.empty() || !ready_pieces.empty())) {
      if (post_one(false)) continue;
      if (!ready_pieces.empty()) {
        const int p = ready_pieces.back();
        ready_pieces.pop_back();
        apply_piece(std::size_t(p));
        continue;
      }
      // Only held-back sends: wait for the wire if one of them is next in stage order.
      if (!post_one(true)) break;  // they wait for pieces still to arrive
    }
    if (failure.any())
      for (std::size_t m = 0; m < n_out; ++m)
        if (!posted[m]) post_send(m);
  };
  std::vector<std::size_t> chained;  // receives to post once wait_some returns
  auto arrive = [&](std::size_t slot, std::size_t bytes) {
    const std::size_t m = std::size_t(in_of_slot[slot]);
    if (!o.wire_in_stage_order && next_in[m] >= 0) chained.push_back(std::size_t(next_in[m]));
    if (o.wire_in_stage_order && ++in_arrived == next_stage_in) chained.push_back(next_stage_in);  // the next stage
    if (bytes == 0) {  // the sender failed
      failure.peer = true;
      return;
    }
    t.note_received(detail::pixels_of(in_regions[m]), std::int64_t(bytes));
    attempt(failure, me, "exchange", [&] {
      parsed[m] = parse_message<Wire>(std::span<const std::byte>(ws.in[m].data(), bytes), in_regions[m], flow.in[m].peer);
      for (int p : pieces_of[m])
        if (--piece_waits[std::size_t(p)] == 0) ready_pieces.push_back(p);
    });
  };
  run_ready();
  while (in.wait_some(arrive)) {
    for (std::size_t m : chained)
      if (!o.wire_in_stage_order) post_receive(m);
      else post_next_stage();
    chained.clear();
    run_ready();
  }
  if (!failure.any() && (pieces_left != 0 || sends_left != 0)) {
    failure.own = error(me, "exchange", "", "internal: the dataflow stalled with pieces or sends left");
    run_ready();  // the sends left go out empty, so no peer waits for them
  }
  out.wait();
  return t;
}

// Collective: this rank's part of running s (as above), with errors made
// collective: a failure on any rank — out of memory for its message buffers,
// a message that does not parse — is thrown as the same dsh::error on every
// rank (two one-int MPI_Allreduce per call: before the first message and
// after the last). Returns this rank's traffic.
template <pixel_format Wire, pixel_format Accum, blend_policy Blend = over_blend>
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
