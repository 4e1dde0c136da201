// dsh/mpi/error.hpp — MPI failures as exceptions.
//
// dsh's MPI layer runs on a duplicate of the caller's communicator with
// MPI_ERRORS_RETURN (dsh/mpi/communicator.hpp), so a failing MPI call
// surfaces as dsh::mpi::mpi_error carrying the MPI error string instead of
// aborting the job.
#pragma once

#include <mpi.h>

#include <string>

#include "dsh/error.hpp"

namespace dsh::mpi {

class mpi_error : public error {
 public:
  mpi_error(const std::string& call, int code) : error(call + " failed: " + describe(code)), code_(code) {}
  [[nodiscard]] int code() const noexcept { return code_; }

  static std::string describe(int code) {
    char text[MPI_MAX_ERROR_STRING];
    int length = 0;
    if (MPI_Error_string(code, text, &length) != MPI_SUCCESS) return "MPI error " + std::to_string(code);
    return std::string(text, std::size_t(length)) + " (MPI error " + std::to_string(code) + ")";
  }

 private:
  int code_ = 0;
};

namespace detail {

inline void check(int code, const char* call) {
  if (code != MPI_SUCCESS) throw mpi_error(call, code);
}

}  // namespace detail
}  // namespace dsh::mpi
