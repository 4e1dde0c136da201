// dsh/testing/reference.hpp — is a compositor's image the composite it
// should be? Compares a result with the serial front-to-back composite of the
// same partials, computed in double precision, pixel by pixel, and describes
// the first pixel that differs by more than a tolerance as a person can act
// on it. Pure: no rapidcheck, no MPI (dsh/testing/check_compositor.hpp and
// dsh/testing/mpi.hpp build the properties on it).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/over.hpp"
#include "dsh/pixel.hpp"

namespace dsh::testing {

struct rgba64 {
  double r = 0, g = 0, b = 0, a = 0;
};

// Tolerance at a pixel with m contributors, on max_c |err_c| + |err_alpha|.
using tolerance_fn = std::function<double(int m)>;

// composite_error_bound for compositing in P and sending in P: the bound of
// round-to-nearest float arithmetic (or, for rgba8, of a rounding 8-bit
// blend). A truncating 8-bit blend or an FMA path needs its own.
template <pixel_format P>
[[nodiscard]] tolerance_fn default_tolerance() {
  return [](int m) { return composite_error_bound<P, P>(m); };
}

struct mismatch {
  int x = 0, y = 0;
  std::vector<int> contributors;        // ranks, front to back
  std::vector<rgba64> contributions;    // their pixels at (x, y)
  rgba64 expected{}, got{};
  double error = 0, tolerance = 0;
  std::string problem;                  // set instead when the result's shape is wrong
};

namespace detail {
inline std::string rgba_text(const rgba64& v) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "(%.9g, %.9g, %.9g, %.9g)", v.r, v.g, v.b, v.a);
  return buf;
}
}  // namespace detail

// The first pixel (row-major) where result differs from the front-to-back
// composite of partials by more than tolerance(m), or where result does not
// cover the screen; nothing when it agrees. partials[q] must cover rank q's
// rect; only the pixels inside the rect count (as in every dsh engine).
template <pixel_format P>
[[nodiscard]] std::optional<mismatch> compare_with_front_to_back(const layout& l, const std::vector<image<P>>& partials,
                                                                 const image<P>& result, const tolerance_fn& tolerance) {
  if (result.bounds() != l.screen()) {
    mismatch m;
    m.problem = "the result covers " + to_string(result.bounds()) + ", not the screen " + to_string(l.screen());
    return m;
  }
  const std::vector<int> ftb = front_to_back(l);
  for (int y = 0; y < l.height; ++y)
    for (int x = 0; x < l.width; ++x) {
      rgba64 acc;
      int count = 0;
      for (int q : ftb) {
        if (!l.rects[std::size_t(q)].contains(x, y)) continue;
        const rgba32f v = decode(partials[std::size_t(q)].const_view().at(x, y));
        const double t = 1 - acc.a;
        acc = {acc.r + t * v.r, acc.g + t * v.g, acc.b + t * v.b, acc.a + t * v.a};
        ++count;
      }
      const rgba32f g = decode(result.const_view().at(x, y));
      const double ea = std::abs(double(g.a) - acc.a);
      const double err = std::max({std::abs(double(g.r) - acc.r), std::abs(double(g.g) - acc.g), std::abs(double(g.b) - acc.b)}) + ea;
      // The reference's own rounding (double, m overs) is far below any float bound.
      const double tol = tolerance(count) + 1e-15 * (count + 1);
      if (err <= tol) continue;  // NaN fails here too
      mismatch m;
      m.x = x;
      m.y = y;
      for (int q : ftb)
        if (l.rects[std::size_t(q)].contains(x, y)) {
          const rgba32f v = decode(partials[std::size_t(q)].const_view().at(x, y));
          m.contributors.push_back(q);
          m.contributions.push_back({v.r, v.g, v.b, v.a});
        }
      m.expected = acc;
      m.got = {g.r, g.g, g.b, g.a};
      m.error = err;
      m.tolerance = tol;
      return m;
    }
  return std::nullopt;
}

// The layout as a person (and a test log) reads it: screen, and per rank its
// rect and visibility position.
[[nodiscard]] inline std::string layout_text(const layout& l) {
  std::string t = "screen " + std::to_string(l.width) + "x" + std::to_string(l.height) + ", " + std::to_string(l.size()) +
                  (l.size() == 1 ? " rank" : " ranks");
  const int shown = std::min(l.size(), 32);
  for (int q = 0; q < shown; ++q)
    t += "\n    rank " + std::to_string(q) + ": rect " + to_string(l.rects[std::size_t(q)]) + ", visibility position " +
         std::to_string(l.order[std::size_t(q)]);
  if (shown < l.size()) t += "\n    ... and " + std::to_string(l.size() - shown) + " more ranks";
  return t;
}

[[nodiscard]] inline std::string to_text(const mismatch& m, const layout& l) {
  std::string t = "layout: " + layout_text(l) + "\n";
  if (!m.problem.empty()) return t + m.problem + "\n";
  t += "pixel (" + std::to_string(m.x) + "," + std::to_string(m.y) + ") differs from the front-to-back composite\n";
  t += "  contributors front to back:";
  if (m.contributors.empty()) t += " none (the pixel must be transparent)";
  t += "\n";
  for (std::size_t i = 0; i < m.contributors.size(); ++i)
    t += "    " + std::to_string(i) + ": rank " + std::to_string(m.contributors[i]) + " " + detail::rgba_text(m.contributions[i]) + "\n";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.3g > tolerance %.3g", m.error, m.tolerance);
  t += "  expected " + detail::rgba_text(m.expected) + "\n  got      " + detail::rgba_text(m.got) + "\n  error (max colour + alpha) " + buf + "\n";
  return t;
}

}  // namespace dsh::testing
