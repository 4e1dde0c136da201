// dsh/detail/pieces.hpp — packing a region of a working buffer into a wire
// piece, and compositing a received piece into a buffer. Shared by the
// in-process and MPI engines so both produce the same bits.
#pragma once

#include <algorithm>
#include <cassert>
#include <span>

#include "dsh/image.hpp"
#include "dsh/blend.hpp"
#include "dsh/convert.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"

namespace dsh::detail {

// out = region of buf in row-major order, converted to Wire; pixels of the
// region outside buf are the identity. out.size() == region.area().
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
void pack_region(image_view<const Accum> buf, const rect& region, std::span<Wire> out) noexcept {
  assert(out.size() == std::size_t(region.area()));
  const rect inside = intersect(buf.bounds(), region);
  const int w = region.width();
  for (int y = region.y0; y < region.y1; ++y) {
    Wire* row = out.data() + std::ptrdiff_t(y - region.y0) * w;
    if (y < inside.y0 || y >= inside.y1) {
      std::fill(row, row + w, Blend::template identity<Wire>());
      continue;
    }
    std::fill(row, row + (inside.x0 - region.x0), Blend::template identity<Wire>());
    convert<Wire, Accum>(std::span<const Accum>(buf.row(y, inside.x0, inside.x1)),
                         std::span<Wire>(row + (inside.x0 - region.x0), std::size_t(inside.width())));
    std::fill(row + (inside.x1 - region.x0), row + w, Blend::template identity<Wire>());
  }
}

// Composites a received piece (region, row-major, Wire) into buf, which must
// cover region: in front of buf's pixels if piece_in_front, else behind.
template <compositing_pixel Accum, compositing_pixel Wire, blend_policy Blend = over_blend>
void composite_piece(image_view<Accum> buf, const rect& region, std::span<const Wire> piece,
                     bool piece_in_front) noexcept {
  assert(buf.bounds().contains(region) && piece.size() == std::size_t(region.area()));
  const int w = region.width();
  for (int y = region.y0; y < region.y1; ++y) {
    const std::span<const Wire> src = piece.subspan(std::size_t(y - region.y0) * std::size_t(w), std::size_t(w));
    const std::span<Accum> dst = buf.row(y, region.x0, region.x1);
    if (piece_in_front)
      Blend::template into_back<Wire, Accum>(src, dst);
    else
      Blend::template into_front<Accum, Wire>(dst, src);
  }
}

}  // namespace dsh::detail
