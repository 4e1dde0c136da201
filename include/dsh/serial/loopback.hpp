// dsh/serial/loopback.hpp — the executor's transport inside one process:
// n ranks' messages matched as MPI matches them (per source and tag, in
// posting order) and copied from the sender's message buffer into the
// receive buffer. Sends leave at once (the sender's buffer stays untouched
// until the run ends), so nothing ever blocks; completed receives wait in a
// list per rank until the driver reports them to that rank's executor
// (dsh/serial/execute.hpp), in whatever order it chooses.
#pragma once

#include <cstddef>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "dsh/error.hpp"

namespace dsh::serial {

class loopback {
 public:
  explicit loopback(int ranks) : ranks_(static_cast<std::size_t>(ranks)) {}

  // Rank me's end, an exchange_transport (dsh/executor.hpp).
  class endpoint {
   public:
    endpoint(loopback& net, int me) : net_(&net), me_(me) {}
    void post_receive(std::byte* data, std::size_t capacity, int src, int tag) {
      net_->post_receive(me_, data, capacity, src, tag);
    }
    void post_send(const std::byte* data, std::size_t bytes, int dst, int tag) {
      net_->post_send(me_, data, bytes, dst, tag);
    }
    void wait_sends() noexcept {}

   private:
    loopback* net_;
    int me_;
  };

  // Rank q's receives completed and not yet reported: (slot, bytes).
  [[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>>& completed(int q) {
    return ranks_[std::size_t(q)].completed;
  }
  // Whether any receive or send is still unmatched anywhere.
  [[nodiscard]] bool unmatched() const noexcept {
    for (const rank_queues& r : ranks_)
      if (!r.posted.empty() || !r.unmatched.empty()) return true;
    return false;
  }

 private:
  struct receive {
    std::byte* data;
    std::size_t capacity;
    int src, tag;
    std::size_t slot;
  };
  struct send {
    const std::byte* data;
    std::size_t bytes;
    int src, tag;
  };
  struct rank_queues {
    std::vector<receive> posted;   // receives not yet matched, in posting order
    std::vector<send> unmatched;   // sends to this rank not yet matched, in posting order
    std::size_t slots = 0;         // receives posted so far
    std::vector<std::pair<std::size_t, std::size_t>> completed;
  };

  static void deliver(rank_queues& dst, const receive& r, const send& s) {
    if (s.bytes > r.capacity)
      throw error(s.src, "message", std::to_string(s.bytes) + " bytes",
                  "longer than the " + std::to_string(r.capacity) + " bytes its receiver posted for it");
    if (s.bytes != 0) std::memcpy(r.data, s.data, s.bytes);
    dst.completed.emplace_back(r.slot, s.bytes);
  }
  void post_receive(int me, std::byte* data, std::size_t capacity, int src, int tag) {
    rank_queues& q = ranks_[std::size_t(me)];
    const receive r{data, capacity, src, tag, q.slots++};
    for (auto it = q.unmatched.begin(); it != q.unmatched.end(); ++it)
      if (it->src == src && it->tag == tag) {
        const send s = *it;
        q.unmatched.erase(it);
        deliver(q, r, s);
        return;
      }
    q.posted.push_back(r);
  }
  void post_send(int me, const std::byte* data, std::size_t bytes, int dst, int tag) {
    rank_queues& q = ranks_[std::size_t(dst)];
    const send s{data, bytes, me, tag};
    for (auto it = q.posted.begin(); it != q.posted.end(); ++it)
      if (it->src == me && it->tag == tag) {
        const receive r = *it;
        q.posted.erase(it);
        deliver(q, r, s);
        return;
      }
    q.unmatched.push_back(s);
  }

  std::vector<rank_queues> ranks_;
};

}  // namespace dsh::serial
