// dsh/dsh.hpp — umbrella header for the pure layer (no MPI, no GLM), for convenience.
// It never includes dsh/mpi/* (MPI) nor dsh/scene/* (GLM); include those explicitly.
#pragma once

#include "dsh/bounds.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/deliver.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/over.hpp"
#include "dsh/pixel.hpp"
#include "dsh/plan.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/serial/execute.hpp"
#include "dsh/serial/front_to_back.hpp"
#include "dsh/stats.hpp"
#include "dsh/svg.hpp"
#include "dsh/tiling.hpp"
#include "dsh/validate.hpp"
#include "dsh/validate_pixels.hpp"
#include "dsh/version.hpp"
#include "dsh/wire.hpp"
