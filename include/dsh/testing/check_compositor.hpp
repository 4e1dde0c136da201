// dsh/testing/check_compositor.hpp — a rapidcheck property for anyone's
// in-process compositor: on generated layouts and partial images its result
// must equal the serial front-to-back composite within a tolerance.
//
//   bool ok = dsh::testing::check_compositor<dsh::rgba32f>(
//       "my compositor", [](const dsh::layout& l, const std::vector<dsh::image<dsh::rgba32f>>& partials) {
//         return my_composite(l, partials);  // a whole-screen dsh::image<rgba32f>
//       });
//
// The function gets a layout (random rects or a block grid seen by a random
// camera; empty ranks, odd n, 1x1 and one-pixel-high screens) and one partial
// per rank, exactly over the rank's rect, and returns the whole screen.
// rapidcheck runs it on RC_PARAMS' number of cases (default 100), shrinks a
// failure to a small layout and prints the seed, the shrunk layout, the first
// differing pixel, its contributors in visibility order and both values.
// Hard cases (docs/numerics.md): near-opaque and faint layers, subnormal
// alphas, exact zeros; with deep_stacks, also up to 10^4 layers on a few
// pixels (serial only: too many for an MPI run). check_compositor returns
// whether the property held (rapidcheck prints the report); RC_ASSERT-style
// use inside a test framework: call it and check the result.
#pragma once

#include <rapidcheck.h>

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "dsh/testing/generators.hpp"
#include "dsh/testing/reference.hpp"

namespace dsh::testing {

struct check_options {
  int max_ranks = 16;             // layouts of 1..max_ranks ranks
  int max_side = 48;              // screens of 1..max_side pixels per axis
  tolerance_fn tolerance{};       // empty: default_tolerance<P>()
  bool hard_cases = true;         // near-opaque, faint, subnormal, zeros (else mixed pixels only)
  bool deep_stacks = true;        // also, one case in 25, 100..10^4 ranks on a screen of a few pixels
  int max_deep_ranks = 10000;
};

// A layout of n ranks all covering a w x h screen (w, h <= 3): a deep stack.
inline rc::Gen<layout> gen_deep_stack(int max_ranks) {
  return rc::gen::exec([max_ranks] {
    layout l;
    l.width = *rc::gen::inRange(1, 4);
    l.height = *rc::gen::inRange(1, 3);
    const int n = *rc::gen::inRange(std::min(100, max_ranks), max_ranks + 1);
    l.order = *gen_order(n);
    l.rects.assign(std::size_t(n), l.screen());
    return l;
  });
}

// The case the properties draw: a layout and its partials.
template <pixel_format P>
struct compositor_case {
  layout l;
  pixels_kind kind = pixels_kind::mixed;
  std::vector<image<P>> partials;
};

template <pixel_format P>
void showValue(const compositor_case<P>& c, std::ostream& os) {
  os << "pixels " ;
  showValue(c.kind, os);
  os << ", ";
  if (c.l.size() <= 32) showValue(c.l, os);
  else os << "a stack of " << c.l.size() << " ranks on " << c.l.width << "x" << c.l.height;
}

template <pixel_format P>
rc::Gen<compositor_case<P>> gen_case(const check_options& o, int n_exact = 0) {
  return rc::gen::exec([o, n_exact] {
    compositor_case<P> c;
    // (24, not 0: rapidcheck shrinks towards 0, so a failure shrinks away from deep stacks.)
    const bool deep = n_exact == 0 && o.deep_stacks && *rc::gen::inRange(0, 25) == 24;
    c.l = deep ? *gen_deep_stack(o.max_deep_ranks) : *gen_any_layout(o.max_ranks, o.max_side, n_exact);
    c.kind = deep ? *rc::gen::element(pixels_kind::faint, pixels_kind::near_opaque)
                  : o.hard_cases ? *gen_pixels_kind() : pixels_kind::mixed;
    c.partials = *gen_partials<P>(c.l, c.kind);
    return c;
  });
}

// f(layout, partials) -> image<P> covering the screen.
template <pixel_format P, class F>
bool check_compositor(const std::string& description, F f, check_options o = {}) {
  const tolerance_fn tolerance = o.tolerance ? o.tolerance : default_tolerance<P>();
  return rc::check(description, [=] {
    const compositor_case<P> c = *gen_case<P>(o);
    RC_TAG(c.kind);
    const image<P> result = f(c.l, c.partials);
    if (const auto m = compare_with_front_to_back<P>(c.l, c.partials, result, tolerance)) RC_FAIL(to_text(*m, c.l));
  });
}

}  // namespace dsh::testing
