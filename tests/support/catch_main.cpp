// The Catch2 v2 main for dsh's test executables.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
