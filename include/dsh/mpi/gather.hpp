// dsh/mpi/gather.hpp — the end of a frame: the background composited behind
// every final pixel once, by the rank that holds it, in float; then the
// owners' regions rounded once to the final format and sent to the root
// (raw or active runs), or kept as this rank's pieces (distributed result).
//
// The root's buffer covers the screen and already holds its own regions: it
// receives the others' into the final image and sets what no owner covers
// to the background. With an rgba32f result the buffer itself becomes the
// final image (swapped, not copied; the old image is the next frame's buffer).
// Messages of any size go in chunks (dsh/mpi/chunked.hpp); a rank that
// failed sends an empty message, and a failed root still receives every
// message, so the ranks reach their next collective and agree there.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "dsh/any_image.hpp"
#include "dsh/blend.hpp"
#include "dsh/byte_buffer.hpp"
#include "dsh/convert.hpp"
#include "dsh/encoding.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/schedule.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"

namespace dsh::mpi {

// Buffers kept between frames.
struct gather_workspace {
  byte_buffer message;
  std::vector<byte_buffer> in;
  std::vector<rgba32f> background_row;
  image<rgba32f> region;  // one owner region with its background, when it reaches past the buffer
};

// v's pixels in regions = Blend(pixel in front, background behind), in place.
// A transparent background over_blend leaves alone (nothing to do).
template <blend_policy Blend>
void composite_background(image_view<rgba32f> v, std::span<const rect> regions, const rgba32f& background,
                          std::vector<rgba32f>& row) {
  if (Blend::is_identity(background)) return;
  for (const rect& region : regions) {
    const rect r = intersect(region, v.bounds());
    if (r.empty()) continue;
    row.assign(std::size_t(r.width()), background);
    for (int y = r.y0; y < r.y1; ++y) Blend::template into_front<rgba32f, rgba32f>(v.row(y, r.x0, r.x1), row);
  }
}

namespace detail {
// Sets every pixel of img that no owner region covers to `value`.
template <pixel_format P>
void fill_uncovered(image_view<P> img, const schedule& s, const P& value) {
  std::int64_t covered = 0;
  for (const owner_region& o : s.owners) covered += o.region.area();
  if (covered == img.bounds().area()) return;  // owner regions are disjoint and inside the screen
  const rect b = img.bounds();
  std::vector<std::vector<std::pair<int, int>>> spans(static_cast<std::size_t>(b.height()));
  for (const owner_region& o : s.owners)
    for (int y = o.region.y0; y < o.region.y1; ++y) spans[std::size_t(y - b.y0)].emplace_back(o.region.x0, o.region.x1);
  for (int y = b.y0; y < b.y1; ++y) {
    auto& row_spans = spans[std::size_t(y - b.y0)];
    std::sort(row_spans.begin(), row_spans.end());
    const auto row = img.row(y);
    int x = b.x0;
    for (const auto& [a, e] : row_spans) {
      std::fill(row.begin() + (x - b.x0), row.begin() + (a - b.x0), value);
      x = e;
    }
    std::fill(row.begin() + (x - b.x0), row.end(), value);
  }
}
}  // namespace detail

namespace detail {
inline std::vector<std::vector<rect>> regions_by_owner(const schedule& s, int n) {
  std::vector<std::vector<rect>> regions(static_cast<std::size_t>(n));
  for (const owner_region& o : s.owners) regions[std::size_t(o.owner)].push_back(o.region);
  return regions;
}
}  // namespace detail

// Sizes ws (and, on the root, out) for gathering s's owner regions in Final
// to root: after it, the gather allocates nothing large (see reserve_exchange).
template <pixel_format Final, blend_policy Blend = over_blend>
void reserve_gather(gather_workspace& ws, const layout& l, const schedule& s, int me, int n, int root,
                    const rgba32f& background, any_image& out) {
  const std::vector<std::vector<rect>> regions = detail::regions_by_owner(s, n);
  int widest = 0;
  for (const owner_region& o : s.owners) widest = std::max(widest, o.region.width());
  if (!Blend::is_identity(background)) ws.background_row.reserve(std::size_t(widest));
  if (me != root) {
    const std::vector<rect>& mine = regions[std::size_t(me)];
    if (mine.empty()) return;
    ws.message.reserve(detail::message_capacity<Final>(mine));
    if (Blend::is_identity(background)) return;
    rect largest{};
    for (const rect& r : mine)
      if (r.area() > largest.area()) largest = r;
    if (largest.area() > ws.region.bounds().area()) ws.region.reshape(largest);
    return;
  }
  if (ws.in.size() < std::size_t(n)) ws.in.resize(std::size_t(n));
  for (int q = 0; q < n; ++q)
    if (q != root && !regions[std::size_t(q)].empty()) ws.in[std::size_t(q)].reserve(max_message_bytes<Final>(regions[std::size_t(q)]));
  if constexpr (!std::is_same_v<Final, rgba32f>) out.emplace<Final>().reshape(l.screen());
}

// Collective: gathers s's owner regions of every rank's `buffer` to `root`
// as an image<Final> of the whole screen in `out` (root) or an empty image
// (elsewhere). The root's buffer must cover the screen; ws (and out) must be
// reserved (reserve_gather). Failures are held in `failure`, for the caller
// to agree on (the compositor does so in its frame statistics). Every final
// pixel is written once: the root's own from its buffer (in place with an
// rgba32f result), the others' from their messages, the background where no
// owner draws. Returns the bytes this rank copied (dsh/traffic.hpp).
template <pixel_format Final, blend_policy Blend = over_blend>
std::int64_t gather(MPI_Comm comm, const layout& l, const schedule& s, image<rgba32f>& buffer, int root, encoding enc,
            const rgba32f& background, any_image& out, gather_workspace& ws, held_failure& failure,
            std::size_t chunk_limit = default_max_message_bytes, int tag = 6001) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const std::vector<std::vector<rect>> regions = detail::regions_by_owner(s, n);
  std::int64_t copied = 0;
  if (me != root) {
    out = any_image();
    const std::vector<rect>& mine = regions[std::size_t(me)];
    if (mine.empty()) return 0;
    attempt(failure, me, "gather", [&] {
      std::vector<Final> scratch;
      if (Blend::is_identity(background)) {
        build_message<Final, rgba32f, Blend>(ws.message, buffer.const_view(), mine, enc, scratch);
        return;
      }
      // The background goes in place, as on the root (the buffer is not
      // read again this frame). An owner region that reaches past this
      // rank's buffer (pixels nobody drew, which get the background too)
      // goes through a region-sized float copy.
      start_message(ws.message, mine.size(), max_message_bytes<Final>(mine));
      for (const rect& r : mine) {
        if (buffer.bounds().contains(r)) {
          composite_background<Blend>(buffer.view(), std::span<const rect>(&r, 1), background, ws.background_row);
          append_piece<Final, rgba32f, Blend>(ws.message, buffer.const_view().subview(r), r, enc, scratch);
          continue;
        }
        ws.region.reshape(r);
        std::fill(ws.region.pixels().begin(), ws.region.pixels().end(), Blend::template identity<rgba32f>());
        copied += copy_pixels(buffer.const_view(), ws.region.view()).area() * std::int64_t(sizeof(rgba32f));
        composite_background<Blend>(ws.region.view(), std::span<const rect>(&r, 1), background, ws.background_row);
        append_piece<Final, rgba32f, Blend>(ws.message, ws.region.const_view(), r, enc, scratch);
      }
    });
    chunked_sends send(comm, tag, chunk_limit);
    if (failure.any()) {
      send.post(nullptr, 0, root);
    } else {
      send.post(ws.message.data(), ws.message.size(), root);
    }
    send.wait();
    return copied;
  }
  if (ws.in.size() < std::size_t(n)) ws.in.resize(std::size_t(n));
  chunked_receives in(comm, tag, chunk_limit);
  std::vector<int> from;
  for (int q = 0; q < n; ++q) {
    if (q == root || regions[std::size_t(q)].empty()) continue;
    const std::size_t bytes = max_message_bytes<Final>(regions[std::size_t(q)]);
    ws.in[std::size_t(q)].resize(bytes);  // within what reserve_gather reserved
    in.post(ws.in[std::size_t(q)].data(), bytes, q);
    from.push_back(q);
  }
  // The final image: the buffer itself (float), or the root's regions rounded once.
  image_view<Final> screen;
  attempt(failure, me, "gather", [&] {
    composite_background<Blend>(buffer.view(), regions[std::size_t(me)], background, ws.background_row);  // the screen
    if constexpr (std::is_same_v<Final, rgba32f>) {
      screen = buffer.view();
    } else {
      image<Final>& img = out.emplace<Final>();
      img.reshape(l.screen());
      for (const rect& r : regions[std::size_t(me)])
        copied += copy_pixels(buffer.const_view().subview(intersect(r, buffer.bounds())), img.view()).area() *
                  std::int64_t(sizeof(Final));
      screen = img.view();
    }
    detail::fill_uncovered<Final>(screen, s, convert<Final, rgba32f>(background));
  });
  // Chunks complete as MPI_Waitsome reports them: one call can complete many
  // messages (and SimGrid's Waitany costs O(pending) per call, O(n^2) for a gather).
  while (in.wait_some([&](std::size_t slot, std::size_t bytes) {
    const int q = from[slot];
    if (bytes == 0) {  // rank q failed
      failure.peer = true;
      return;
    }
    attempt(failure, me, "gather", [&] {
      const std::span<const std::byte> msg(ws.in[std::size_t(q)].data(), bytes);
      for (const piece_view& p : parse_message<Final>(msg, regions[std::size_t(q)], q)) {
        copy_piece<Final, Final, Blend>(screen, p);
        copied += p.region.area() * std::int64_t(sizeof(Final));
      }
    });
  })) {
  }
  if constexpr (std::is_same_v<Final, rgba32f>) {
    image<rgba32f>& img = out.emplace<rgba32f>();
    std::swap(buffer, img);
  }
  return copied;
}

