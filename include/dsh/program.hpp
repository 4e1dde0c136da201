// dsh/program.hpp — one rank's part of a schedule, compiled once and run
// every frame that reuses the schedule.
//
// compile_exchange turns (layout, schedule, rank) into everything the
// executor (dsh/executor.hpp) needs that does not depend on the pixels: the
// dataflow (dsh::detail::plan_flow), every message's regions and size bound,
// and the starting values of the dataflow's counters. A run only copies
// those counters into its state (exchange_state, kept between frames for its
// allocations), so a frame with an unchanged plan allocates nothing. The
// same program runs over MPI (dsh/mpi/exchange.hpp) and in process
// (dsh/serial/execute.hpp, over dsh/serial/loopback.hpp).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "dsh/byte_buffer.hpp"
#include "dsh/detail/execution.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/wire.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh {

// Message tags are tag_base + stage modulo this (below MPI's guaranteed
// MPI_TAG_UB, 32767, with the MPI compositor's tag_base: dsh/mpi/tags.hpp).
inline constexpr int exchange_tag_period = 16000;

// Where a rank's outgoing pieces come from when its buffer holds only
// plan_fill's regions: the tasks the fill plan marks are read from `partial`,
// the rank's own image restricted to its layout rect.
template <compositing_pixel Accum>
struct partial_source {
  image_view<const Accum> partial;
  const fill_plan* fill = nullptr;
};

struct exchange_program {
  dsh::detail::rank_flow flow;
  std::vector<std::vector<rect>> in_regions, out_regions;  // per receive / send, in message order
  std::vector<std::size_t> in_bytes;                       // each receive's bound: its raw size in the wire format
  std::vector<std::size_t> out_capacity;                   // what building each send may take
  std::vector<std::int64_t> in_pixels, out_pixels;
  std::vector<std::vector<int>> pieces_of;                 // per receive, its pieces (indices into flow.pieces)
  // What each send and piece waits for at the start (a piece also for its
  // message; a send also for the earlier send with its peer and tag), the
  // send or receive waiting for each one's peer and tag to be free (-1:
  // none), and the sends ready at the start, last first (popped from the back).
  std::vector<int> send_waits, piece_waits, next_out, next_in, first_sends;
  std::size_t widest = 0, most_regions = 0;  // over the sends: the widest region, the most regions
};

namespace detail {
inline std::int64_t pixels_of(std::span<const rect> regions) {
  std::int64_t pixels = 0;
  for (const rect& r : regions) pixels += r.area();
  return pixels;
}
// What building a message of these regions may take: its raw size, plus
// what active runs can pass raw by within one row of a piece before the
// writer falls back to raw (dsh/wire.hpp).
template <compositing_pixel Wire>
[[nodiscard]] std::size_t message_capacity(std::span<const rect> regions) {
  int widest = 0;
  for (const rect& r : regions) widest = std::max(widest, r.width());
  return max_message_bytes<Wire>(regions) + (sizeof(Wire) + 4) * std::size_t(widest) + 32;
}
}  // namespace detail

