// dsh/mpi/chunked.hpp — messages of any size, although MPI counts are ints.
//
// A message of b bytes below the chunk limit c goes as one MPI message, as it
// always did. A message of b >= c bytes goes as floor(b / c) chunks of
// exactly c bytes and one final chunk shorter than c (possibly empty): in all
// ceil((b + 1) / c) MPI messages with the same tag, which MPI's
// non-overtaking rule delivers in order. The receiver posts one chunk at a
// time and posts the next one while a chunk of exactly c bytes arrives. So
// both ends need only agree on c (an option every rank checks, see
// dsh/mpi/record.hpp) and the receiver's buffer bounds what it accepts.
// An empty message is how a rank that failed says so (dsh/mpi/agreement.hpp):
// every message dsh builds has at least a piece count.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstddef>
#include <string>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/mpi/error.hpp"

namespace dsh::mpi {

inline constexpr std::size_t default_max_message_bytes = std::size_t(1) << 30;  // 1 GiB
inline constexpr std::size_t min_max_message_bytes = 1024;  // below this, one message becomes thousands
inline constexpr std::size_t max_max_message_bytes = std::size_t(INT_MAX);

namespace detail {
inline void check_chunk_limit(std::size_t bytes) {
  if (bytes < min_max_message_bytes || bytes > max_max_message_bytes)
    throw error(-1, "max_message_bytes", std::to_string(bytes),
                "must be " + std::to_string(min_max_message_bytes) + ".." + std::to_string(max_max_message_bytes));
}
}  // namespace detail

// Sends (of an exchange or a gather): every chunk of a message is posted at
// once; wait() completes every message posted.
class chunked_sends {
 public:
  chunked_sends(MPI_Comm comm, int tag, std::size_t limit) { reset(comm, tag, limit); }
  // Unusable until reset(): for a workspace that keeps one from frame to frame.
  chunked_sends() = default;
  chunked_sends(const chunked_sends&) = delete;
  chunked_sends& operator=(const chunked_sends&) = delete;
  chunked_sends(chunked_sends&&) noexcept = default;
  chunked_sends& operator=(chunked_sends&&) noexcept = default;

  // Starts afresh (every message posted before must be waited for), keeping
  // the request list's allocation.
  void reset(MPI_Comm comm, int tag, std::size_t limit) {
    detail::check_chunk_limit(limit);
    comm_ = comm, tag_ = tag, limit_ = limit;
    requests_.clear();
    waited_ = 0;
  }
  // Room for this many single-chunk posts without allocating.
  void reserve(std::size_t posts) { requests_.reserve(posts); }