// Collective: the gather above with its errors made collective (two one-int
// MPI_Allreduce: after sizing the buffers and at the end), so a failure on
// any rank is the same dsh::error on every rank.
template <pixel_format Final, blend_policy Blend = over_blend>
std::int64_t gather(MPI_Comm comm, const layout& l, const schedule& s, image<rgba32f>& buffer, int root, encoding enc,
            const rgba32f& background, any_image& out, gather_workspace& ws, int tag = 6001,
            std::size_t chunk_limit = default_max_message_bytes) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  held_failure failure;
  attempt(failure, me, "gather buffers", [&] {
    detail::check_chunk_limit(chunk_limit);
    reserve_gather<Final, Blend>(ws, l, s, me, n, root, background, out);
  });
  agree(comm, failure.own);
  const std::int64_t copied = gather<Final, Blend>(comm, l, s, buffer, root, enc, background, out, ws, failure, chunk_limit, tag);
  agree(comm, failure.own);
  return copied;
}

// This rank's owner regions of `buffer`, background composited, as images of
// format Final (reusing `pieces`' images where it can). Returns the bytes
// copied (dsh/traffic.hpp).
template <pixel_format Final, blend_policy Blend = over_blend>
std::int64_t keep_owned(const schedule& s, int me, image<rgba32f>& buffer, const rgba32f& background,
                std::vector<any_image>& pieces, gather_workspace& ws) {
  std::vector<rect> mine;
  for (const owner_region& o : s.owners)
    if (o.owner == me) mine.push_back(o.region);
  composite_background<Blend>(buffer.view(), mine, background, ws.background_row);
  pieces.resize(mine.size());
  const Final outside = convert<Final, rgba32f>(background);  // owner pixels its buffer does not cover hold nothing
  std::int64_t copied = 0;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    image<Final>& piece = pieces[i].emplace<Final>();
    piece.reshape(mine[i]);
    const rect inside = intersect(mine[i], buffer.bounds());
    if (inside != mine[i]) std::fill(piece.pixels().begin(), piece.pixels().end(), outside);
    copied += copy_pixels(buffer.const_view(), piece.view()).area() * std::int64_t(sizeof(Final));
  }
  return copied;
}

}  // namespace dsh::mpi
