// dsh/serial/execute.hpp — the in-process engine: runs a schedule over n
// partial images in memory.
//
// The reference engine for tests, and how benchmarks separate compute from
// communication. Each rank gets a working buffer in Accum (float by default)
// covering everything it will hold; every task's region is packed into Wire
// (as it would be sent) and composited into the receiver. Stages, canonical
// receive order and packing are the ones the MPI engine uses, so for the same
// schedule the two produce bitwise identical images, and every run of this
// engine gives the same bits.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "dsh/detail/execution.hpp"
#include "dsh/detail/pieces.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh::serial {

// Runs s and returns every rank's working buffer after the last stage.
// partials[q] must cover layout rect q; only pixels inside it are used.
template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, class In>
[[nodiscard]] std::vector<image<Accum>> run(const layout& l, const schedule& s,
                                            std::span<const image_view<const In>> partials) {
  const int n = l.size();
  if (int(partials.size()) != n)
    throw error(-1, "partials", std::to_string(partials.size()) + " images",
                "expected one partial image per rank (" + std::to_string(n) + ")");
  if (s.ranks != n) throw error(-1, "schedule.ranks", std::to_string(s.ranks), "the layout has " + std::to_string(n) + " ranks");
  const std::vector<rect> hull = detail::buffer_hulls(l, s);
  std::vector<image<Accum>> buffers;
  buffers.reserve(std::size_t(n));
  for (int q = 0; q < n; ++q) {
    const rect& r = l.rects[std::size_t(q)];
    const image_view<const In>& v = partials[std::size_t(q)];
    if (!v.bounds().contains(r))
      throw error(q, "partials[" + std::to_string(q) + "].bounds", to_string(v.bounds()),
                  "does not cover the rank's rect " + to_string(r));
    buffers.emplace_back(hull[std::size_t(q)]);
    if (!r.empty()) copy_pixels(v.subview(r), buffers.back().view());
  }
  std::vector<std::vector<Wire>> pieces(s.tasks.size());
  for (const detail::stage_tasks& st : detail::stage_order(s, l.order)) {
    for (int ti : st.sends) {
      const task& t = s.tasks[std::size_t(ti)];
      pieces[std::size_t(ti)].resize(std::size_t(t.region.area()));
      detail::pack_region<Wire, Accum>(buffers[std::size_t(t.src)].const_view(), t.region, pieces[std::size_t(ti)]);
    }
    for (int ti : st.receives) {
      const task& t = s.tasks[std::size_t(ti)];
      detail::composite_piece<Accum, Wire>(buffers[std::size_t(t.dst)].view(), t.region,
                                           std::span<const Wire>(pieces[std::size_t(ti)]), t.src_in_front);
      pieces[std::size_t(ti)] = {};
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
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s,
                                     std::span<const image_view<const In>> partials) {
  return assemble(s, run<Accum, Wire, In>(l, s, partials));
}

template <pixel_format Accum = rgba32f, pixel_format Wire = Accum, pixel_format In>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, const std::vector<image<In>>& partials) {
  std::vector<image_view<const In>> views;
  views.reserve(partials.size());
  for (const auto& p : partials) views.push_back(p.const_view());
  return composite<Accum, Wire, In>(l, s, std::span<const image_view<const In>>(views));
}

}  // namespace dsh::serial
