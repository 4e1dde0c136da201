// dsh/mpi/communicator.hpp — the communicator dsh's MPI layer works on.
#pragma once

#include <mpi.h>

#include <string>

#include "dsh/error.hpp"
#include "dsh/mpi/error.hpp"

namespace dsh::mpi::detail {

// A communicator that returns errors instead of aborting: a duplicate of the
// caller's (isolated tags and error handler), or — when duplicating is too
// expensive, as MPI_Comm_dup is under SimGrid at 1024 ranks (~38 s of real
// time each) — the caller's own, whose error handler is restored on destruction.
class owned_comm {
 public:
  explicit owned_comm(MPI_Comm parent, bool duplicate = true) : owned_(duplicate) {
    agree_on_duplicate(parent, duplicate);
    if (duplicate) {
      check(MPI_Comm_dup(parent, &comm_), "MPI_Comm_dup");
    } else {
      comm_ = parent;
      check(MPI_Comm_get_errhandler(comm_, &saved_), "MPI_Comm_get_errhandler");
    }
    check(MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
    check(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
    check(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
  }
  owned_comm(const owned_comm&) = delete;
  owned_comm& operator=(const owned_comm&) = delete;
  ~owned_comm() {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (finalized || comm_ == MPI_COMM_NULL) return;
    if (owned_) {
      MPI_Comm_free(&comm_);
    } else if (saved_ != MPI_ERRHANDLER_NULL) {
      MPI_Comm_set_errhandler(comm_, saved_);
      MPI_Errhandler_free(&saved_);
    }
  }
  [[nodiscard]] MPI_Comm get() const noexcept { return comm_; }
  [[nodiscard]] int rank() const noexcept { return rank_; }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] bool duplicated() const noexcept { return owned_; }  // a duplicate of the caller's, or its own

 private:
  // MPI_Comm_dup is collective: a rank that duplicates while another does not
  // would wait for ever. One MPI_Allreduce on the parent first makes a
  // differing choice the same dsh::error on every rank, naming the lowest
  // rank whose choice differs from rank 0's.
  static void agree_on_duplicate(MPI_Comm parent, bool duplicate) {
    int choice[2] = {duplicate ? 1 : 0, duplicate ? 0 : 1}, all[2] = {0, 0};
    check(MPI_Allreduce(choice, all, 2, MPI_INT, MPI_MIN, parent), "MPI_Allreduce");
    if (all[0] == 1 || all[1] == 1) return;  // every rank duplicates, or none does
    int me = 0, n = 1, first = duplicate ? 1 : 0;
    check(MPI_Comm_rank(parent, &me), "MPI_Comm_rank");
    check(MPI_Comm_size(parent, &n), "MPI_Comm_size");
    check(MPI_Bcast(&first, 1, MPI_INT, 0, parent), "MPI_Bcast");
    int mine = (duplicate ? 1 : 0) != first ? me : n, lowest = n;
    check(MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, parent), "MPI_Allreduce");
    auto text = [](int v) { return std::string(v ? "true" : "false"); };
    throw error(lowest, "options.duplicate_communicator", text(1 - first),
                "differs from rank 0's " + text(first) + " (every rank must make the same choice: MPI_Comm_dup is collective)");
  }

  MPI_Comm comm_ = MPI_COMM_NULL;
  bool owned_ = true;
  MPI_Errhandler saved_ = MPI_ERRHANDLER_NULL;
  int rank_ = 0, size_ = 1;
};

}  // namespace dsh::mpi::detail
