// dsh/executor.hpp — the one executor: runs a rank's compiled exchange
// (dsh/program.hpp) on its working buffer over any transport.
//
// As a dataflow, not stage by stage: a send is built and posted as soon as
// every pixel it carries is final for its stage, and a received piece is
// composited as soon as its message is in and the sends and pieces before it
// on its pixels are done, in the order the schedule fixes per pixel
// (dsh::detail::plan_flow). Pieces that cover the same pixels are applied in
// the schedule's canonical order whatever the arrival order, so every
// transport and every arrival order gives the same bits. With
// wire_in_stage_order a rank's sends of stage k leave after its earlier ones
// have left and its receives of stage k are posted once its earlier ones are
// in (posting everything ahead made messages of several stages share links,
// docs/design.md), or all of them before it blocks waiting for its sends;
// otherwise every receive is posted first.
//
// The executor never blocks on its own except in Transport::wait_sends: the
// driver reports completed receives (arrived), then calls resume(). The MPI
// engine (dsh/mpi/exchange.hpp) drives one rank with MPI_Waitsome (MPI_Waitany
// under SimGrid); the
// in-process engine (dsh/serial/execute.hpp) drives every rank in one
// process over a loopback (dsh/serial/loopback.hpp), in any order.
//
// Transport: post_receive(data, capacity, peer, tag) (its slot is the number
// of receives posted before it in this run), post_send(data, bytes, peer,
// tag) (the bytes stay untouched until wait_sends), wait_sends().
// Failures: any(), attempt(fn, blame) (runs fn unless failed; holds or
// throws what it throws), peer_failed() (an empty message came), stalled().
// A rank that has failed keeps the schedule going: it sends empty messages
// in place of its own and composites no more.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/byte_buffer.hpp"
#include "dsh/encoding.hpp"
#include "dsh/image.hpp"
#include "dsh/program.hpp"
#include "dsh/receive.hpp"
#include "dsh/schedule.hpp"
#include "dsh/traffic.hpp"
#include "dsh/wire.hpp"

namespace dsh {

template <class T>
concept exchange_transport = requires(T& t, std::byte* d, const std::byte* c, std::size_t n, int i) {
  t.post_receive(d, n, i, i);
  t.post_send(c, n, i, i);
  t.wait_sends();
};

struct executor_options {
  dsh::encoding encoding = dsh::encoding::active_runs;  // the most a piece may use
  int tag_base = 7000;                                  // tags tag_base + stage mod tag_period
  int tag_period = exchange_tag_period;
  bool wire_in_stage_order = true;
};

template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend, exchange_transport Transport, class Failures>
class exchange_run {
 public:
  // One run of p (compiled for s in Wire) on `buffer`, with st reserved for
  // p (exchange_state::reserve). With `source`, the tasks its fill plan marks
  // are sent from the partial, not from the buffer.
  exchange_run(const exchange_program& p, exchange_state& st, const schedule& s, image_view<Accum> buffer,
               const partial_source<Accum>* source, const executor_options& o, Transport& transport, Failures& failures)
      : p_(p), st_(st), s_(s), buffer_(buffer), source_(source), o_(o), tr_(transport), failures_(failures),
        n_in_(p.flow.in.size()), n_out_(p.flow.out.size()), sends_left_(n_out_), pieces_left_(p.flow.pieces.size()) {
    if (st_.in.size() < n_in_) st_.in.resize(n_in_);
    if (st_.out.size() < n_out_) st_.out.resize(n_out_);
    if (st_.parsed.size() < n_in_) st_.parsed.resize(n_in_);
    st_.send_waits.assign(p.send_waits.begin(), p.send_waits.end());
    st_.piece_waits.assign(p.piece_waits.begin(), p.piece_waits.end());
    st_.ready_sends.assign(p.first_sends.begin(), p.first_sends.end());
    st_.ready_pieces.clear();
    st_.in_of_slot.clear();
    st_.in_posted.assign(n_in_, 0);
    st_.posted.assign(n_out_, 0);
    st_.chained.clear();
    posting_stage_ = n_out_ ? p.flow.out[0].stage : 0;
  }

  // Posts the first receives and runs what is ready.
  void start() {
    if (o_.wire_in_stage_order) {
      post_next_stage();
    } else {
      for (std::size_t m = 0; m < n_in_; ++m)
        if (p_.flow.in_after[m] < 0) post_receive(m);
    }
    run_ready();
  }

