// dsh/serial/execute.hpp — the in-process engine: runs a schedule over n
// partial images in memory.
//
// The reference engine for tests, and how benchmarks separate compute from
// communication. Each rank gets a working buffer in Accum (float by default)
// covering everything it will hold. Every stage builds the same messages the
// MPI engine sends (dsh/wire.hpp: one per (src, dst, stage), pieces in Wire,
// raw or active runs) and applies the received pieces in the canonical order
// with the blend policy (dsh/blend.hpp; over_blend by default). So for the same schedule and options the two engines
// produce bitwise identical images, and every run gives the same bits.
// Compositing runs with float subnormals flushed to zero (x86 FTZ/DAZ), which
// keeps the kernels at full speed on faint data (dsh/detail/denormals.hpp).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/encoding.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/traffic.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh {

struct engine_options {
  dsh::encoding encoding = dsh::encoding::active_runs;  // the most a piece may use (dsh/encoding.hpp)
  // Run as the MPI compositor does with float partials: each buffer holds
  // only plan_fill's regions and send-only pieces are read from the
  // partials. The other buffer pixels are set to NaN first, so reading one
  // shows in the result. Same image and traffic as the full fill. Needs
  // Accum = In = rgba32f (ignored otherwise).
  bool partial_fill = false;
};

namespace serial {

// Runs s and returns every rank's working buffer after the last stage.
// partials[q] must cover layout rect q; only pixels inside it are used.
// If per_rank is given it receives every rank's traffic.
template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, class In, blend_policy Blend = over_blend>
[[nodiscard]] std::vector<image<Accum>> run(const layout& l, const schedule& s,
                                            std::span<const image_view<const In>> partials,
                                            const engine_options& options = {}, std::vector<traffic>* per_rank = nullptr) {
  const int n = l.size();
  if (int(partials.size()) != n)
    throw error(-1, "partials", std::to_string(partials.size()) + " images",
                "expected one partial image per rank (" + std::to_string(n) + ")");
  if (s.ranks != n) throw error(-1, "schedule.ranks", std::to_string(s.ranks), "the layout has " + std::to_string(n) + " ranks");
  const std::vector<rect> hull = buffer_hulls(l, s);
  constexpr bool float_partials = std::is_same_v<Accum, rgba32f> && std::is_same_v<std::remove_const_t<In>, rgba32f>;
  const bool partial_fill = float_partials && options.partial_fill;
  std::vector<image<Accum>> buffers;
  std::vector<fill_plan> fills(partial_fill ? std::size_t(n) : 0);
  buffers.reserve(std::size_t(n));
  for (int q = 0; q < n; ++q) {
    if constexpr (float_partials) {
      if (partial_fill) {
        fills[std::size_t(q)] = plan_fill(l, s, q);
        image<Accum> b(hull[std::size_t(q)]);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        std::fill(b.pixels().begin(), b.pixels().end(), rgba32f{nan, nan, nan, nan});
        fill_working_buffer<Accum, In, Blend>(b, l, hull[std::size_t(q)], q, partials[std::size_t(q)],
                                               std::span<const rect>(fills[std::size_t(q)].regions));
        buffers.push_back(std::move(b));
        continue;
      }
    }
    image<Accum> b;
    fill_working_buffer<Accum, In, Blend>(b, l, hull[std::size_t(q)], q, partials[std::size_t(q)]);
    buffers.push_back(std::move(b));
  }
  if (per_rank) per_rank->assign(std::size_t(n), traffic{});
  const detail::execution_plan plan = detail::plan_execution(s, l.order);
  const detail::flush_guard no_subnormals;
  std::vector<Wire> scratch;
  for (const detail::stage_plan& st : plan.stages) {
    // Every message of the stage is built from the buffers as they were at its start.
    std::vector<byte_buffer> bytes(st.messages.size());
    std::vector<std::vector<piece_view>> pieces(st.messages.size());
    for (std::size_t m = 0; m < st.messages.size(); ++m) {
      const detail::message_plan& mp = st.messages[m];
      const std::vector<rect> regions = detail::message_regions(s, mp);
      if constexpr (float_partials) {
        if (partial_fill) {
          const image_view<const In>& p = partials[std::size_t(mp.src)];
          const image_view<const Accum> own = p.subview(intersect(l.rects[std::size_t(mp.src)], p.bounds()));
          build_message<Wire, Accum, Blend>(bytes[m], buffers[std::size_t(mp.src)].const_view(), own, regions,
                                            detail::message_flags(mp, fills[std::size_t(mp.src)].from_partial),
                                            options.encoding, scratch);
        }
      }
      if (!partial_fill)
        build_message<Wire, Accum, Blend>(bytes[m], buffers[std::size_t(mp.src)].const_view(), regions, options.encoding,
                                          scratch);
      pieces[m] = parse_message<Wire>(bytes[m], regions, mp.src);
      if (per_rank) {
        std::int64_t px = 0;
        for (const rect& r : regions) px += r.area();
        traffic::count((*per_rank)[std::size_t(mp.src)], (*per_rank)[std::size_t(mp.dst)], px,
                       std::int64_t(bytes[m].size()));
      }
    }
    for (int t : st.receives) {
      const task& tk = s.tasks[std::size_t(t)];
      const piece_view& p = pieces[std::size_t(plan.message_of[std::size_t(t)])][std::size_t(plan.piece_of[std::size_t(t)])];
      composite_piece<Accum, Wire, Blend>(buffers[std::size_t(tk.dst)].view(), p, tk.src_in_front);
    }
  }
  return buffers;
}

// The final image: each owner region copied from its owner's buffer;
// pixels no owner covers (empty tiles) are the identity (transparent).
template <pixel_format Accum, blend_policy Blend = over_blend>
[[nodiscard]] image<Accum> assemble(const schedule& s, const std::vector<image<Accum>>& buffers) {
  image<Accum> out(s.width, s.height);
  std::fill(out.pixels().begin(), out.pixels().end(), Blend::template identity<Accum>());
  for (const owner_region& o : s.owners) {
    const auto& b = buffers[std::size_t(o.owner)];
    const rect r = intersect(o.region, b.bounds());
    if (!r.empty()) copy_pixels(b.view().subview(r), out.view());
  }
  return out;
}

// run() then assemble().
template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, class In, blend_policy Blend = over_blend>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, std::span<const image_view<const In>> partials,
                                     const engine_options& options = {}) {
  return assemble<Accum, Blend>(s, run<Accum, Wire, In, Blend>(l, s, partials, options));
}

template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, pixel_format In, blend_policy Blend = over_blend>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, const std::vector<image<In>>& partials,
                                     const engine_options& options = {}) {
  std::vector<image_view<const In>> views;
  views.reserve(partials.size());
  for (const auto& p : partials) views.push_back(p.const_view());
  return composite<Accum, Wire, In, Blend>(l, s, std::span<const image_view<const In>>(views), options);
}

}  // namespace serial
}  // namespace dsh
