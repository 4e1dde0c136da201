// dsh/mpi/exchange.hpp — runs any schedule over an MPI communicator.
//
// Per stage, each rank builds one message per (me, dst) pair holding all of
// that pair's regions (dsh/wire.hpp), posts every receive and send
// non-blocking, and composites messages as they arrive (MPI_Waitsome), so
// communication and compositing overlap. Pieces that cover the same pixels
// are applied in the schedule's canonical order whatever the arrival order,
// which makes the result bitwise identical to the in-process engine's
// (dsh/serial/execute.hpp) for the same schedule, options and blend policy.
// A message of any size goes through, in chunks above the options' limit
// (dsh/mpi/chunked.hpp). A rank that fails inside the exchange (a message
// that does not parse, a dsh::error of the blend policy's input) keeps the
// schedule going: it receives everything it is sent, sends empty messages
// instead of its own and composites no more; the ranks then agree on the
// failure (dsh/mpi/agreement.hpp), so every rank throws the same error.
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
  int tag_base = 7000;                                  // tags tag_base + stage % 16000
  std::size_t max_message_bytes = default_max_message_bytes;  // larger messages go in chunks of this size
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

inline std::int64_t pixels_of(std::span<const rect> regions) {
  std::int64_t pixels = 0;
  for (const rect& r : regions) pixels += r.area();
  return pixels;
}
}  // namespace detail

// Sizes ws for this rank's part of s in wire format Wire, every receive and
// send buffer of every stage: after it, the exchange allocates no message
// buffer, so running out of memory can happen here, where the ranks agree
// on it (the compositor together with its working buffer), not halfway.
template <pixel_format Wire>
void reserve_exchange(exchange_workspace& ws, const layout& l, const schedule& s, int me) {
  std::vector<std::size_t> in, out;
  auto grow = [](std::vector<std::size_t>& v, std::size_t slot, std::size_t bytes) {
    if (v.size() <= slot) v.resize(slot + 1, 0);
    v[slot] = std::max(v[slot], bytes);
  };
  for (const dsh::detail::stage_plan& st : dsh::detail::plan_execution(s, l.order).stages) {
    std::size_t receive = 0, send = 0;
    for (const dsh::detail::message_plan& mp : st.messages) {
      if (mp.dst != me && mp.src != me) continue;
      const std::vector<rect> regions = dsh::detail::message_regions(s, mp);
      if (mp.dst == me) grow(in, receive++, max_message_bytes<Wire>(regions));
      if (mp.src == me) grow(out, send++, detail::message_capacity<Wire>(regions));
    }
  }
  if (ws.in.size() < in.size()) ws.in.resize(in.size());
  if (ws.out.size() < out.size()) ws.out.resize(out.size());
  for (std::size_t i = 0; i < in.size(); ++i) ws.in[i].reserve(in[i]);
  for (std::size_t i = 0; i < out.size(); ++i) ws.out[i].reserve(out[i]);
}

