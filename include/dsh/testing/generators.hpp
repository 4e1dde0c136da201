// dsh/testing/generators.hpp — rapidcheck generators for compositing inputs:
// rects, layouts (random rects, block grids seen by a random camera), and
// premultiplied partial images in every pixel format, with the hard cases of
// docs/numerics.md drawn often. Target dsh::testing (rapidcheck, GLM).
//
// Every generator is built from rapidcheck's own, so a failing case shrinks:
// fewer ranks, smaller screens and rects, simpler pixels. Seeds: rapidcheck
// prints the seed of a failing case; RC_PARAMS="seed=<seed>" reruns it, and
// RC_PARAMS="max_success=1000" runs more cases.
#pragma once

#include <rapidcheck.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "dsh/depth_pixel.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"
#include "dsh/scene.hpp"

namespace dsh {
// How rapidcheck prints a counterexample (found by argument-dependent lookup).
inline void showValue(const rect& r, std::ostream& os) { os << to_string(r); }
inline void showValue(const layout& l, std::ostream& os) {
  os << "layout{screen " << l.width << "x" << l.height << ", " << l.size() << " ranks:";
  for (int q = 0; q < l.size(); ++q)
    os << (q ? "," : "") << " rank " << q << " " << to_string(l.rects[std::size_t(q)]) << " order "
       << l.order[std::size_t(q)];
  os << "}";
}
template <pixel_format P>
void showValue(const image<P>& img, std::ostream& os) {
  os << "image" << to_string(img.bounds());
  if (img.pixels().size() > 16) return;
  os << "{";
  for (const P& q : img.pixels()) {
    const rgba32f v = decode(q);
    os << " (" << v.r << "," << v.g << "," << v.b << "," << v.a << ")";
  }
  os << " }";
}
}  // namespace dsh

