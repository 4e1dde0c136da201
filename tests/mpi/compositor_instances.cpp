// The MPI compositor's frame for the built-in partial formats, compiled once
// for this program: test_frames.cpp is built with DSH_EXTERN_COMPOSITOR and
// only calls it (dsh/mpi/compositor.hpp, at its end).
#include "dsh/mpi/compositor_instances.hpp"
