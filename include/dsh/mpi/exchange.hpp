// dsh/mpi/exchange.hpp — runs any schedule over an MPI communicator.
//
// Per stage, each rank builds one message per (me, dst) pair holding all of
// that pair's regions (dsh/wire.hpp), posts every receive and send
// non-blocking, and composites messages as they arrive (MPI_Waitsome), so
// communication and compositing overlap. Pieces that cover the same pixels
// are applied in the schedule's canonical order whatever the arrival order,
// which makes the result bitwise identical to the in-process engine's
// (dsh/serial/execute.hpp) for the same schedule, options and blend policy.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/byte_buffer.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/encoding.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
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

// This rank's part of running s: `buffer` is its working buffer (it must
// cover buffer_hulls(l, s)[rank]; with `source`, only the regions of
// plan_fill need be filled); every rank of comm calls this with the same
// layout and schedule. Returns this rank's traffic.
template <pixel_format Wire, pixel_format Accum, blend_policy Blend = over_blend>
traffic exchange(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer,
                 const exchange_options& o = {}, exchange_workspace* workspace = nullptr,
                 const partial_source<Accum>* source = nullptr) {
  exchange_workspace local;
  exchange_workspace& ws = workspace ? *workspace : local;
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

    // Receives first, sized for the largest encoding.
    if (ws.in.size() < receives.size()) ws.in.resize(receives.size());
    std::vector<byte_buffer>& in = ws.in;
    std::vector<MPI_Request> in_req(receives.size(), MPI_REQUEST_NULL);
    for (std::size_t i = 0; i < receives.size(); ++i) {
      const dsh::detail::message_plan& mp = st.messages[std::size_t(receives[i])];
      const std::vector<rect> regions = dsh::detail::message_regions(s, mp);
      const std::size_t bytes = max_message_bytes<Wire>(regions);
      if (bytes > std::size_t(INT_MAX)) throw error(mp.src, "message", std::to_string(bytes) + " bytes", "larger than MPI's int count");
      in[i].resize(bytes);
      detail::check(MPI_Irecv(in[i].data(), int(bytes), MPI_BYTE, mp.src, tag, comm, &in_req[i]), "MPI_Irecv");
    }
    // Sends: built from the buffer as it is at the start of the stage.
    if (ws.out.size() < sends.size()) ws.out.resize(sends.size());
    std::vector<byte_buffer>& out = ws.out;
    std::vector<MPI_Request> out_req(sends.size(), MPI_REQUEST_NULL);
    for (std::size_t i = 0; i < sends.size(); ++i) {
      const dsh::detail::message_plan& mp = st.messages[std::size_t(sends[i])];
      const std::vector<rect> regions = dsh::detail::message_regions(s, mp);
      if (fill != nullptr) {
        build_message<Wire, Accum, Blend>(out[i], buffer.const_view(), partial, regions,
                                          dsh::detail::message_flags(mp, fill->from_partial), o.encoding, scratch);
      } else {
        build_message<Wire, Accum, Blend>(out[i], buffer.const_view(), regions, o.encoding, scratch);
      }
      if (out[i].size() > std::size_t(INT_MAX)) throw error(mp.dst, "message", std::to_string(out[i].size()) + " bytes", "larger than MPI's int count");
      std::int64_t pixels = 0;
      for (const rect& r : regions) pixels += r.area();
      t.note_sent(pixels, std::int64_t(out[i].size()));
      detail::check(MPI_Isend(out[i].data(), int(out[i].size()), MPI_BYTE, mp.dst, tag, comm, &out_req[i]), "MPI_Isend");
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
      for (bool changed = true; changed;) {
        changed = false;
        for (std::size_t j = 0; j < order.size(); ++j) {
          if (applied[j]) continue;
          const int ti = order[j];
          const int slot = slot_of_message[std::size_t(plan.message_of[std::size_t(ti)])];
          if (!arrived[std::size_t(slot)]) continue;
          bool ready = true;
          for (int i : before[j]) ready = ready && applied[std::size_t(i)];
          if (!ready) continue;
          const task& tk = s.tasks[std::size_t(ti)];
          composite_piece<Accum, Wire, Blend>(buffer.view(), parsed[std::size_t(slot)][std::size_t(plan.piece_of[std::size_t(ti)])],
                                       tk.src_in_front);
          applied[j] = 1;
          --remaining_pieces;
          changed = true;
        }
      }
    };
    std::vector<int> indices(receives.size());
    std::vector<MPI_Status> statuses(receives.size());
    for (std::size_t done = 0; done < receives.size();) {
      int completed = 0;
      detail::check(MPI_Waitsome(int(in_req.size()), in_req.data(), &completed, indices.data(), statuses.data()),
                    "MPI_Waitsome");
      if (completed == MPI_UNDEFINED) break;
      for (int c = 0; c < completed; ++c) {
        const std::size_t index = std::size_t(indices[std::size_t(c)]);
        int count = 0;
        detail::check(MPI_Get_count(&statuses[std::size_t(c)], MPI_BYTE, &count), "MPI_Get_count");
        const dsh::detail::message_plan& mp = st.messages[std::size_t(receives[index])];
        const std::vector<rect> regions = dsh::detail::message_regions(s, mp);
        in[index].resize(std::size_t(count));
        parsed[index] = parse_message<Wire>(std::span<const std::byte>(in[index]), regions, mp.src);
        arrived[index] = 1;
        std::int64_t pixels = 0;
        for (const rect& r : regions) pixels += r.area();
        t.note_received(pixels, count);
      }
      done += std::size_t(completed);
      progress();
    }
    if (remaining_pieces != 0) throw error("internal: pieces left unapplied after all messages arrived");
    detail::check(MPI_Waitall(int(out_req.size()), out_req.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  }
  return t;
}

}  // namespace dsh::mpi
