// dsh/mpi/agreement.hpp — every rank throws the same error, or none does.
//
// A rank that finds bad input holds its dsh::error back; the ranks then learn
// who failed from a collective they make anyway (the frame records) or from
// one MPI_Allreduce (agree), and the first failing rank's error is
// broadcast, so every rank throws the same text and nobody waits for a
// message that will never come.
#pragma once

#include <mpi.h>

#include <optional>
#include <string>

#include "dsh/error.hpp"
#include "dsh/mpi/error.hpp"

namespace dsh::mpi {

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

// Runs fn(); a dsh::error or std::bad_alloc it throws on any rank becomes the
// same error on every rank (collective, one MPI_Allreduce).
template <class Fn>
void agree_on(MPI_Comm comm, int me, const char* step, Fn&& fn) {
  std::optional<error> local;
  try {
    fn();
  } catch (const error& e) {
    local = error(e.rank() >= 0 ? e.rank() : me, e.field(), e.value(), e.problem());
  } catch (const std::bad_alloc&) {
    local = error(me, step, "", "out of memory");
  }
  agree(comm, local);
}

}  // namespace dsh::mpi
