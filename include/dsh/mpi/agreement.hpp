// dsh/mpi/agreement.hpp — every rank throws the same error, or none does.
//
// A rank that finds bad input holds its dsh::error back; the ranks then learn
// who failed from a collective they make anyway (the frame records, the
// frame statistics) or from one MPI_Allreduce (agree), and the first failing
// rank's error is broadcast, so every rank throws the same text and nobody
// waits for a message that will never come. Inside the exchange and the
// gather a failed rank keeps its part of the schedule going (held_failure):
// it still receives what it is sent and sends empty messages in place of its
// own, so every rank reaches the next collective.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <exception>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/mpi/error.hpp"

namespace dsh::mpi {

// What a rank holds back while a collective step runs on: its own first
// error, and whether a peer told it (with an empty message) that it failed.
struct held_failure {
  std::optional<error> own;
  bool peer = false;
  [[nodiscard]] bool any() const noexcept { return own.has_value() || peer; }
};

namespace detail {
// The exception being handled, as rank me's error: out of memory or another
// std::exception names me and the step (and bytes, when known); a dsh::error
// without a rank gets `blame` (-1: it is about no rank).
inline error current_error(int me, const char* step, std::size_t bytes = 0, int blame = -2) {
  try {
    throw;
  } catch (const mpi_error&) {
    throw;  // MPI itself failed: not something the other ranks can be told through MPI
  } catch (const error& e) {
    return error(e.rank() >= 0 ? e.rank() : blame == -2 ? me : blame, e.field(), e.value(), e.problem());
  } catch (const std::bad_alloc&) {
    return error(me, step, bytes ? std::to_string(bytes) + " bytes" : std::string(), "out of memory");
  } catch (const std::exception& e) {
    return error(me, step, "", e.what());
  }
}
}  // namespace detail

// Runs fn() unless this rank already failed; a dsh::error, std::bad_alloc or
// other std::exception it throws is held in f (a dsh::error without a rank
// is blamed on `blame`, by default me). MPI failures (dsh::mpi::mpi_error)
// propagate.
template <class Fn>
void attempt(held_failure& f, int me, const char* step, Fn&& fn, int blame = -2) {
  if (f.any()) return;
  try {
    fn();
  } catch (...) {
    f.own = detail::current_error(me, step, 0, blame);
  }
}

// Collective: rank `offender`'s error (it must hold one) thrown on every rank.
[[noreturn]] inline void throw_everywhere(MPI_Comm comm, int offender, const std::optional<error>& local) {
  int me = 0;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  std::string parts[4];
  if (me == offender && local) parts[0] = std::to_string(local->rank()), parts[1] = local->field(),
                               parts[2] = local->value(), parts[3] = local->problem();
  for (std::string& p : parts) {
    int length = int(p.size());
    detail::check(MPI_Bcast(&length, 1, MPI_INT, offender, comm), "MPI_Bcast");
    p.resize(std::size_t(length));
    detail::check(MPI_Bcast(p.data(), length, MPI_CHAR, offender, comm), "MPI_Bcast");
  }
  throw error(parts[0].empty() ? offender : std::stoi(parts[0]), parts[1], parts[2], parts[3]);
}

// Collective, every rank with the same `failed` (the ranks holding an error,
// ascending, not empty): the first one's error thrown on every rank, its
// problem followed by the other failed ranks' messages ("; also rank 3:
// pixel (5,2).a = nan: not a finite number"), the first `listed` of them.
[[noreturn]] inline void throw_every_failure(MPI_Comm comm, const std::vector<int>& failed,
                                             const std::optional<error>& local, std::size_t listed = 8) {
  if (failed.size() == 1) throw_everywhere(comm, failed[0], local);
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const bool mine = local && me != failed[0] && std::binary_search(failed.begin(), failed.end(), me);
  const std::string text = mine ? std::string(local->what()) : std::string();
  int length = int(text.size());
  std::vector<int> lengths(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  detail::check(MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, comm), "MPI_Allgather");
  int total = 0;
  for (int q = 0; q < n; ++q) {
    displs[std::size_t(q)] = total;
    total += lengths[std::size_t(q)];
  }
  std::string all(static_cast<std::size_t>(total), '\0');
  detail::check(MPI_Allgatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), displs.data(), MPI_CHAR, comm),
                "MPI_Allgatherv");
  try {
    throw_everywhere(comm, failed[0], local);
  } catch (const error& e) {
    // The others' messages, each once (an error every rank shares, such as
    // bad options, is the first's already).
    const std::string first = e.what();
    std::vector<std::string> others;
    for (std::size_t i = 1; i < failed.size(); ++i) {
      const int q = failed[i];
      std::string m = all.substr(std::size_t(displs[std::size_t(q)]), std::size_t(lengths[std::size_t(q)]));
      if (m != first && std::find(others.begin(), others.end(), m) == others.end()) others.push_back(std::move(m));
    }
    std::string also;
    for (std::size_t i = 0; i < others.size() && i < listed; ++i) also += "; also " + others[i];
    if (others.size() > listed) also += "; and " + std::to_string(others.size() - listed) + " more";
    throw error(e.rank(), e.field(), e.value(), e.problem() + also);
  }
}

// Collective: after a step that may fail on some ranks only (e.g. an
// allocation), one MPI_Allreduce; if any rank failed, the lowest such rank's
// error is thrown everywhere. Returns normally on every rank otherwise.
inline void agree(MPI_Comm comm, const std::optional<error>& local) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  int mine = local ? me : n, first = n;
  detail::check(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm), "MPI_Allreduce");
  if (first < n) throw_everywhere(comm, first, local);
}

// Runs fn(); a dsh::error, std::bad_alloc or other std::exception it throws
// on any rank becomes the same error on every rank (collective, one
// MPI_Allreduce).
template <class Fn>
void agree_on(MPI_Comm comm, int me, const char* step, Fn&& fn) {
  held_failure f;
  attempt(f, me, step, fn);
  agree(comm, f.own);
}

// Allocations whose size every rank computes alike (metadata of all ranks):
// from this many bytes on they are agreed on (one MPI_Allreduce, the same
// decision on every rank); smaller ones are assumed to succeed.
inline constexpr std::size_t agreed_allocation_bytes = std::size_t(16) << 20;

template <class Fn>
void allocate_agreed(MPI_Comm comm, int me, std::size_t bytes, const char* step, Fn&& fn) {
  if (bytes < agreed_allocation_bytes) {
    fn();
    return;
  }
  agree_on(comm, me, step, fn);
}

}  // namespace dsh::mpi
