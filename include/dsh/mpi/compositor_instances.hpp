// dsh/mpi/compositor_instances.hpp — compiles the MPI compositor's frame for
// rgba32f, rgba16f and rgba8 partials (with over) in the one file of a
// program that includes it; the other files, built with
// DSH_EXTERN_COMPOSITOR defined, then only call it (dsh/mpi/compositor.hpp,
// at its end). Include it in exactly one file of the program.
#pragma once

#include "dsh/mpi/compositor.hpp"

namespace dsh::mpi {
DSH_DETAIL_COMPOSITOR_INSTANCES()
}  // namespace dsh::mpi
