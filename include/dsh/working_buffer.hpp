// dsh/working_buffer.hpp — the buffer each rank composites into while a
// schedule runs, shared by the in-process and MPI engines.
//
// A rank's buffer covers its hull (its rect and every region it sends,
// receives or owns). It starts as the rank's partial inside its layout rect
// and the blend policy's identity elsewhere, float subnormals flushed to zero
// (dsh/detail/denormals.hpp). With a fill plan only the pixels the rank
// receives into or owns are written; the pieces it only sends are read
// straight from its partial image, so most partial pixels are never copied.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/convert.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

// The rect each rank's working buffer must cover (dsh/detail/execution.hpp).
using detail::buffer_hull;
using detail::buffer_hulls;

// Which of rank q's pixels its working buffer must hold before stage 0, for
// engines that read the rest straight from q's partial image. The buffer's
// content differs from the partial only where q receives, and only what q
// owns is read at the end; so `regions` is every region q receives into or
// owns, plus every region q sends that overlaps one of those (such a send may
// carry pixels composited earlier). Every other send reads pixels that are
// still q's own: from_partial[t] = 1 for those tasks t (src == q). The buffer
// is read nowhere else, so outside `regions` it may hold anything.
struct fill_plan {
  std::vector<rect> regions;
  std::vector<char> from_partial;  // per task of the schedule
};

[[nodiscard]] inline fill_plan plan_fill(const layout& l, const schedule& s, int q) {
  fill_plan f;
  f.from_partial.assign(s.tasks.size(), 0);
  // Pixels q's buffer must hold, bucketed by the schedule's tiles (tasks of
  // different tiles never overlap); owner regions not inside one tile go in
  // `wide`, checked against every send.
  const int buckets = std::max(1, s.tile_columns * s.tile_rows);
  const bool tiled = buckets > 1;
  std::vector<std::vector<rect>> need(static_cast<std::size_t>(buckets));
  std::vector<rect> wide;
  auto bucket_of_task = [&](const task& t) { return tiled && t.tile >= 0 && t.tile < buckets ? t.tile : 0; };
  for (const task& t : s.tasks)
    if (t.dst == q && !t.region.empty()) need[std::size_t(bucket_of_task(t))].push_back(t.region);
  if (tiled) {
    const tiling tl(l.width, l.height, s.tile_columns, s.tile_rows);
    for (const owner_region& o : s.owners) {
      if (o.owner != q || o.region.empty()) continue;
      const int d = l.screen().contains(o.region) ? tl.tile_of(o.region.x0, o.region.y0) : -1;
      if (d >= 0 && tl.tile(d).contains(o.region))
        need[std::size_t(d)].push_back(o.region);
      else
        wide.push_back(o.region);
    }
  } else {
    for (const owner_region& o : s.owners)
      if (o.owner == q && !o.region.empty()) need[0].push_back(o.region);
  }
  auto overlaps_any = [](const rect& r, const std::vector<rect>& v) {
    return std::any_of(v.begin(), v.end(), [&](const rect& x) { return overlaps(r, x); });
  };
  std::vector<std::vector<rect>> sends(static_cast<std::size_t>(buckets));
  for (std::size_t i = 0; i < s.tasks.size(); ++i) {
    const task& t = s.tasks[i];
    if (t.src != q || t.region.empty()) continue;
    const std::size_t b = std::size_t(bucket_of_task(t));
    if (overlaps_any(t.region, need[b]) || (tiled && overlaps_any(t.region, wide)))
      sends[b].push_back(t.region);
    else
      f.from_partial[i] = 1;
  }
  // The union of the bucket's rects, minus rects another one contains (DSH's
  // receive regions grow inside the tile a rank owns).
  for (std::size_t b = 0; b < need.size(); ++b) {
    std::vector<rect>& v = need[b];
    v.insert(v.end(), sends[b].begin(), sends[b].end());
    std::sort(v.begin(), v.end(), [](const rect& a, const rect& c) { return a.area() > c.area(); });
    for (std::size_t i = 0; i < v.size(); ++i) {
      bool inside = false;
      for (std::size_t j = 0; j < i && !inside; ++j) inside = v[j].contains(v[i]);
      if (!inside) f.regions.push_back(v[i]);
    }
  }
  f.regions.insert(f.regions.end(), wide.begin(), wide.end());
  return f;
}

namespace detail {

// Writes `area` of a working buffer: the partial inside r, identity elsewhere.
// Returns the bytes copied from the partial (sizeof(Accum) per pixel).
template <compositing_pixel Accum, class In, blend_policy Blend>
std::int64_t fill_buffer_area(image_view<Accum> v, const rect& r, const rect& area, image_view<const In> partial) {
  using P = std::remove_const_t<In>;
  const Accum none = Blend::template identity<Accum>();
  const rect inside = write_area<Accum>(v, area, r, none, [&](int y, int x0, int x1) {
    const std::span<const P> src(partial.row(y, x0, x1));
    // Float partials are copied flushing subnormals, in one pass; decoded
    // binary16 and 8-bit values are normal or zero and need no flush.
    const std::span<Accum> dst = v.row(y, x0, x1);
    if constexpr (std::is_same_v<Accum, rgba32f> && std::is_same_v<P, rgba32f>) {
      copy_flushing_subnormals(src, dst);
    } else {
      convert<Accum, P>(src, dst);
      if constexpr (std::is_same_v<Accum, rgba32f> && !std::is_same_v<P, rgba16f> && !std::is_same_v<P, rgba8>)
        flush_subnormals(dst);  // a user-defined format
    }
  });
  return inside.empty() ? 0 : inside.area() * std::int64_t(sizeof(Accum));
}

}  // namespace detail

// Throws dsh::error if rank q's partial does not cover its layout rect.
template <class In>
void check_partial_covers(const layout& l, int q, image_view<const In> partial) {
  const rect& r = l.rects[std::size_t(q)];
  if (!partial.bounds().contains(r))
    throw error(q, "partials[" + std::to_string(q) + "].bounds", to_string(partial.bounds()),
                "does not cover the rank's rect " + to_string(r));
}

// Fills b as rank q's working buffer over `hull`: q's partial inside its
// rect, the identity elsewhere. Reuses b's allocation; writes every pixel
// once. Returns the bytes copied from the partial (dsh/traffic.hpp).
template <compositing_pixel Accum, class In, blend_policy Blend = over_blend>
std::int64_t fill_working_buffer(image<Accum>& b, const layout& l, const rect& hull, int q, image_view<const In> partial) {
  check_partial_covers(l, q, partial);
  b.reshape(hull);
  if (hull.empty()) return 0;
  return detail::fill_buffer_area<Accum, In, Blend>(b.view(), l.rects[std::size_t(q)], hull, partial);
}

// The same buffer shape, but only `areas` (plan_fill(l, s, q).regions) are
// written; the rest keeps whatever b held, for engines that never read it.
template <compositing_pixel Accum, class In, blend_policy Blend = over_blend>
std::int64_t fill_working_buffer(image<Accum>& b, const layout& l, const rect& hull, int q, image_view<const In> partial,
                                 std::span<const rect> areas) {
  check_partial_covers(l, q, partial);
  b.reshape(hull);
  std::int64_t copied = 0;
  for (const rect& a : areas) {
    const rect c = intersect(a, hull);
    if (!c.empty()) copied += detail::fill_buffer_area<Accum, In, Blend>(b.view(), l.rects[std::size_t(q)], c, partial);
  }
  return copied;
}

}  // namespace dsh
