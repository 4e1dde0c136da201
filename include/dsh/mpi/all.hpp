// dsh/mpi/all.hpp — umbrella header for the MPI layer (target dsh::mpi).
#pragma once

#include "dsh/dsh.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/auto_tiles.hpp"
#include "dsh/mpi/calibration.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/mpi/communicator.hpp"
#include "dsh/mpi/compositor.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/frame_plan.hpp"
#include "dsh/mpi/frame_stats.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/mpi/tags.hpp"