// Rank me's part of s in wire format Wire, with the tag period of the
// transport it will run over.
template <compositing_pixel Wire>
void compile_exchange(exchange_program& p, const layout& l, const schedule& s, int me,
                      int tag_period = exchange_tag_period) {
  p.flow = dsh::detail::plan_flow(s, l.order, me, tag_period);
  const dsh::detail::rank_flow& flow = p.flow;
  const std::size_t n_in = flow.in.size(), n_out = flow.out.size(), n_pieces = flow.pieces.size();
  p.in_regions.resize(n_in);
  p.out_regions.resize(n_out);
  p.in_bytes.resize(n_in);
  p.out_capacity.resize(n_out);
  p.in_pixels.resize(n_in);
  p.out_pixels.resize(n_out);
  for (std::size_t m = 0; m < n_in; ++m) {
    p.in_regions[m] = dsh::detail::message_regions(s, flow.in[m].tasks);
    p.in_bytes[m] = max_message_bytes<Wire>(p.in_regions[m]);
    p.in_pixels[m] = detail::pixels_of(p.in_regions[m]);
  }
  p.widest = p.most_regions = 0;
  for (std::size_t m = 0; m < n_out; ++m) {
    p.out_regions[m] = dsh::detail::message_regions(s, flow.out[m].tasks);
    p.out_capacity[m] = detail::message_capacity<Wire>(p.out_regions[m]);
    p.out_pixels[m] = detail::pixels_of(p.out_regions[m]);
    p.most_regions = std::max(p.most_regions, p.out_regions[m].size());
    for (const rect& r : p.out_regions[m]) p.widest = std::max(p.widest, std::size_t(r.width()));
  }
  p.send_waits = flow.send_waits;
  p.piece_waits = flow.piece_waits;
  p.next_out.assign(n_out, -1);
  p.next_in.assign(n_in, -1);
  for (std::size_t m = 0; m < n_out; ++m)
    if (flow.out_after[m] >= 0) {
      p.next_out[std::size_t(flow.out_after[m])] = int(m);
      ++p.send_waits[m];
    }
  for (std::size_t m = 0; m < n_in; ++m)
    if (flow.in_after[m] >= 0) p.next_in[std::size_t(flow.in_after[m])] = int(m);
  p.pieces_of.assign(n_in, {});
  for (std::size_t q = 0; q < n_pieces; ++q) {
    p.pieces_of[std::size_t(flow.pieces[q].message)].push_back(int(q));
    ++p.piece_waits[q];
  }
  p.first_sends.clear();
  for (std::size_t m = n_out; m-- > 0;)  // popped from the back: stage order first
    if (p.send_waits[m] == 0) p.first_sends.push_back(int(m));
}

// What one run of a program changes, and its message buffers: kept between
// frames for their allocations.
struct exchange_state {
  std::vector<byte_buffer> in, out;  // one per receive / send of the program
  std::vector<int> send_waits, piece_waits, ready_sends, ready_pieces, in_of_slot;
  std::vector<char> in_posted, posted, flags;
  std::vector<std::size_t> chained;
  std::vector<std::vector<piece_view>> parsed;
  std::vector<rgba32f> scratch32;
  std::vector<rgba16f> scratch16;
  std::vector<rgba8> scratch8;
  std::vector<rgbz32f> scratchz32;
  std::vector<rgb8z32f> scratchz8;
  std::vector<rgb8z24> scratchz24;

  template <compositing_pixel Wire>
    requires(is_builtin_format_v<Wire> || std::is_same_v<Wire, rgbz32f> || std::is_same_v<Wire, rgb8z32f> ||
             std::is_same_v<Wire, rgb8z24>)
  [[nodiscard]] std::vector<Wire>& scratch() noexcept {
    if constexpr (std::is_same_v<Wire, rgba8>) return scratch8;
    else if constexpr (std::is_same_v<Wire, rgba16f>) return scratch16;
    else if constexpr (std::is_same_v<Wire, rgbz32f>) return scratchz32;
    else if constexpr (std::is_same_v<Wire, rgb8z32f>) return scratchz8;
    else if constexpr (std::is_same_v<Wire, rgb8z24>) return scratchz24;
    else return scratch32;
  }

  // Room for every run of p (in wire format Wire) without allocating, but
  // for a message that needs more than its bound (none does) or an error.
  template <compositing_pixel Wire>
  void reserve(const exchange_program& p) {
    const std::size_t n_in = p.flow.in.size(), n_out = p.flow.out.size(), n_pieces = p.flow.pieces.size();
    if (in.size() < n_in) in.resize(n_in);
    if (out.size() < n_out) out.resize(n_out);
    for (std::size_t i = 0; i < n_in; ++i) in[i].reserve(p.in_bytes[i]);
    for (std::size_t i = 0; i < n_out; ++i) out[i].reserve(p.out_capacity[i]);
    send_waits.reserve(n_out);
    piece_waits.reserve(n_pieces);
    ready_sends.reserve(n_out);
    ready_pieces.reserve(n_pieces);
    in_of_slot.reserve(n_in);
    in_posted.reserve(n_in);
    posted.reserve(n_out);
    flags.reserve(p.most_regions);
    chained.reserve(n_in + 1);
    if (parsed.size() < n_in) parsed.resize(n_in);
    for (std::size_t m = 0; m < n_in; ++m) parsed[m].reserve(p.in_regions[m].size());
    scratch<Wire>().reserve(p.widest);
  }
};

}  // namespace dsh