  // Posts bytes [data, data + bytes) to dst; the memory must stay untouched until wait().
  void post(const std::byte* data, std::size_t bytes, int dst) { post(data, bytes, dst, tag_); }
  // The same with a tag of its own: messages with different tags may be in
  // flight to one peer together (their chunks cannot mix).
  void post(const std::byte* data, std::size_t bytes, int dst, int tag) {
    std::size_t at = 0;
    for (;;) {
      const std::size_t take = std::min(limit_, bytes - at);
      requests_.emplace_back();
#if defined(DSH_MPI_SYNCHRONOUS_SENDS)
      // A test's build: every send completes only once its receive is
      // posted, as MPI allows of any send, so that no test passes by buffering.
      detail::check(MPI_Issend(data + at, int(take), MPI_BYTE, dst, tag, comm_, &requests_.back()), "MPI_Issend");
#else
      detail::check(MPI_Isend(data + at, int(take), MPI_BYTE, dst, tag, comm_, &requests_.back()), "MPI_Isend");
#endif
      at += take;
      if (take < limit_) return;  // the final chunk: shorter than the limit, possibly empty
    }
  }
  void wait() {
    const double t0 = MPI_Wtime();
    detail::check(MPI_Waitall(int(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
    waited_ += MPI_Wtime() - t0;
    requests_.clear();
  }
  // Seconds spent blocked in wait() since construction or reset().
  [[nodiscard]] double waited_seconds() const noexcept { return waited_; }
  // Whether every message posted so far has left (completed requests stay
  // as MPI_REQUEST_NULL until wait()); does not block.
  [[nodiscard]] bool test() {
    int done = 0;
    detail::check(MPI_Testall(int(requests_.size()), requests_.data(), &done, MPI_STATUSES_IGNORE), "MPI_Testall");
    return done != 0;
  }

 private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  int tag_ = 0;
  std::size_t limit_ = default_max_message_bytes;
  std::vector<MPI_Request> requests_;
  double waited_ = 0;
};

// Receives (of an exchange or a gather), each into a buffer that bounds
// it; completed messages are reported as they arrive (MPI_Waitsome, so
// compositing overlaps communication).
class chunked_receives {
 public:
  chunked_receives(MPI_Comm comm, int tag, std::size_t limit) { reset(comm, tag, limit); }
  // Unusable until reset(): for a workspace that keeps one from frame to frame.
  chunked_receives() = default;
  chunked_receives(const chunked_receives&) = delete;
  chunked_receives& operator=(const chunked_receives&) = delete;
  chunked_receives(chunked_receives&&) noexcept = default;
  chunked_receives& operator=(chunked_receives&&) noexcept = default;

  // Starts afresh (nothing may be pending), keeping the lists' allocations;
  // slots count from 0 again.
  void reset(MPI_Comm comm, int tag, std::size_t limit) {
    detail::check_chunk_limit(limit);
    comm_ = comm, tag_ = tag, limit_ = limit;
    slots_.clear();
    requests_.clear();
    pending_ = 0;
    waited_ = 0;
  }
  // Seconds spent blocked in MPI_Waitsome since construction or reset().
  [[nodiscard]] double waited_seconds() const noexcept { return waited_; }
  // Room for this many posts without allocating.
  void reserve(std::size_t posts) {
    slots_.reserve(posts);
    requests_.reserve(posts);
    indices_.reserve(posts);
    statuses_.reserve(posts);
  }

  // Posts the first chunk of a message from src into [data, data + capacity);
  // its slot is the number of posts before it.
  void post(std::byte* data, std::size_t capacity, int src) { post(data, capacity, src, tag_); }
  // The same with a tag of its own (one message per (src, tag) in flight).
  // Posting between calls of wait_some is allowed.
  void post(std::byte* data, std::size_t capacity, int src, int tag) {
    slots_.push_back(slot{data, capacity, 0, src, tag});
    requests_.emplace_back();
    ++pending_;
    post_chunk(slots_.size() - 1);
  }
  [[nodiscard]] std::size_t pending() const noexcept { return pending_; }

  // Blocks until at least one message is complete; calls done(slot, bytes)
  // for each. Returns false when no message is pending.
  template <class Done>
  bool wait_some(Done&& done) {
    if (pending_ == 0) return false;
    indices_.resize(requests_.size());
    statuses_.resize(requests_.size());
    for (bool finished_one = false; !finished_one;) {
      int completed = 0;
      const double t0 = MPI_Wtime();
#if defined(SMPI_H)
      // Under SimGrid (its <mpi.h> defines SMPI_H) one request at a time:
      // SimGrid 3.32's MPI_Waitsome waits for one request and then test()s
      // every other pending one, and each such test stays in the rank's list
      // of activities until the rank exits. The list grows by about k^2 / 2
      // entries a frame at a root waiting on k messages, every later
      // activity of that rank scans it, and the simulated compute (host CPU
      // time) and the host time of a long simulation grow frame by frame
      // (docs/benchmarks.md, "SimGrid's MPI_Waitsome leaks"). MPI_Waitany
      // neither tests nor leaks; real MPI keeps MPI_Waitsome.
      int index = MPI_UNDEFINED;
      detail::check(MPI_Waitany(int(requests_.size()), requests_.data(), &index, statuses_.data()), "MPI_Waitany");
      completed = index == MPI_UNDEFINED ? MPI_UNDEFINED : 1;
      if (index != MPI_UNDEFINED) indices_[0] = index;
#else
      detail::check(MPI_Waitsome(int(requests_.size()), requests_.data(), &completed, indices_.data(), statuses_.data()),
                    "MPI_Waitsome");
#endif
      waited_ += MPI_Wtime() - t0;
      if (completed == MPI_UNDEFINED) return false;
      for (int c = 0; c < completed; ++c) {
        const std::size_t i = std::size_t(indices_[std::size_t(c)]);
        int count = 0;
        detail::check(MPI_Get_count(&statuses_[std::size_t(c)], MPI_BYTE, &count), "MPI_Get_count");
        slot& s = slots_[i];
        s.received += std::size_t(count);
        if (std::size_t(count) == limit_) {
          post_chunk(i);  // a full chunk: more follow (at least an empty one)
          continue;
        }
        --pending_;
        finished_one = true;
        done(i, s.received);
      }
    }
    return true;
  }

 private:
  struct slot {
    std::byte* data;
    std::size_t capacity, received;
    int src, tag;
  };
  void post_chunk(std::size_t i) {
    slot& s = slots_[i];
    // Never more than the buffer holds: a longer message is an MPI error here
    // (MPI_ERR_TRUNCATE), never an overrun.
    const std::size_t room = s.capacity > s.received ? s.capacity - s.received : 0;
    detail::check(MPI_Irecv(s.data == nullptr ? nullptr : s.data + s.received, int(std::min(limit_, room)), MPI_BYTE, s.src,
                            s.tag, comm_, &requests_[i]),
                  "MPI_Irecv");
  }

  MPI_Comm comm_ = MPI_COMM_NULL;
  int tag_ = 0;
  std::size_t limit_ = default_max_message_bytes;
  std::vector<slot> slots_;
  std::vector<MPI_Request> requests_;
  std::vector<int> indices_;
  std::vector<MPI_Status> statuses_;
  std::size_t pending_ = 0;
  double waited_ = 0;
};

}  // namespace dsh::mpi
