// dsh/mpi/all.hpp — umbrella header for the MPI layer (target dsh::mpi).
#pragma once

#include "dsh/dsh.hpp"
#include "dsh/mpi/compositor.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
