// dsh/serial/execute.hpp — the in-process engine: runs a schedule over n
// partial images in memory.
//
// The reference engine for tests, and how benchmarks separate compute from
// communication. Each rank gets a working buffer in Accum (float by default)
// covering everything it will hold. Every stage builds the same messages the
// MPI engine sends (dsh/wire.hpp: one per (src, dst, stage), pieces in Wire,
// optionally active-pixel encoded) and applies the received pieces in the
// canonical order. So for the same schedule and options the two engines
// produce bitwise identical images, and every run gives the same bits.
// Compositing runs with float subnormals flushed to zero (x86 FTZ/DAZ), which
// keeps the kernels at full speed on faint data (dsh/detail/denormals.hpp).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/wire.hpp"

namespace dsh {

// Traffic of one rank in one run of a schedule.
struct traffic {
  std::int64_t bytes_sent = 0, bytes_received = 0;
  std::int64_t pixels_sent = 0, pixels_received = 0;  // region pixels, before encoding
  std::int64_t messages_sent = 0, messages_received = 0;
};

struct engine_options {
  bool active_pixels = false;  // active-pixel (run) encoding where it is smaller
  // Run as the MPI compositor does with float partials: each buffer holds
  // only detail::plan_fill's regions and send-only pieces are read from the
  // partials. The other buffer pixels are set to NaN first, so reading one
  // shows in the result. Same image and traffic as the full fill. Needs
  // Accum = In = rgba32f (ignored otherwise).
  bool partial_fill = false;
};

namespace detail {

// Writes area (inside b) of rank q's working buffer: q's partial inside its
// layout rect, transparent elsewhere; float subnormals flushed to zero (see
// dsh/detail/denormals.hpp).
template <pixel_format Accum, class In>
void fill_buffer_area(image_view<Accum> v, const rect& r, const rect& area, image_view<const In> partial) {
  using P = std::remove_const_t<In>;
  const rect inside = intersect(r, area);
  for (int y = area.y0; y < area.y1; ++y) {
    const std::span<Accum> row = v.row(y, area.x0, area.x1);
    if (inside.empty() || y < inside.y0 || y >= inside.y1) {
      std::fill(row.begin(), row.end(), transparent<Accum>());
      continue;
    }
    std::fill(row.begin(), row.begin() + (inside.x0 - area.x0), transparent<Accum>());
    const std::span<const P> src(partial.row(y, inside.x0, inside.x1));
    // Float partials are copied flushing subnormals, in one pass; decoded
    // binary16 and 8-bit values are normal or zero and need no flush.
    const std::span<Accum> dst = v.row(y, inside.x0, inside.x1);
    if constexpr (std::is_same_v<Accum, rgba32f> && std::is_same_v<P, rgba32f>) {
      copy_flushing_subnormals(src, dst);
    } else {
      convert<Accum, P>(src, dst);
      if constexpr (std::is_same_v<Accum, rgba32f> && !std::is_same_v<P, rgba16f> && !std::is_same_v<P, rgba8>)
        flush_subnormals(dst);  // a user-defined format
    }
    std::fill(row.begin() + (inside.x1 - area.x0), row.end(), transparent<Accum>());
  }
}

template <class In>
void check_partial_covers(const layout& l, int q, image_view<const In> partial) {
  const rect& r = l.rects[std::size_t(q)];
  if (!partial.bounds().contains(r))
    throw error(q, "partials[" + std::to_string(q) + "].bounds", to_string(partial.bounds()),
                "does not cover the rank's rect " + to_string(r));
}

// Fills b as rank q's working buffer: bounds hull, q's partial inside its
// rect, transparent elsewhere. Reuses b's allocation; writes every pixel once.
template <pixel_format Accum, class In>
void fill_working_buffer(image<Accum>& b, const layout& l, const rect& hull, int q, image_view<const In> partial) {
  check_partial_covers(l, q, partial);
  b.reshape(hull);
  if (!hull.empty()) fill_buffer_area<Accum, In>(b.view(), l.rects[std::size_t(q)], hull, partial);
}

// The same buffer shape, but only `areas` (plan_fill(l, s, q).regions) are
// written; the rest keeps whatever b held, for engines that never read it.
template <pixel_format Accum, class In>
void fill_working_buffer(image<Accum>& b, const layout& l, const rect& hull, int q, image_view<const In> partial,
                         std::span<const rect> areas) {
  check_partial_covers(l, q, partial);
  b.reshape(hull);
  for (const rect& a : areas) {
    const rect c = intersect(a, hull);
    if (!c.empty()) fill_buffer_area<Accum, In>(b.view(), l.rects[std::size_t(q)], c, partial);
  }
}

template <pixel_format Accum, class In>
image<Accum> working_buffer(const layout& l, const rect& hull, int q, image_view<const In> partial) {
  image<Accum> b;
  fill_working_buffer(b, l, hull, q, partial);
  return b;
}

}  // namespace detail

namespace serial {

// Runs s and returns every rank's working buffer after the last stage.
// partials[q] must cover layout rect q; only pixels inside it are used.
// If per_rank is given it receives every rank's traffic.
template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, class In>
[[nodiscard]] std::vector<image<Accum>> run(const layout& l, const schedule& s,
                                            std::span<const image_view<const In>> partials,
                                            const engine_options& options = {}, std::vector<traffic>* per_rank = nullptr) {
  const int n = l.size();
  if (int(partials.size()) != n)
    throw error(-1, "partials", std::to_string(partials.size()) + " images",
                "expected one partial image per rank (" + std::to_string(n) + ")");
  if (s.ranks != n) throw error(-1, "schedule.ranks", std::to_string(s.ranks), "the layout has " + std::to_string(n) + " ranks");
  const std::vector<rect> hull = detail::buffer_hulls(l, s);
  constexpr bool float_partials = std::is_same_v<Accum, rgba32f> && std::is_same_v<std::remove_const_t<In>, rgba32f>;
  const bool partial_fill = float_partials && options.partial_fill;
  std::vector<image<Accum>> buffers;
  std::vector<detail::fill_plan> fills(partial_fill ? std::size_t(n) : 0);
  buffers.reserve(std::size_t(n));
  for (int q = 0; q < n; ++q) {
    if constexpr (float_partials) {
      if (partial_fill) {
        fills[std::size_t(q)] = detail::plan_fill(l, s, q);
        image<Accum> b(hull[std::size_t(q)]);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        std::fill(b.pixels().begin(), b.pixels().end(), rgba32f{nan, nan, nan, nan});
        detail::fill_working_buffer<Accum, In>(b, l, hull[std::size_t(q)], q, partials[std::size_t(q)],
                                               std::span<const rect>(fills[std::size_t(q)].regions));
        buffers.push_back(std::move(b));
        continue;
      }
    }
    buffers.push_back(detail::working_buffer<Accum, In>(l, hull[std::size_t(q)], q, partials[std::size_t(q)]));
  }
  if (per_rank) per_rank->assign(std::size_t(n), traffic{});
  const detail::execution_plan plan = detail::plan_execution(s, l.order);
  const detail::flush_guard no_subnormals;
  std::vector<Wire> scratch;
  for (const detail::stage_plan& st : plan.stages) {
    // Every message of the stage is built from the buffers as they were at its start.
    std::vector<detail::byte_buffer> bytes(st.messages.size());
    std::vector<std::vector<piece_view>> pieces(st.messages.size());
    for (std::size_t m = 0; m < st.messages.size(); ++m) {
      const detail::message_plan& mp = st.messages[m];
      const std::vector<rect> regions = detail::message_regions(s, mp);
      if constexpr (float_partials) {
        if (partial_fill) {
          const image_view<const In>& p = partials[std::size_t(mp.src)];
          const image_view<const Accum> own = p.subview(intersect(l.rects[std::size_t(mp.src)], p.bounds()));
          build_message<Wire, Accum>(bytes[m], buffers[std::size_t(mp.src)].const_view(), own, regions,
                                     detail::message_flags(mp, fills[std::size_t(mp.src)].from_partial),
                                     options.active_pixels, scratch);
        }
      }
      if (!partial_fill)
        build_message<Wire, Accum>(bytes[m], buffers[std::size_t(mp.src)].const_view(), regions, options.active_pixels,
                                   scratch);
      pieces[m] = parse_message<Wire>(bytes[m], regions, mp.src);
      if (per_rank) {
        std::int64_t px = 0;
        for (const rect& r : regions) px += r.area();
        traffic& a = (*per_rank)[std::size_t(mp.src)];
        traffic& b = (*per_rank)[std::size_t(mp.dst)];
        a.bytes_sent += std::int64_t(bytes[m].size());
        b.bytes_received += std::int64_t(bytes[m].size());
        a.pixels_sent += px;
        b.pixels_received += px;
        ++a.messages_sent;
        ++b.messages_received;
      }
    }
    for (int t : st.receives) {
      const task& tk = s.tasks[std::size_t(t)];
      const piece_view& p = pieces[std::size_t(plan.message_of[std::size_t(t)])][std::size_t(plan.piece_of[std::size_t(t)])];
      composite_piece<Accum, Wire>(buffers[std::size_t(tk.dst)].view(), p, tk.src_in_front);
    }
  }
  return buffers;
}

// The final image: each owner region copied from its owner's buffer;
// pixels no owner covers (empty tiles) are transparent.
template <pixel_format Accum>
[[nodiscard]] image<Accum> assemble(const schedule& s, const std::vector<image<Accum>>& buffers) {
  image<Accum> out(s.width, s.height);
  for (const owner_region& o : s.owners) {
    const auto& b = buffers[std::size_t(o.owner)];
    const rect r = intersect(o.region, b.bounds());
    if (!r.empty()) copy_pixels(b.view().subview(r), out.view());
  }
  return out;
}

// run() then assemble().
template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, class In>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, std::span<const image_view<const In>> partials,
                                     const engine_options& options = {}) {
  return assemble(s, run<Accum, Wire, In>(l, s, partials, options));
}

template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, pixel_format In>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, const std::vector<image<In>>& partials,
                                     const engine_options& options = {}) {
  std::vector<image_view<const In>> views;
  views.reserve(partials.size());
  for (const auto& p : partials) views.push_back(p.const_view());
  return composite<Accum, Wire, In>(l, s, std::span<const image_view<const In>>(views), options);
}

}  // namespace serial
}  // namespace dsh
