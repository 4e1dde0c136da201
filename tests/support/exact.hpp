// tests/support/exact.hpp — exact and high-precision references for tests.
#pragma once

#include <gmpxx.h>

#include <cmath>
#include <cstdint>

#include "dsh/dsh.hpp"

namespace dsh_test {

// The exact value of a stored channel as a rational (v/255 for rgba8).
template <dsh::pixel_format P>
mpq_class exact_value(typename dsh::pixel_traits<P>::channel_type c) {
  if constexpr (std::is_same_v<P, dsh::rgba8>) {
    return mpq_class(int(c), 255);
  } else {
    mpq_class q(double(dsh::pixel_traits<P>::decode(c)));  // float/half values are exact doubles
    return q;
  }
}

template <dsh::pixel_format P>
long double exact_long(typename dsh::pixel_traits<P>::channel_type c) {
  if constexpr (std::is_same_v<P, dsh::rgba8>)
    return static_cast<long double>(c) / 255.0L;
  else
    return static_cast<long double>(dsh::pixel_traits<P>::decode(c));
}

struct long_pixel {
  long double r = 0, g = 0, b = 0, a = 0;
};

template <dsh::pixel_format P>
long_pixel exact_long(const P& p) {
  return {exact_long<P>(p.r), exact_long<P>(p.g), exact_long<P>(p.b), exact_long<P>(p.a)};
}

inline long_pixel over_long(const long_pixel& f, const long_pixel& b) {
  const long double t = 1.0L - f.a;
  return {f.r + t * b.r, f.g + t * b.g, f.b + t * b.b, f.a + t * b.a};
}

// max over colour channels of |err_c| + |err_a| (the norm the composite bound uses).
template <dsh::pixel_format P>
long double composite_norm_error(const P& computed, const long_pixel& exact) {
  const long_pixel c = exact_long(computed);
  const long double ea = std::fabs(c.a - exact.a);
  return std::max({std::fabs(c.r - exact.r) + ea, std::fabs(c.g - exact.g) + ea, std::fabs(c.b - exact.b) + ea});
}

}  // namespace dsh_test
