// dsh/receive.hpp — what a receiver does with a piece of a message
// (dsh/wire.hpp): composite it into its working buffer with the blend
// policy, or copy it (the gather). Both engines call these, so they
// produce the same bits.
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>

#include "dsh/blend.hpp"
#include "dsh/convert.hpp"
#include "dsh/detail/pieces.hpp"
#include "dsh/encoding.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"
#include "dsh/wire.hpp"

namespace dsh {

namespace detail {

// Walks an active-runs piece in row-major order, split at row ends: gap(y, x0,
// x1) for skipped (all-zero) pixels, including those after the last run, and
// pixels(y, x0, x1, px) for run pixels px[0 .. x1 - x0). Throws dsh::error if
// a run header is cut short or a run leaves the region or the payload.
template <compositing_pixel Wire, class Gap, class Pixels>
void for_each_run_span(const piece_view& p, Gap&& gap, Pixels&& pixels) {
  const rect& r = p.region;
  const std::size_t n = std::size_t(r.area()), width = std::size_t(r.width());
  auto spans = [&](std::size_t from, std::size_t to, auto&& on_span) {
    while (from < to) {
      const std::size_t col = from % width, take = std::min(to - from, width - col);
      const int y = r.y0 + int(from / width), x = r.x0 + int(col);
      on_span(y, x, x + int(take), from);
      from += take;
    }
  };
  const std::byte* q = p.payload;
  const std::byte* const end = p.payload + p.bytes;
  std::size_t pos = 0;
  while (q < end) {
    if (end - q < 8) throw error("corrupt active-pixel run header");
    const std::size_t skip = get_u32(q), count = get_u32(q + 4);
    q += 8;
    if (skip > n - pos || count > n - pos - skip || count > std::size_t(end - q) / sizeof(Wire))
      throw error("active-pixel run outside its region");
    spans(pos, pos + skip, [&](int y, int x0, int x1, std::size_t) { gap(y, x0, x1); });
    pos += skip;
    const Wire* px = reinterpret_cast<const Wire*>(q);  // 4-byte aligned, see the layout above
    const std::size_t first = pos;
    spans(pos, pos + count, [&](int y, int x0, int x1, std::size_t at) { pixels(y, x0, x1, px + (at - first)); });
    pos += count;
    q += count * sizeof(Wire);
  }
  spans(pos, n, [&](int y, int x0, int x1, std::size_t) { gap(y, x0, x1); });
}

}  // namespace detail

// Composites a piece into buf (which covers its region), in front of buf's
// pixels if in_front, else behind; runs skip their identity pixels.
template <compositing_pixel Accum, compositing_pixel Wire, blend_policy Blend = over_blend>
void composite_piece(image_view<Accum> buf, const piece_view& p, bool in_front) {
  const rect& r = p.region;
  if (p.kind == encoding::raw) {
    const Wire* data = reinterpret_cast<const Wire*>(p.payload);  // 4-byte aligned, see the layout above
    detail::composite_piece<Accum, Wire, Blend>(buf, r, std::span<const Wire>(data, std::size_t(r.area())), in_front);
    return;
  }
  detail::for_each_run_span<Wire>(
      p, [](int, int, int) {},
      [&](int y, int x0, int x1, const Wire* px) {
        const std::span<const Wire> src(px, std::size_t(x1 - x0));
        const std::span<Accum> dst = buf.row(y, x0, x1);
        if (in_front)
          Blend::template into_back<Wire, Accum>(src, dst);
        else
          Blend::template into_front<Accum, Wire>(dst, src);
      });
}

// Copies a piece into buf (which covers its region): buf's pixels become the
// piece's, skipped run pixels become the identity (every pixel of the region
// is written once). The same as compositing the piece into identity pixels,
// without the arithmetic.
template <compositing_pixel Accum, compositing_pixel Wire, blend_policy Blend = over_blend>
void copy_piece(image_view<Accum> buf, const piece_view& p) {
  const rect& r = p.region;
  if (p.kind == encoding::raw) {
    const int w = r.width();
    const Wire* data = reinterpret_cast<const Wire*>(p.payload);
    for (int y = r.y0; y < r.y1; ++y)
      convert<Accum, Wire>(std::span<const Wire>(data + std::ptrdiff_t(y - r.y0) * w, std::size_t(w)), buf.row(y, r.x0, r.x1));
    return;
  }
  detail::for_each_run_span<Wire>(
      p,
      [&](int y, int x0, int x1) {
        const auto row = buf.row(y, x0, x1);
        std::fill(row.begin(), row.end(), Blend::template identity<Accum>());
      },
      [&](int y, int x0, int x1, const Wire* px) {
        convert<Accum, Wire>(std::span<const Wire>(px, std::size_t(x1 - x0)), buf.row(y, x0, x1));
      });
}

}  // namespace dsh