  // Receive `slot` completed with `bytes` (0: its sender failed).
  void arrived(std::size_t slot, std::size_t bytes) {
    const std::size_t m = std::size_t(st_.in_of_slot[slot]);
    if (!o_.wire_in_stage_order && p_.next_in[m] >= 0) st_.chained.push_back(std::size_t(p_.next_in[m]));
    if (o_.wire_in_stage_order && ++in_arrived_ == next_stage_in_) st_.chained.push_back(next_stage_in_);
    if (bytes == 0) {
      failures_.peer_failed();
      return;
    }
    traffic_.note_received(p_.in_pixels[m], std::int64_t(bytes));
    failures_.attempt([&] {
      parse_message_into<Wire>(st_.parsed[m], std::span<const std::byte>(st_.in[m].data(), bytes), p_.in_regions[m],
                               p_.flow.in[m].peer);
      for (int q : p_.pieces_of[m])
        if (--st_.piece_waits[std::size_t(q)] == 0) st_.ready_pieces.push_back(q);
    }, -2);
  }

  // After the arrivals the driver reported: posts the receives they freed
  // and runs what is ready.
  void resume() {
    for (const std::size_t m : st_.chained)
      if (!o_.wire_in_stage_order) post_receive(m);
      else post_next_stage();
    st_.chained.clear();
    run_ready();
  }

  // Everything sent and composited.
  [[nodiscard]] bool done() const noexcept { return sends_left_ == 0 && pieces_left_ == 0; }

  // When no receive is pending any more: a dataflow with work left has
  // stalled (an internal error; the sends left go out empty), then the
  // sends are waited for. Returns this rank's traffic.
  traffic finish() {
    if (!failures_.any() && !done()) {
      failures_.stalled();
      run_ready();
    }
    tr_.wait_sends();
    return traffic_;
  }

 private:
  [[nodiscard]] int tag_of(int stage) const noexcept {
    return o_.tag_base + ((stage % o_.tag_period) + o_.tag_period) % o_.tag_period;
  }

  void post_receive(std::size_t m) {
    if (st_.in_posted[m]) return;
    st_.in_posted[m] = 1;
    const std::size_t bytes = p_.in_bytes[m];
    st_.in[m].resize(bytes);  // within what exchange_state::reserve reserved
    st_.in_of_slot.push_back(int(m));
    tr_.post_receive(st_.in[m].data(), bytes, p_.flow.in[m].peer, tag_of(p_.flow.in[m].stage));
  }
  // With wire_in_stage_order, the receives of one stage at a time (flow.in
  // is in stage order): next_stage_in_ is the first not yet posted.
  void post_next_stage() {
    if (next_stage_in_ >= n_in_) return;
    const int stage = p_.flow.in[next_stage_in_].stage;
    for (; next_stage_in_ < n_in_ && p_.flow.in[next_stage_in_].stage == stage; ++next_stage_in_)
      post_receive(next_stage_in_);
  }

  // Builds send m from the buffer as it is now (its pixels are final for
  // its stage) and posts it; empty once this rank has failed.
  void post_send(std::size_t m) {
    const dsh::detail::flow_message& fm = p_.flow.out[m];
    byte_buffer& msg = st_.out[m];
    std::vector<Wire>& scratch = st_.template scratch<Wire>();
    if (!failures_.any())
      failures_.attempt([&] {
        const std::vector<rect>& regions = p_.out_regions[m];
        if (source_ != nullptr && source_->fill != nullptr) {
          st_.flags.clear();
          for (const int t : fm.tasks) st_.flags.push_back(source_->fill->from_partial[std::size_t(t)]);
          build_message<Wire, Accum, Blend>(msg, image_view<const Accum>(buffer_), source_->partial, regions, st_.flags,
                                            o_.encoding, scratch);
        } else {
          build_message<Wire, Accum, Blend>(msg, image_view<const Accum>(buffer_), regions, o_.encoding, scratch);
        }
        traffic_.note_sent(p_.out_pixels[m], std::int64_t(msg.size()));
      }, -2);
    if (failures_.any())
      tr_.post_send(nullptr, 0, fm.peer, tag_of(fm.stage));
    else
      tr_.post_send(msg.data(), msg.size(), fm.peer, tag_of(fm.stage));
    st_.posted[m] = 1;
    --sends_left_;
    for (int q : p_.flow.send_then_piece[m])
      if (--st_.piece_waits[std::size_t(q)] == 0) st_.ready_pieces.push_back(q);
    if (p_.next_out[m] >= 0 && --st_.send_waits[std::size_t(p_.next_out[m])] == 0) st_.ready_sends.push_back(p_.next_out[m]);
  }

