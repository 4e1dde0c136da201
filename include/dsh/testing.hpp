// dsh/testing.hpp — property-based testing of compositors, for dsh's own tests
// and anyone else's (target dsh::testing: rapidcheck and GLM;
// find_package(dsh COMPONENTS testing)). The MPI property is in
// dsh/testing/mpi.hpp (needs <mpi.h>: link MPI too).
#pragma once

#include "dsh/testing/check_compositor.hpp"
#include "dsh/testing/check_planner.hpp"
#include "dsh/testing/generators.hpp"
#include "dsh/testing/reference.hpp"
