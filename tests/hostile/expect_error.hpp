// tests/hostile/expect_error.hpp — the dsh::error a callable throws, for the
// Catch2 tests of the hostile suite.
#pragma once

#include <catch2/catch.hpp>

#include "dsh/error.hpp"

namespace dsh_hostile {

// The dsh::error f throws (fails the test if it throws nothing or something else).
template <class F>
dsh::error error_from(F&& f) {
  try {
    f();
  } catch (const dsh::error& e) {
    return e;
  }
  FAIL("expected a dsh::error");
  return dsh::error("unreachable");
}

}  // namespace dsh_hostile