  void apply_piece(std::size_t q) {
    const dsh::detail::flow_piece& fp = p_.flow.pieces[q];
    const task& tk = s_.tasks[std::size_t(fp.task)];
    failures_.attempt([&] {  // a corrupt run is the sender's
      composite_piece<Accum, Wire, Blend>(buffer_, st_.parsed[std::size_t(fp.message)][std::size_t(fp.piece)],
                                          tk.src_in_front);
    }, tk.src);
    --pieces_left_;
    for (int m : p_.flow.piece_then_send[q])
      if (--st_.send_waits[std::size_t(m)] == 0) st_.ready_sends.push_back(m);
    for (int r : p_.flow.piece_then_piece[q])
      if (--st_.piece_waits[std::size_t(r)] == 0) st_.ready_pieces.push_back(r);
  }

  // With wire_in_stage_order, a ready send of stage k may go when every
  // send of an earlier stage has been posted (first_unposted_ is in stage
  // k) and has left (waited for when the stage changes: no polling, which
  // costs simulated time under SimGrid).
  bool may_post(int m, bool block) {
    if (!o_.wire_in_stage_order) return true;
    while (first_unposted_ < n_out_ && st_.posted[first_unposted_]) ++first_unposted_;
    const int stage = p_.flow.out[std::size_t(m)].stage;
    if (first_unposted_ < n_out_ && p_.flow.out[first_unposted_].stage < stage) return false;
    if (stage == posting_stage_) return true;
    if (!block) return false;  // ready pieces go first
    // Every receive is posted before blocking. Blocked, this rank handles
    // no arrival, so it would post no later stage's receive; a peer blocked
    // on its own send to this rank then waits for ever, and so, through the
    // ranks waiting on that peer, may this rank (real MPI n = 4 hung so, its
    // sends large enough to wait for their receives). With every receive
    // posted, a blocked rank's peers can always complete their sends to it.
    while (next_stage_in_ < n_in_) post_next_stage();
    tr_.wait_sends();
    posting_stage_ = stage;
    return true;
  }
  // Posts the latest ready send that may go now (waiting for the wire if
  // `wait`); false if none may.
  bool post_one(bool wait) {
    std::vector<int>& ready = st_.ready_sends;
    for (std::size_t i = ready.size(); i-- > 0;)
      if (may_post(ready[i], wait)) {
        const int m = ready[i];
        ready.erase(ready.begin() + std::ptrdiff_t(i));
        post_send(std::size_t(m));
        return true;
      }
    return false;
  }
  // Sends first (a peer waits for them), then pieces, until nothing is
  // ready; a send held back only by this rank's earlier sends still on the
  // wire is waited for when nothing else is ready. After a failure every
  // send left goes out empty, in order.
  void run_ready() {
    while (!failures_.any() && (!st_.ready_sends.empty() || !st_.ready_pieces.empty())) {
      if (post_one(false)) continue;
      if (!st_.ready_pieces.empty()) {
        const int q = st_.ready_pieces.back();
        st_.ready_pieces.pop_back();
        apply_piece(std::size_t(q));
        continue;
      }
      if (!post_one(true)) break;  // they wait for pieces still to arrive
    }
    if (failures_.any())
      for (std::size_t m = 0; m < n_out_; ++m)
        if (!st_.posted[m]) post_send(m);
  }

  const exchange_program& p_;
  exchange_state& st_;
  const schedule& s_;
  image_view<Accum> buffer_;
  const partial_source<Accum>* source_;
  executor_options o_;
  Transport& tr_;
  Failures& failures_;
  std::size_t n_in_, n_out_;
  std::size_t sends_left_, pieces_left_;
  std::size_t next_stage_in_ = 0, in_arrived_ = 0, first_unposted_ = 0;
  int posting_stage_ = 0;
  traffic traffic_;
};

}  // namespace dsh
