// dsh/validate_pixels.hpp — checks that partial images are valid input.
//
// Compositing assumes premultiplied pixels with 0 <= r, g, b <= a <= 1, all
// finite. These checks are what "validation on" means: they name the rank,
// the pixel, the channel and the value, and cost one pass over the pixels.
#pragma once

#include <cmath>
#include <string>

#include "dsh/blend.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

// Throws dsh::error for the first pixel with NaN/Inf, a negative channel,
// alpha > 1, or a colour channel > alpha.
template <class P>
void validate_pixels(image_view<P> v, int rank = -1) {
  const rect b = v.bounds();
  static constexpr const char* names[4] = {"r", "g", "b", "a"};
  for (int y = b.y0; y < b.y1; ++y) {
    const auto row = v.row(y);
    for (int i = 0; i < int(row.size()); ++i) {
      const rgba32f p = decode(row[std::size_t(i)]);
      const float c[4] = {p.r, p.g, p.b, p.a};
      auto field = [&](int ch) {
        return "pixel (" + std::to_string(b.x0 + i) + "," + std::to_string(y) + ")." + names[ch];
      };
      for (int ch = 0; ch < 4; ++ch) {
        if (!std::isfinite(c[ch])) throw error(rank, field(ch), detail::to_text(c[ch]), "not a finite number");
        if (c[ch] < 0) throw error(rank, field(ch), detail::to_text(c[ch]), "negative channel");
      }
      if (p.a > 1) throw error(rank, field(3), detail::to_text(p.a), "alpha > 1");
      for (int ch = 0; ch < 3; ++ch)
        if (c[ch] > p.a)
          throw error(rank, field(ch), detail::to_text(c[ch]),
                      "premultiplied channel > alpha " + detail::to_text(p.a));
    }
  }
}

// Checks rank q's partial image against the layout: the view covers the
// rank's rect, its pixels are valid, and it has no active pixel outside the
// rect (or outside its tight per-tile rects) — pixels a plan would ignore.
template <blend_policy Blend = over_blend, class P>
void validate_partial(const layout& l, int q, image_view<P> v) {
  using Q = std::remove_const_t<P>;
  const rect& r = l.rects[std::size_t(q)];
  const std::string field = "partials[" + std::to_string(q) + "]";
  if (!v.bounds().contains(r))
    throw error(q, field + ".bounds", to_string(v.bounds()), "does not cover the rank's rect " + to_string(r));
  validate_pixels(v, q);
  const rect b = v.bounds();
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x) {
      if (!Blend::template is_active<Q>(v.at(x, y))) continue;
      bool declared = r.contains(x, y);
      if (declared && l.has_tight()) {
        declared = false;
        for (const tile_rect& tr : l.tight[std::size_t(q)]) declared = declared || tr.bounds.contains(x, y);
      }
      if (!declared)
        throw error(q, field + " pixel (" + std::to_string(x) + "," + std::to_string(y) + ")", "",
                    "active pixel outside the rank's declared rect " + to_string(r) +
                        (l.has_tight() ? " / tight tile rects" : ""));
    }
}

}  // namespace dsh
