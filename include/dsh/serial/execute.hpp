// dsh/serial/execute.hpp — the in-process engine: runs a schedule over n
// partial images in memory.
//
// The reference engine for tests, and how benchmarks separate compute from
// communication. Each rank gets a working buffer in Accum (float by default)
// covering everything it will hold, and its part of the schedule compiled
// (dsh/program.hpp); then the one executor (dsh/executor.hpp) that the MPI
// engine runs over MPI runs every rank here over a loopback
// (dsh/serial/loopback.hpp): the same messages (dsh/wire.hpp: one per (src,
// dst, stage), pieces in Wire, raw or active runs), the same dataflow, the
// received pieces applied in the canonical order with the blend policy
// (dsh/blend.hpp; over_blend by default). So for the same schedule and
// options the two engines produce bitwise identical images, and every run,
// in whatever order its ranks progress, gives the same bits. Compositing
// runs with float subnormals flushed to zero (x86 FTZ/DAZ), which keeps the
// kernels at full speed on faint data (dsh/detail/denormals.hpp).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/executor.hpp"
#include "dsh/encoding.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/program.hpp"
#include "dsh/schedule.hpp"
#include "dsh/serial/loopback.hpp"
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
  // The order ranks progress in: 0, rank by rank, each reporting every
  // receive completed so far; otherwise drawn from this seed (a random rank
  // with completed receives reports a random non-empty part of them), to
  // show that the executor's result does not depend on arrival order.
  unsigned progress_seed = 0;
  // The wire stage by stage (dsh/executor.hpp), as the MPI engine by default.
  bool wire_in_stage_order = true;
  // Tags repeat every this many stages (the MPI engine's period by default;
  // a short one makes stages share tags, which the dataflow must order).
  int tag_period = exchange_tag_period;
};

namespace serial {

namespace detail {
// The executor's failures in process: thrown where they happen (no rank
// waits for another to hear of them).
struct throwing_failures {
  [[nodiscard]] bool any() const noexcept { return false; }
  template <class Fn>
  void attempt(Fn&& fn, int) {
    fn();
  }
  [[noreturn]] void peer_failed() { throw error(-1, "exchange", "", "internal: an empty message in process"); }
  [[noreturn]] void stalled() { throw error(-1, "schedule", "", "internal: the dataflow stalled with pieces or sends left"); }
};
}  // namespace detail

// Runs s and returns every rank's working buffer after the last stage.
// partials[q] must cover layout rect q; only pixels inside it are used.
// If per_rank is given it receives every rank's traffic.
template <compositing_pixel Accum = rgba32f, compositing_pixel Wire = Accum, class In, blend_policy Blend = over_blend>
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
  detail::throwing_failures failures;  // errors are thrown where they happen: nothing is held for other ranks
  loopback net(n);
  std::vector<loopback::endpoint> ends;
  std::vector<exchange_program> programs(static_cast<std::size_t>(n));
  std::vector<exchange_state> states(static_cast<std::size_t>(n));
  std::vector<partial_source<Accum>> sources(static_cast<std::size_t>(n));
  using run_type = exchange_run<Wire, Accum, Blend, loopback::endpoint, detail::throwing_failures>;
  std::vector<run_type> runs;
  ends.reserve(std::size_t(n));
  runs.reserve(std::size_t(n));
  const executor_options eo{options.encoding, 7000, options.tag_period, options.wire_in_stage_order};
  const dsh::detail::flush_guard no_subnormals;
  for (int q = 0; q < n; ++q) {
    const std::size_t i = std::size_t(q);
    compile_exchange<Wire>(programs[i], l, s, q, options.tag_period);
    states[i].template reserve<Wire>(programs[i]);
    ends.emplace_back(net, q);
    const partial_source<Accum>* source = nullptr;
    if constexpr (float_partials) {
      if (partial_fill) {
        const image_view<const In>& p = partials[i];
        sources[i] = partial_source<Accum>{p.subview(intersect(l.rects[i], p.bounds())), &fills[i]};
        source = &sources[i];
      }
    }
    runs.emplace_back(programs[i], states[i], s, buffers[i].view(), source, eo, ends[i], failures);
  }
  for (run_type& r : runs) r.start();
  std::mt19937 rng(options.progress_seed);
  std::vector<std::pair<std::size_t, std::size_t>> now;
  std::vector<int> waiting;
  for (;;) {
    waiting.clear();
    for (int q = 0; q < n; ++q)
      if (!net.completed(q).empty()) waiting.push_back(q);
    if (waiting.empty()) break;
    if (options.progress_seed == 0) {
      for (const int q : waiting) {
        now.clear();
        now.swap(net.completed(q));  // reported receives may complete more at once
        for (const auto& [slot, bytes] : now) runs[std::size_t(q)].arrived(slot, bytes);
        runs[std::size_t(q)].resume();
      }
      continue;
    }
    const int q = waiting[rng() % waiting.size()];
    auto& done = net.completed(q);
    std::shuffle(done.begin(), done.end(), rng);
    const std::size_t take = 1 + rng() % done.size();
    now.assign(done.end() - std::ptrdiff_t(take), done.end());
    done.resize(done.size() - take);
    for (const auto& [slot, bytes] : now) runs[std::size_t(q)].arrived(slot, bytes);
    runs[std::size_t(q)].resume();
  }
  if (per_rank) per_rank->assign(std::size_t(n), traffic{});
  for (int q = 0; q < n; ++q) {
    const traffic t = runs[std::size_t(q)].finish();
    if (per_rank) (*per_rank)[std::size_t(q)] = t;
  }
  if (net.unmatched()) throw error(-1, "schedule", "", "internal: messages left unmatched after the run");
  return buffers;
}

// The final image: each owner region copied from its owner's buffer;
// pixels no owner covers (empty tiles) are the identity (transparent).
template <compositing_pixel Accum, blend_policy Blend = over_blend>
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
template <compositing_pixel Accum = rgba32f, compositing_pixel Wire = Accum, class In, blend_policy Blend = over_blend>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, std::span<const image_view<const In>> partials,
                                     const engine_options& options = {}) {
  return assemble<Accum, Blend>(s, run<Accum, Wire, In, Blend>(l, s, partials, options));
}

template <compositing_pixel Accum = rgba32f, compositing_pixel Wire = Accum, compositing_pixel In, blend_policy Blend = over_blend>
[[nodiscard]] image<Accum> composite(const layout& l, const schedule& s, const std::vector<image<In>>& partials,
                                     const engine_options& options = {}) {
  std::vector<image_view<const In>> views;
  views.reserve(partials.size());
  for (const auto& p : partials) views.push_back(p.const_view());
  return composite<Accum, Wire, In, Blend>(l, s, std::span<const image_view<const In>>(views), options);
}

}  // namespace serial
}  // namespace dsh
