// dsh/serial/front_to_back.hpp — the plain serial composite every schedule
// must reproduce: all partial images, one after another, front to back.
#pragma once

#include <span>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/over.hpp"

namespace dsh::serial {

// acc = over(acc, partial) for the partials in visibility order; only the
// pixels inside each rank's layout rect are used. Result in Accum.
template <pixel_format Accum = rgba32f, class In>
[[nodiscard]] image<Accum> composite_front_to_back(const layout& l, std::span<const image_view<const In>> partials) {
  validate(l);
  if (int(partials.size()) != l.size())
    throw error(-1, "partials", std::to_string(partials.size()) + " images",
                "expected one partial image per rank (" + std::to_string(l.size()) + ")");
  image<Accum> acc(l.width, l.height);
  for (int q : front_to_back(l)) {
    const rect& r = l.rects[std::size_t(q)];
    if (r.empty()) continue;
    const image_view<const In>& v = partials[std::size_t(q)];
    if (!v.bounds().contains(r))
      throw error(q, "partials[" + std::to_string(q) + "].bounds", to_string(v.bounds()),
                  "does not cover the rank's rect " + to_string(r));
    for (int y = r.y0; y < r.y1; ++y)
      over_into_front<Accum, In>(acc.view().row(y, r.x0, r.x1), std::span<const In>(v.row(y, r.x0, r.x1)));
  }
  return acc;
}

template <pixel_format Accum = rgba32f, pixel_format In>
[[nodiscard]] image<Accum> composite_front_to_back(const layout& l, const std::vector<image<In>>& partials) {
  std::vector<image_view<const In>> views;
  for (const auto& p : partials) views.push_back(p.const_view());
  return composite_front_to_back<Accum, In>(l, std::span<const image_view<const In>>(views));
}

}  // namespace dsh::serial