// This rank's part of running s, holding its failures in `failure` instead
// of throwing them: `buffer` is its working buffer (it must cover
// buffer_hulls(l, s)[rank]; with `source`, only the regions of plan_fill
// need be filled) and ws must be reserved for s (reserve_exchange). Every
// rank of comm calls this with the same layout, schedule and options; the
// caller must then agree on the failures (the compositor does so in its
// frame statistics). Returns this rank's traffic.
template <pixel_format Wire, pixel_format Accum, blend_policy Blend = over_blend>
traffic exchange(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer, const exchange_options& o,
                 exchange_workspace& ws, const partial_source<Accum>* source, held_failure& failure) {
  const fill_plan* fill = source ? source->fill : nullptr;
  const image_view<const Accum> partial = source ? source->partial : image_view<const Accum>{};
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  const dsh::detail::execution_plan plan = dsh::detail::plan_execution(s, l.order);
  traffic t;
  std::vector<Wire> scratch;
  const dsh::detail::flush_guard no_subnormals;  // as the in-process engine does
  for (const dsh::detail::stage_plan& st : plan.stages) {
    std::vector<int> sends, receives;
    for (std::size_t m = 0; m < st.messages.size(); ++m) {
      if (st.messages[m].src == me) sends.push_back(int(m));
      if (st.messages[m].dst == me) receives.push_back(int(m));
    }
    if (sends.empty() && receives.empty()) continue;
    const int tag = o.tag_base + st.stage % 16000;

    // Receives first, each bounded by the raw size of its regions.
    if (ws.in.size() < receives.size()) ws.in.resize(receives.size());
    std::vector<std::vector<rect>> in_regions(receives.size());
    chunked_receives in(comm, tag, o.max_message_bytes);
    for (std::size_t i = 0; i < receives.size(); ++i) {
      const dsh::detail::message_plan& mp = st.messages[std::size_t(receives[i])];
      in_regions[i] = dsh::detail::message_regions(s, mp);
      const std::size_t bytes = max_message_bytes<Wire>(in_regions[i]);
      ws.in[i].resize(bytes);  // within what reserve_exchange reserved
      in.post(ws.in[i].data(), bytes, mp.src);
    }
    // Sends: built from the buffer as it is at the start of the stage; empty
    // once this rank has failed.
    if (ws.out.size() < sends.size()) ws.out.resize(sends.size());
    chunked_sends out(comm, tag, o.max_message_bytes);
    for (std::size_t i = 0; i < sends.size(); ++i) {
      const dsh::detail::message_plan& mp = st.messages[std::size_t(sends[i])];
      byte_buffer& msg = ws.out[i];
      attempt(failure, me, "exchange", [&] {
        const std::vector<rect> regions = dsh::detail::message_regions(s, mp);
        if (fill != nullptr) {
          build_message<Wire, Accum, Blend>(msg, buffer.const_view(), partial, regions,
                                            dsh::detail::message_flags(mp, fill->from_partial), o.encoding, scratch);
        } else {
          build_message<Wire, Accum, Blend>(msg, buffer.const_view(), regions, o.encoding, scratch);
        }
        t.note_sent(detail::pixels_of(regions), std::int64_t(msg.size()));
      });
      if (failure.any()) {
        out.post(nullptr, 0, mp.dst);
      } else {
        out.post(msg.data(), msg.size(), mp.dst);
      }
    }

    // This rank's pieces in canonical order; a piece waits for the earlier
    // pieces it overlaps (same tile), never for unrelated ones.
    std::vector<int> order;
    for (int task_index : st.receives)
      if (s.tasks[std::size_t(task_index)].dst == me) order.push_back(task_index);
    std::vector<std::vector<int>> before(order.size());
    for (std::size_t j = 0; j < order.size(); ++j)
      for (std::size_t i = 0; i < j; ++i) {
        const task &a = s.tasks[std::size_t(order[i])], &b = s.tasks[std::size_t(order[j])];
        if (a.tile == b.tile && overlaps(a.region, b.region)) before[j].push_back(int(i));
      }
    std::vector<int> slot_of_message(st.messages.size(), -1);
    for (std::size_t i = 0; i < receives.size(); ++i) slot_of_message[std::size_t(receives[i])] = int(i);
    std::vector<std::vector<piece_view>> parsed(receives.size());
    std::vector<char> arrived(receives.size(), 0), applied(order.size(), 0);
    std::size_t remaining_pieces = order.size();
    auto progress = [&] {
      for (bool changed = true; changed && !failure.any();) {
        changed = false;
        for (std::size_t j = 0; j < order.size() && !failure.any(); ++j) {
          if (applied[j]) continue;
          const int ti = order[j];
          const int slot = slot_of_message[std::size_t(plan.message_of[std::size_t(ti)])];
          if (!arrived[std::size_t(slot)]) continue;
          bool ready = true;
          for (int i : before[j]) ready = ready && applied[std::size_t(i)];
          if (!ready) continue;
          const task& tk = s.tasks[std::size_t(ti)];
          attempt(failure, me, "exchange", [&] {  // a corrupt run is the sender's
            composite_piece<Accum, Wire, Blend>(buffer.view(),
                                                parsed[std::size_t(slot)][std::size_t(plan.piece_of[std::size_t(ti)])],
                                                tk.src_in_front);
          }, tk.src);
          applied[j] = 1;
          --remaining_pieces;
          changed = true;
        }
      }
    };
    auto arrive = [&](std::size_t slot, std::size_t bytes) {
      const dsh::detail::message_plan& mp = st.messages[std::size_t(receives[slot])];
      if (bytes == 0) {  // the sender failed
        failure.peer = true;
        return;
      }
      t.note_received(detail::pixels_of(in_regions[slot]), std::int64_t(bytes));
      attempt(failure, me, "exchange", [&] {
        parsed[slot] = parse_message<Wire>(std::span<const std::byte>(ws.in[slot].data(), bytes), in_regions[slot], mp.src);
        arrived[slot] = 1;
      });
    };
    while (in.wait_some(arrive)) progress();
    if (!failure.any() && remaining_pieces != 0)
      failure.own = error(me, "exchange", "", "internal: pieces left unapplied after all messages arrived");
    out.wait();
  }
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
