// dsh/mpi/frame_buffers.hpp — what a compositor frame returns, and every
// large buffer it works in: kept from frame to frame (a renderer that
// composites frame after frame allocates only when sizes grow) and sized all
// at once before any pixel moves, so that one agreement covers running out
// of memory anywhere in the frame (dsh/mpi/compositor.hpp, step 4).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <vector>

#include "dsh/any_image.hpp"
#include "dsh/blend.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/frame_stats.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/roles.hpp"
#include "dsh/schedule.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh::mpi {

struct frame {
  any_image final_image;       // gather: the whole screen on the root (options.final_format), empty elsewhere
  // distributed: this rank's final regions (bounds = region), background
  // included; the ranks' regions cover the screen, each pixel once: its
  // owner regions in the schedule, then the pixels no owner region covers
  // that it takes (dsh/unowned.hpp)
  std::vector<any_image> owned;
  frame_stats stats;
};

// The format tag of a partial's pixel type (a user-defined one composites in float).
template <class In>
[[nodiscard]] constexpr format format_of_input() noexcept {
  if constexpr (is_builtin_format_v<In>) return format_of<In>();
  else return format::rgba32f;
}

struct frame_buffers {
  image<rgba32f> working;  // the working buffer
  image<rgba8> working8;   // the working buffer on the native 8-bit path (options.native_rgba8)
  exchange_workspace exchange;
  gather_workspace gather;
  fill_plan fill;  // this frame's, kept for its allocations
  // The compiled part of this rank's frame (its buffer hull, fill plan and
  // exchange program), valid for the plan last reserved for while `compiled`.
  rect hull{};
  bool compiled = false;
  format compiled_input = format::rgba32f;
  std::vector<std::size_t> root_gather_sizes;  // the root's, when its plan does not hold every owner region
  std::vector<rect> owned;                // this rank's owner regions, while sizing its gather message
  std::optional<rect> fill_clip;          // what `fill` was clipped to on a gathering root's kept canvas

  // Sizes every buffer for rank me's part of running s and gathering (or
  // keeping) its result: the working buffer (a gathering root's covers the
  // screen and becomes the final image, so its own tiles are never copied),
  // the exchange's and the gather's message buffers, and the root's final
  // image in f (with `gather_sizes`, each rank's gather message size, when
  // the root's plan does not hold every owner region). Throws the error rank
  // me reports: the step that ran out of memory, with its size when known.
  // With plan_unchanged (the plan of the last call, with the same options
  // and input format) the compiled part is kept: a steady frame allocates nothing.
  // roles: rank me's in this frame (roles_of, dsh/mpi/roles.hpp).
  template <class In, blend_policy Blend>
  void reserve(const options& o, const frame_roles& roles, const layout& l, const schedule& s, int me, int n, frame& f,
               const std::vector<std::size_t>* gather_sizes = nullptr, bool plan_unchanged = false) {
    const char* step = "working buffer";
    std::size_t bytes = 0;
    try {
      const bool recompile = !(plan_unchanged && compiled && compiled_input == format_of_input<In>());
      if (recompile) {
        compiled = false;
        hull = buffer_hull(l, s, me);
      }
      const bool root_gathers = roles.root;
      const rect r = root_gathers ? l.screen() : hull;
      const bool native = roles.composites_in_rgba8;
      const format accum = native ? format::rgba8 : format::rgba32f;
      bytes = std::size_t(r.area()) * bytes_per_pixel(accum);
      // A gathering root's result in the buffer's format is its working
      // buffer, handed over to f at the end of the frame (gather.hpp): take
      // last frame's back, so that a renderer reusing f allocates the screen
      // once, not per frame (at 512x512 a fresh 4 MB buffer costs more than
      // the whole plan phase).
      auto reuse_result = [&]<class Accum>(image<Accum>& buffer) {
        constexpr format a = format_of<Accum>();
        if (roles.result_is_buffer && f.final_image.format() == a && !f.final_image.elsewhere() &&
            f.final_image.as<Accum>().pixels().size() > buffer.pixels().size())
          std::swap(buffer, f.final_image.as<Accum>());
        buffer.reshape(r);
      };
      if (native)
        reuse_result(working8);
      else
        reuse_result(working);
      step = "exchange buffers";
      bytes = 0;
      constexpr bool fills_regions = std::is_same_v<In, rgba32f>;
      // A gathering root whose buffer is last frame's final image (its canvas,
      // gather.hpp), with a transparent background: outside last frame's
      // drawn bounds that image holds the identity already, so its fill
      // (which with the result in the buffer's format covers the root's
      // owner regions) is clipped to those and
      // this frame's drawn bounds, where stale or new pixels may be.
      std::optional<rect> canvas_clip;
      if (roles.result_is_buffer && (fills_regions || native) && Blend::is_identity(o.background)) {
        const std::uint64_t id = native ? working8.storage() : working.storage();
        const bool was_identity = std::all_of(gather.canvas_background.begin(), gather.canvas_background.end(),
                                              [](std::byte b) { return b == std::byte{0}; });
        if (id != 0 && gather.canvas == id && gather.canvas_screen == l.screen() &&
            gather.canvas_format == accum && was_identity)
          canvas_clip = unite(detail::drawn_bounds(l), gather.canvas_drawn);
      }
      if ((recompile || canvas_clip != fill_clip) && (fills_regions || native)) {
        fill = plan_fill(l, s, me);
        // Only a gathering root's result in the buffer's format (the buffer
        // itself) is read outside the drawn bounds at the end (gather.hpp);
        // elsewhere, when none of this rank's tasks reaches outside them
        // either, the buffer is never read there, so it need not be filled there.
        if (!roles.result_is_buffer) {
          clip_fill_to_drawn(l, s, me);
        } else if (canvas_clip) {
          std::vector<rect> clipped = detail::clip_regions(fill.regions, *canvas_clip);
          fill.regions.swap(clipped);
        }
        fill_clip = canvas_clip;
      }
      if (recompile) visit_format(o.wire, [&]<class W>() { reserve_exchange<W>(exchange, l, s, me); });
      step = "gather buffers";
      if (o.result.gather)
        visit_format(o.final_format, [&]<class Final>() {
          if (native)
            reserve_gather<Final, Blend, rgba8>(gather, l, s, me, n, o.result.root, o.background, f.final_image,
                                                gather_sizes, o.max_message_bytes, o.collective_gather_from);
          else
            reserve_gather<Final, Blend>(gather, l, s, me, n, o.result.root, o.background, f.final_image, gather_sizes,
                                         o.max_message_bytes, o.collective_gather_from);
        });
      compiled = true;
      compiled_input = format_of_input<In>();
    } catch (...) {
      throw detail::current_error(me, step, bytes);
    }
  }

 private:
  void clip_fill_to_drawn(const layout& l, const schedule& s, int me) {
    const rect drawn = detail::drawn_bounds(l);
    for (const task& t : s.tasks)
      if ((t.src == me || t.dst == me) && !drawn.contains(t.region) && !t.region.empty()) return;
    std::vector<rect> clipped = detail::clip_regions(fill.regions, drawn);
    fill.regions.swap(clipped);
  }
};

}  // namespace dsh::mpi