namespace dsh::testing {

// A rect inside a w x h screen, or (1 in 7) the empty rect.
inline rc::Gen<rect> gen_rect(int w, int h) {
  return rc::gen::exec([w, h] {
    if (*rc::gen::inRange(0, 7) == 0) return rect{};
    const int x0 = *rc::gen::inRange(0, w);  // [0, w)
    const int y0 = *rc::gen::inRange(0, h);
    const int x1 = *rc::gen::inRange(x0 + 1, w + 1);
    const int y1 = *rc::gen::inRange(y0 + 1, h + 1);
    return rect{x0, y0, x1, y1};
  });
}

// A screen of 1..max_side per axis; 1x1 and one pixel high drawn often.
inline rc::Gen<std::pair<int, int>> gen_screen(int max_side) {
  return rc::gen::weightedOneOf<std::pair<int, int>>(
      {{1, rc::gen::just(std::pair<int, int>{1, 1})},
       {1, rc::gen::exec([max_side] { return std::pair<int, int>{*rc::gen::inRange(1, max_side + 1), 1}; })},
       {8, rc::gen::exec([max_side] {
          return std::pair<int, int>{*rc::gen::inRange(1, max_side + 1), *rc::gen::inRange(1, max_side + 1)};
        })}});
}

// A random visibility permutation of n ranks.
inline rc::Gen<std::vector<int>> gen_order(int n) {
  return rc::gen::exec([n] {
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    for (int i = n - 1; i > 0; --i) std::swap(order[std::size_t(i)], order[std::size_t(*rc::gen::inRange(0, i + 1))]);
    return order;
  });
}

// Exactly n ranks with random rects (some empty) on a random screen.
inline rc::Gen<layout> gen_layout_of(int n, int max_side) {
  return rc::gen::exec([n, max_side] {
    layout l;
    std::tie(l.width, l.height) = *gen_screen(max_side);
    l.order = *gen_order(n);
    for (int q = 0; q < n; ++q) l.rects.push_back(*gen_rect(l.width, l.height));
    return l;
  });
}

// A random layout: 1..max_n ranks (small n drawn most often, odd n included)
// with random rects (some empty) on a screen of 1..max_side per axis.
inline rc::Gen<layout> gen_layout(int max_n, int max_side) {
  return rc::gen::exec([max_n, max_side] {
    const int n = *rc::gen::weightedOneOf<int>({{4, rc::gen::inRange(1, std::min(8, max_n) + 1)},
                                                {2, rc::gen::inRange(1, std::min(32, max_n) + 1)},
                                                {1, rc::gen::inRange(1, max_n + 1)}});
    return *gen_layout_of(n, max_side);
  });
}

// Columns x rows with 1..32 per side (at most one tile per pixel row/column).
// (Captures by value: rapidcheck may rerun a generator lazily while shrinking.)
inline rc::Gen<std::pair<int, int>> gen_tiles(const layout& l) {
  return rc::gen::exec([w = l.width, h = l.height] {
    return std::pair<int, int>{*rc::gen::inRange(1, std::min(32, w) + 1), *rc::gen::inRange(1, std::min(32, h) + 1)};
  });
}

// A block grid (1..max_blocks_per_axis per axis) of a random box seen by a
// random orbit camera (orthographic or perspective): the realistic case.
// With n_exact > 0 the grid has exactly that many blocks (a factorisation of it).
inline rc::Gen<layout> gen_block_layout(int max_blocks_per_axis, int max_side, int n_exact = 0) {
  return rc::gen::exec([=] {
    int bx, by, bz;
    if (n_exact > 0) {
      bx = *rc::gen::element(1, 2, 4, 3, 5, 8);
      while (n_exact % bx != 0) --bx;
      const int rest = n_exact / bx;
      by = *rc::gen::inRange(1, rest + 1);
      while (rest % by != 0) --by;
      bz = rest / by;
    } else {
      bx = *rc::gen::inRange(1, max_blocks_per_axis + 1);
      by = *rc::gen::inRange(1, max_blocks_per_axis + 1);
      bz = *rc::gen::inRange(1, max_blocks_per_axis + 1);
    }
    const box b{{0, 0, 0},
                {double(*rc::gen::inRange(10, 200)), double(*rc::gen::inRange(10, 200)), double(*rc::gen::inRange(10, 200))}};
    orbit o;
    o.azimuth_deg = *rc::gen::inRange(0, 360);
    o.elevation_deg = *rc::gen::inRange(-89, 90);
    o.zoom = 0.5 + *rc::gen::inRange(0, 30) / 10.0;
    o.kind = *rc::gen::arbitrary<bool>() ? projection::perspective : projection::orthographic;
    o.fov_deg = *rc::gen::inRange(10, 90);
    const int w = *rc::gen::inRange(1, max_side + 1), h = *rc::gen::inRange(1, max_side + 1);
    return block_layout(uniform_grid(b, bx, by, bz), orbit_camera(b.lo, b.hi, w, h, o));
  });
}

// Either kind of layout, exactly n ranks (n > 0) or 1..max_n.
inline rc::Gen<layout> gen_any_layout(int max_n, int max_side, int n_exact = 0) {
  if (n_exact > 0)
    return rc::gen::weightedOneOf<layout>({{2, gen_layout_of(n_exact, max_side)}, {1, gen_block_layout(0, max_side, n_exact)}});
  return rc::gen::weightedOneOf<layout>({{2, gen_layout(max_n, max_side)}, {1, gen_block_layout(std::max(1, std::min(4, max_n)), max_side)}});
}

// A valid premultiplied float pixel (0 <= c <= a <= 1), with hard values
// (0, 1, 1 - 2^-24, tiny and subnormal alphas) drawn often.
inline rc::Gen<rgba32f> gen_premultiplied() {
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
    return rgba32f{channel(a), channel(a), channel(a), a};
  });
}

// A valid premultiplied pixel exactly representable in P.
template <pixel_format P>
rc::Gen<P> gen_pixel() {
  return rc::gen::map(gen_premultiplied(), [](const rgba32f& v) { return encode<P>(v); });
}

// A valid colour + depth pixel (dsh/depth_pixel.hpp) with the z-buffer's
// hard cases drawn often: the far pixel, equal depths (ties broken by the
// colour), z = 0, -0.0 and 1, and colours that differ in one channel only
// (24-bit depth: the same depths, quantized).
template <depth_pixel_format P>
rc::Gen<P> gen_depth_pixel() {
  return rc::gen::exec([] {
    using C = typename depth_traits<P>::channel_type;
    if (*rc::gen::inRange(0, 5) == 0) return far_pixel<P>();
    static const float depths[] = {0.0f, -0.0f, 1.0f, 0.5f, 0.25f, 0x1p-149f, 1.0f - 0x1p-24f};
    const float z = *rc::gen::inRange(0, 2) == 0 ? depths[*rc::gen::inRange(0, int(sizeof depths / sizeof depths[0]))]
                                                 : float(*rc::gen::inRange(0, 1 << 24)) / float(1 << 24);
    auto channel = []() -> C {
      if constexpr (std::is_same_v<C, float>) {
        static const float hard[] = {0.0f, 1.0f, 0.5f, 2.0f, 0x1p-149f};
        return *rc::gen::inRange(0, 2) == 0 ? hard[*rc::gen::inRange(0, 5)] : float(*rc::gen::inRange(0, 1 << 20)) / float(1 << 20);
      } else {
        return *rc::gen::inRange(0, 2) == 0 ? C(*rc::gen::element(0, 1, 255)) : C(*rc::gen::inRange(0, 256));
      }
    };
    P p{};
    p.r = channel();
    p.g = channel();
    p.b = channel();
    if constexpr (std::is_same_v<std::remove_cvref_t<decltype(p.z)>, depth24>) p.z = depth24::quantize(z);
    else p.z = z;
    return p;
  });
}

