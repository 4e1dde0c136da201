// tests/support/generators.hpp — rapidcheck generators for dsh's types, in one
// place. Seeds: rapidcheck prints the seed of a failing case; rerun it with
//   RC_PARAMS="seed=<seed>" build/tests/dsh-property "<test name>"
// and raise the count with RC_PARAMS="max_success=1000".
#pragma once

#include <rapidcheck.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "dsh/dsh.hpp"
#include "dsh/scene.hpp"

namespace dsh_test {

// A rect inside a w x h screen, or (1 in 7) the empty rect.
inline rc::Gen<dsh::rect> gen_rect(int w, int h) {
  return rc::gen::withSize([w, h](int) {
    return rc::gen::exec([w, h] {
      if (*rc::gen::inRange(0, 7) == 0) return dsh::rect{};
      const int x0 = *rc::gen::inRange(0, w);  // [0, w)
      const int y0 = *rc::gen::inRange(0, h);
      const int x1 = *rc::gen::inRange(x0 + 1, w + 1);
      const int y1 = *rc::gen::inRange(y0 + 1, h + 1);
      return dsh::rect{x0, y0, x1, y1};
    });
  });
}

// A random layout: screen 1..max_side per axis (odd sizes included), 1..max_n
// ranks with random rects (some empty) and a random visibility permutation.
inline rc::Gen<dsh::layout> gen_layout(int max_n, int max_side) {
  return rc::gen::exec([max_n, max_side] {
    dsh::layout l;
    l.width = *rc::gen::inRange(1, max_side + 1);
    l.height = *rc::gen::inRange(1, max_side + 1);
    // Small n is where most corner cases live; large n is drawn less often.
    const int n = *rc::gen::weightedOneOf<int>({{4, rc::gen::inRange(1, 9)}, {2, rc::gen::inRange(9, 33)},
                                                {1, rc::gen::inRange(1, max_n + 1)}});
    l.order.resize(std::size_t(n));
    std::iota(l.order.begin(), l.order.end(), 0);
    for (int i = n - 1; i > 0; --i) std::swap(l.order[std::size_t(i)], l.order[std::size_t(*rc::gen::inRange(0, i + 1))]);
    for (int q = 0; q < n; ++q) l.rects.push_back(*gen_rect(l.width, l.height));
    return l;
  });
}

// Columns x rows with 1..32 per side (at most one tile per pixel row/column).
// (Captures by value: rapidcheck may rerun a generator lazily while shrinking.)
inline rc::Gen<std::pair<int, int>> gen_tiles(const dsh::layout& l) {
  return rc::gen::exec([w = l.width, h = l.height] {
    return std::pair<int, int>{*rc::gen::inRange(1, std::min(32, w) + 1), *rc::gen::inRange(1, std::min(32, h) + 1)};
  });
}

// A block-grid layout from a random grid and camera (the realistic case).
inline rc::Gen<dsh::layout> gen_block_layout(int max_blocks_per_axis, int max_side) {
  return rc::gen::exec([=] {
    const int bx = *rc::gen::inRange(1, max_blocks_per_axis + 1);
    const int by = *rc::gen::inRange(1, max_blocks_per_axis + 1);
    const int bz = *rc::gen::inRange(1, max_blocks_per_axis + 1);
    const dsh::box b{{0, 0, 0},
                     {double(*rc::gen::inRange(10, 200)), double(*rc::gen::inRange(10, 200)), double(*rc::gen::inRange(10, 200))}};
    dsh::orbit o;
    o.azimuth_deg = *rc::gen::inRange(0, 360);
    o.elevation_deg = *rc::gen::inRange(-89, 90);
    o.zoom = 0.5 + *rc::gen::inRange(0, 30) / 10.0;
    o.kind = *rc::gen::arbitrary<bool>() ? dsh::projection::perspective : dsh::projection::orthographic;
    o.fov_deg = *rc::gen::inRange(10, 90);
    const int w = *rc::gen::inRange(1, max_side + 1), h = *rc::gen::inRange(1, max_side + 1);
    return dsh::block_layout(dsh::uniform_grid(b, bx, by, bz), dsh::orbit_camera(b.lo, b.hi, w, h, o));
  });
}

// A valid premultiplied float pixel (0 <= c <= a <= 1), with hard values
// (0, 1, 1 - 2^-24, tiny and subnormal alphas) drawn often.
inline rc::Gen<dsh::rgba32f> gen_premultiplied() {
  return rc::gen::exec([] {
    static const float hard[] = {0.0f, 1.0f, 1.0f - 0x1p-24f, 0x1p-149f, 0x1p-126f, 0x1p-24f,
                                 1e-5f, 0.5f, 0.999f, 1.0f - 1e-7f, 0x1p-14f, 0x1p-25f};
    auto channel = [](float limit) {
      const int pick = *rc::gen::inRange(0, 4);
      if (pick == 0) return limit;
      if (pick == 1) return 0.0f;
      return limit * float(*rc::gen::inRange(0, 1 << 20)) / float(1 << 20);
    };
    float a;
    if (*rc::gen::inRange(0, 3) == 0)
      a = hard[*rc::gen::inRange(0, int(sizeof hard / sizeof hard[0]))];
    else
      a = float(*rc::gen::inRange(0, 1 << 24)) / float(1 << 24);
    return dsh::rgba32f{channel(a), channel(a), channel(a), a};
  });
}

// A valid premultiplied pixel exactly representable in P.
template <dsh::pixel_format P>
rc::Gen<P> gen_pixel() {
  return rc::gen::map(gen_premultiplied(), [](const dsh::rgba32f& v) { return dsh::encode<P>(v); });
}

}  // namespace dsh_test