// The kinds of partial images gen_partials draws (docs/numerics.md's hard cases).
enum class pixels_kind {
  mixed,        // gen_premultiplied everywhere, transparent pixels often
  near_opaque,  // alpha 0.999 ... 1 - 1e-7 and 1: what binary swap loses accuracy on
  faint,        // alpha 1e-5 .. 1e-4: long faint accumulation
  subnormal,    // subnormal and smallest normal alphas (flushed to zero by dsh's engines)
  zeros,        // exact zeros: transparent pixels, and colour 0 under alpha
};

inline void showValue(pixels_kind k, std::ostream& os) {
  static constexpr const char* names[] = {"mixed", "near_opaque", "faint", "subnormal", "zeros"};
  os << names[int(k)];
}

inline rc::Gen<pixels_kind> gen_pixels_kind() {
  return rc::gen::weightedElement<pixels_kind>({{4, pixels_kind::mixed},
                                                {1, pixels_kind::near_opaque},
                                                {1, pixels_kind::faint},
                                                {1, pixels_kind::subnormal},
                                                {1, pixels_kind::zeros}});
}

// One pixel of the given kind, exactly representable in P.
template <pixel_format P>
rc::Gen<P> gen_pixel_of(pixels_kind kind) {
  return rc::gen::exec([kind] {
    auto premultiply = [](float a) {
      auto c = [a] { return a * float(*rc::gen::inRange(0, 1 << 16)) / float(1 << 16); };
      return encode<P>(rgba32f{c(), c(), c(), a});
    };
    switch (kind) {
      case pixels_kind::near_opaque:
        return premultiply(*rc::gen::element(0.999f, 0.9999f, 1.0f - 1e-6f, 1.0f - 1e-7f, 1.0f - 0x1p-24f, 1.0f));
      case pixels_kind::faint:
        return premultiply(1e-5f * float(*rc::gen::inRange(1, 11)));
      case pixels_kind::subnormal:
        return premultiply(*rc::gen::element(0x1p-149f, 0x1p-140f, 0x1p-130f, 0x1p-127f, 0x1p-126f, 0.0f));
      case pixels_kind::zeros:
        return *rc::gen::inRange(0, 2) == 0 ? encode<P>(rgba32f{0, 0, 0, 0})
                                            : encode<P>(rgba32f{0, 0, 0, float(*rc::gen::inRange(0, 256)) / 255.0f});
      case pixels_kind::mixed:
      default:
        return *rc::gen::inRange(0, 4) == 0 ? encode<P>(rgba32f{0, 0, 0, 0}) : *gen_pixel<P>();
    }
  });
}

// One partial image per rank of l, each exactly over the rank's rect (an
// empty rect: an empty image), every pixel valid premultiplied input of the
// given kind. Pixels are drawn one by one (small screens shrink well).
template <pixel_format P>
rc::Gen<std::vector<image<P>>> gen_partials(const layout& l, pixels_kind kind) {
  return rc::gen::exec([l, kind] {
    std::vector<image<P>> out;
    out.reserve(std::size_t(l.size()));
    for (int q = 0; q < l.size(); ++q) {
      image<P> img(l.rects[std::size_t(q)]);
      for (P& p : img.pixels()) p = *gen_pixel_of<P>(kind);
      out.push_back(std::move(img));
    }
    return out;
  });
}

}  // namespace dsh::testing

namespace rc {
template <>
struct Arbitrary<dsh::rect> {
  static Gen<dsh::rect> arbitrary() { return dsh::testing::gen_rect(64, 64); }
};
template <>
struct Arbitrary<dsh::layout> {
  static Gen<dsh::layout> arbitrary() { return dsh::testing::gen_any_layout(32, 64); }
};
}  // namespace rc
