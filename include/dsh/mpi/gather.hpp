// dsh/mpi/gather.hpp — the end of a frame: the background composited behind
// every final pixel once, by the rank that holds it, in the working buffer's
// format (float, or rgba8 on the native 8-bit path); then the owners' regions
// rounded once to the final format and sent to the root (raw or active runs),
// or kept as this rank's pieces (distributed result).
//
// The root's buffer covers the screen and already holds its own regions: it
// receives the others' into the final image and sets what no owner covers
// to the background. Each message names the regions it carries (a trailer
// after its pieces), so the root places them without the sender's plan: a
// root that plans only its own tiles learns just each rank's message size
// beforehand (gather_message_sizes, one MPI_Gather of an integer). With a result in the buffer's format the buffer
// itself becomes the final image (swapped, not copied; the old image is the next frame's buffer).
// Messages of any size go in chunks (dsh/mpi/chunked.hpp); a rank that
// failed sends an empty message, and a failed root still receives every
// message, so the ranks reach their next collective and agree there.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <cstring>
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
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/tags.hpp"
#include "dsh/schedule.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"

namespace dsh::mpi {


// Buffers kept between frames.
struct gather_workspace {
  byte_buffer message;
  std::vector<byte_buffer> in;
  std::vector<std::size_t> expected;  // root: each rank's message bytes at most (0: it sends none)
  std::vector<rect> covered;          // root: the owner regions placed this frame
  byte_buffer all;                    // root: every message, one after another (MPI_Gatherv)
  std::vector<rgba32f> background_row;
  image<rgba32f> region;  // one owner region with its background, when it reaches past the buffer
  std::vector<rgba8> background_row8;  // the same two for an rgba8 working buffer
  image<rgba8> region8;
  // Per-frame lists, kept for their allocations (a steady frame allocates nothing).
  std::vector<rect> mine;       // this rank's owner regions (reserve_gather, keep_owned)
  std::vector<rect> sent;       // the same clipped to the drawn bounds
  std::vector<rect> named;      // the regions a received message names
  std::vector<piece_view> pieces;
  std::vector<unsigned long long> sizes;  // root, collective gather: each rank's message bytes
  std::vector<std::size_t> at;            // root, collective gather: where each message starts in `all`
  std::vector<int> counts, displs, from;
  std::vector<std::int64_t> owner_pixels, owner_regions;  // root: per rank, while sizing
  std::vector<std::ptrdiff_t> row_start, row_next;        // fill_uncovered's row buckets
  std::vector<std::pair<int, int>> row_spans;
  std::vector<rgba32f> scratch32;
  std::vector<rgba16f> scratch16;
  std::vector<rgba8> scratch8;
  chunked_receives receives;
  chunked_sends sends;
  double waited = 0;  // seconds the last gather spent blocked in MPI (waits, the collective gather)
  // Root: the final image it handed out last frame (its pixels' address),
  // which held the background (these bytes, of this format, on this screen)
  // everywhere outside `canvas_drawn`, that frame's drawn bounds. When the
  // same image comes back as the next frame's canvas, the pixels no owner
  // covers need the background written only inside canvas_drawn.
  std::uint64_t canvas = 0;  // image::storage() of that image (0: none)
  rect canvas_screen{}, canvas_drawn{};
  format canvas_format = format::rgba32f;
  std::array<std::byte, 16> canvas_background{};

  template <pixel_format Final>
  [[nodiscard]] std::vector<Final>& scratch() noexcept {
    if constexpr (std::is_same_v<Final, rgba8>) return scratch8;
    else if constexpr (std::is_same_v<Final, rgba16f>) return scratch16;
    else return scratch32;
  }
};

namespace detail {
// ws's background row and region image for a working buffer of format Accum.
template <pixel_format Accum>
[[nodiscard]] auto& background_row_of(gather_workspace& ws) noexcept {
  if constexpr (std::is_same_v<Accum, rgba8>) return ws.background_row8;
  else return ws.background_row;
}
template <pixel_format Accum>
[[nodiscard]] auto& region_of(gather_workspace& ws) noexcept {
  if constexpr (std::is_same_v<Accum, rgba8>) return ws.region8;
  else return ws.region;
}
}  // namespace detail

// A gather message is a message of pieces (dsh/wire.hpp) followed by the
// regions they fill, then their count (uint32 fields, rects as int32 bits):
//   [pieces...] [x0 y0 x1 y1] per region [region count]
[[nodiscard]] constexpr std::size_t region_trailer_bytes(std::size_t regions) noexcept { return 16 * regions + 4; }

// The most bytes rank me's gather message of these owner regions can take (0: none).
template <pixel_format Final>
[[nodiscard]] std::size_t gather_message_bytes(std::span<const rect> mine) noexcept {
  return mine.empty() ? 0 : max_message_bytes<Final>(mine) + region_trailer_bytes(mine.size());
}

namespace detail {
inline void append_region_trailer(byte_buffer& out, std::span<const rect> regions) {
  for (const rect& r : regions)
    for (const int v : {r.x0, r.y0, r.x1, r.y1}) dsh::detail::put_u32(out, std::uint32_t(v));
  dsh::detail::put_u32(out, dsh::detail::checked_u32(regions.size(), "the region count"));
}

// The regions a gather message from rank q names, each inside `screen`; msg
// is cut to its pieces. Throws dsh::error naming q if it is malformed.
inline void read_region_trailer(std::vector<rect>& regions, std::span<const std::byte>& msg, const rect& screen, int q) {
  auto bad = [&](const std::string& why) { throw error(q, "gather message", std::to_string(msg.size()) + " bytes", why); };
  if (msg.size() < 4) bad("truncated message");
  const std::size_t count = dsh::detail::get_u32(msg.data() + msg.size() - 4);
  if (count > (msg.size() - 4) / 16) bad("region count " + std::to_string(count) + " does not fit the message");
  const std::byte* at = msg.data() + msg.size() - 4 - 16 * count;
  regions.resize(count);
  for (rect& r : regions) {
    const auto v = [&](int i) { return int(std::int32_t(dsh::detail::get_u32(at + 4 * i))); };
    r = rect{v(0), v(1), v(2), v(3)};
    at += 16;
    if (r.empty() || !screen.contains(r)) bad("region " + to_string(r) + " is empty or outside the screen " + to_string(screen));
  }
  msg = msg.first(msg.size() - region_trailer_bytes(count));
}

// The collective gather moves messages in units of 16 bytes (so that MPI's
// int counts and displacements reach 32 GiB), each padded to whole units.
inline constexpr std::size_t gather_unit = 16;
[[nodiscard]] constexpr std::size_t gather_units(std::size_t bytes) noexcept { return (bytes + gather_unit - 1) / gather_unit; }

// Whether the gather goes by MPI_Gatherv (one collective, whatever the
// number of owners: each message the root posted by itself costs it a call,
// which at 1024 ranks dominated the gather) or by point-to-point messages
// in chunks, which the root places as they arrive (faster with few ranks:
// options::collective_gather_from, options.hpp). The same on every rank:
// Gatherv from collective_from ranks on, and only when no message can exceed
// the chunk limit, however the owner regions fall (at most the whole screen
// in Final, 24 bytes of headers per pixel-sized region, and the unit).
template <pixel_format Final>
[[nodiscard]] constexpr bool gather_collectively(const rect& screen, std::size_t chunk_limit, int ranks,
                                                 int collective_from = collective_gather_ranks) noexcept {
  const std::int64_t bound = screen.area() * std::int64_t(sizeof(Final) + 24) + 4 + std::int64_t(gather_unit);
  return ranks >= collective_from && bound <= std::int64_t(std::min<std::size_t>(chunk_limit, std::size_t(INT_MAX)));
}

// MPI_Gatherv of every rank's message (bytes of it; 0: none, or it failed)
// to root, after one MPI_Gather of the sizes (no more than
// gather_collectively allows, so counts and displacements fit an int). On the root, sizes[q] and
// at[q] give rank q's message in ws.all.
inline void gather_messages(MPI_Comm comm, int me, int n, int root, byte_buffer& message, std::size_t bytes,
                            byte_buffer& all, std::vector<unsigned long long>& sizes, std::vector<std::size_t>& at,
                            std::vector<int>& counts, std::vector<int>& displs) {
  const unsigned long long mine = bytes;
  sizes.assign(me == root ? std::size_t(n) : 0, 0);
  check(MPI_Gather(&mine, 1, MPI_UNSIGNED_LONG_LONG, sizes.data(), 1, MPI_UNSIGNED_LONG_LONG, root, comm), "MPI_Gather");
  counts.clear();
  displs.clear();
  if (me == root) {
    counts.resize(std::size_t(n));
    displs.resize(std::size_t(n));
    at.assign(std::size_t(n), 0);
    std::size_t units = 0;
    for (int q = 0; q < n; ++q) {
      const std::size_t u = q == root ? 0 : gather_units(std::size_t(sizes[std::size_t(q)]));
      counts[std::size_t(q)] = int(u);
      displs[std::size_t(q)] = int(units);
      at[std::size_t(q)] = units * gather_unit;
      units += u;
    }
    all.resize(units * gather_unit);  // within what reserve_gather reserved
  }
  const std::size_t padded = gather_units(bytes) * gather_unit;
  if (me != root)
    while (message.size() < padded) dsh::detail::put_u32(message, 0);
  MPI_Datatype unit = MPI_DATATYPE_NULL;
  check(MPI_Type_contiguous(int(gather_unit), MPI_BYTE, &unit), "MPI_Type_contiguous");
  check(MPI_Type_commit(&unit), "MPI_Type_commit");
  const int rc = MPI_Gatherv(message.data(), me == root ? 0 : int(gather_units(bytes)), unit, all.data(), counts.data(),
                             displs.data(), unit, root, comm);
  MPI_Type_free(&unit);
  check(rc, "MPI_Gatherv");
}
}  // namespace detail

// Collective: every rank's gather message size at the root (`mine` there
// is ignored), for a root whose plan does not hold every owner region: into
// `sizes` on the root (n entries; emptied elsewhere), reusing its allocation.
inline void gather_message_sizes(MPI_Comm comm, std::size_t mine, int root, std::vector<std::size_t>& sizes) {
  static_assert(sizeof(std::size_t) == sizeof(unsigned long long), "sizes travel as unsigned long long");
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  const unsigned long long v = me == root ? 0ull : static_cast<unsigned long long>(mine);
  sizes.assign(me == root ? std::size_t(n) : 0, 0);
  detail::check(MPI_Gather(&v, 1, MPI_UNSIGNED_LONG_LONG, sizes.data(), 1, MPI_UNSIGNED_LONG_LONG, root, comm),
                "MPI_Gather");
}
[[nodiscard]] inline std::vector<std::size_t> gather_message_sizes(MPI_Comm comm, std::size_t mine, int root) {
  std::vector<std::size_t> sizes;
  gather_message_sizes(comm, mine, root, sizes);
  return sizes;
}

// v's pixels in regions = Blend(pixel in front, background behind), in place,
// in v's format (an rgba8 buffer composites the background rounded to rgba8).
// A transparent background over_blend leaves alone (nothing to do).
template <blend_policy Blend, pixel_format Accum>
void composite_background(image_view<Accum> v, std::span<const rect> regions, const rgba32f& background,
                          std::vector<Accum>& row) {
  if (Blend::is_identity(background)) return;
  for (const rect& region : regions) {
    const rect r = intersect(region, v.bounds());
    if (r.empty()) continue;
    row.assign(std::size_t(r.width()), convert<Accum, rgba32f>(background));
    for (int y = r.y0; y < r.y1; ++y) Blend::template into_front<Accum, Accum>(v.row(y, r.x0, r.x1), row);
  }
}

namespace detail {
// Sets every pixel of img that none of the (disjoint, inside) owner regions covers to `value`.
// Each row's covered spans are bucketed by row in one flat array (a counting
// sort over the rows: O(rows + the regions' heights), no allocation per row).
template <compositing_pixel P>
void fill_uncovered(image_view<P> img, std::span<const rect> owners, const P& value, std::vector<std::ptrdiff_t>& start,
                    std::vector<std::ptrdiff_t>& next, std::vector<std::pair<int, int>>& spans) {
  const rect b = img.bounds();
  std::int64_t covered = 0;
  for (const rect& o : owners) covered += intersect(o, b).area();
  if (covered == b.area()) return;
  const std::size_t rows = std::size_t(b.height());
  // start[i]: where row b.y0 + i's spans begin; from a difference array of
  // the number of regions covering each row.
  start.assign(rows + 1, 0);
  for (const rect& o : owners) {
    const rect c = intersect(o, b);
    if (c.empty()) continue;
    ++start[std::size_t(c.y0 - b.y0) + 1];
    if (c.y1 < b.y1) --start[std::size_t(c.y1 - b.y0) + 1];
  }
  for (std::size_t i = 1; i <= rows; ++i) start[i] += start[i - 1];  // start[i + 1]: row i's count
  for (std::size_t i = 1; i <= rows; ++i) start[i] += start[i - 1];  // now where each row begins
  spans.resize(std::size_t(start[rows]));
  next.assign(start.begin(), start.end() - 1);
  for (const rect& o : owners) {
    const rect c = intersect(o, b);
    for (int y = c.y0; y < c.y1; ++y) spans[std::size_t(next[std::size_t(y - b.y0)]++)] = {c.x0, c.x1};
  }
  for (int y = b.y0; y < b.y1; ++y) {
    const std::size_t i = std::size_t(y - b.y0);
    const auto first = spans.begin() + start[i];
    const auto last = spans.begin() + start[i + 1];
    std::sort(first, last);
    const auto row = img.row(y);
    int x = b.x0;
    for (auto it = first; it != last; ++it) {
      std::fill(row.begin() + (x - b.x0), row.begin() + (it->first - b.x0), value);
      x = it->second;
    }
    std::fill(row.begin() + (x - b.x0), row.end(), value);
  }
}
template <compositing_pixel P>
void fill_uncovered(image_view<P> img, std::span<const rect> owners, const P& value) {
  std::vector<std::ptrdiff_t> start, next;
  std::vector<std::pair<int, int>> spans;
  fill_uncovered(img, owners, value, start, next, spans);
}
}  // namespace detail

namespace detail {
// The bounding rect of every rank's layout rect. No rank drew outside it, so
// every final pixel there is the background: the working buffers hold the
// blend identity there, and nothing needs converting or compositing.
[[nodiscard]] inline rect drawn_bounds(const layout& l) noexcept {
  rect b{};
  for (const rect& r : l.rects) b = unite(b, r);
  return b;
}

// The parts of `regions` inside `drawn` that are not empty, in order, into
// `out` (cleared first; its allocation is reused).
inline void clip_regions_into(std::vector<rect>& out, std::span<const rect> regions, const rect& drawn) {
  out.clear();
  for (const rect& r : regions)
    if (const rect c = intersect(r, drawn); !c.empty()) out.push_back(c);
}
[[nodiscard]] inline std::vector<rect> clip_regions(std::span<const rect> regions, const rect& drawn) {
  std::vector<rect> out;
  out.reserve(regions.size());
  clip_regions_into(out, regions, drawn);
  return out;
}

// Writes region r of dst, each pixel once: src converted to Final inside
// `inside` (clipped to r), `value` elsewhere. Returns the bytes converted.
template <pixel_format Final, pixel_format Accum>
std::int64_t write_region(image_view<const Accum> src, image_view<Final> dst, const rect& r, const rect& inside,
                          const Final& value) {
  const rect in = write_area<Final>(dst, r, inside, value, [&](int y, int x0, int x1) {
    convert<Final, Accum>(src.row(y, x0, x1), dst.row(y, x0, x1));
  });
  return in.area() * std::int64_t(sizeof(Final));
}

// Rank me's owner regions of s, in list order, into `mine` (cleared first).
inline void owned_regions_into(std::vector<rect>& mine, const schedule& s, int me) {
  mine.clear();
  for (const owner_region& o : s.owners)
    if (o.owner == me) mine.push_back(o.region);
}
inline std::vector<rect> owned_regions(const schedule& s, int me) {
  std::vector<rect> mine;
  owned_regions_into(mine, s, me);
  return mine;
}
}  // namespace detail

// Sizes ws (and, on the root, out) for gathering s's owner regions in Final
// to root: after it, the gather allocates nothing large (see reserve_exchange).
// On the root, `sizes` (from gather_message_sizes) gives each rank's message
// size when its plan does not hold every owner region; without it the plan
// gives them. chunk_limit and collective_from are the gather's (they decide
// how messages go). Accum: the working buffer's format.
template <pixel_format Final, blend_policy Blend = over_blend, pixel_format Accum = rgba32f>
void reserve_gather(gather_workspace& ws, const layout& l, const schedule& s, int me, int n, int root,
                    const rgba32f& background, any_image& out, const std::vector<std::size_t>* sizes = nullptr,
                    std::size_t chunk_limit = default_max_message_bytes,
                    int collective_from = collective_gather_ranks) {
  detail::owned_regions_into(ws.mine, s, me);
  int widest = 0;
  for (const owner_region& o : s.owners) widest = std::max(widest, o.region.width());
  if (!Blend::is_identity(background)) detail::background_row_of<Accum>(ws).reserve(std::size_t(widest));
  ws.sent.reserve(ws.mine.size());
  ws.scratch<Final>().reserve(std::size_t(widest));
  const bool collective = detail::gather_collectively<Final>(l.screen(), chunk_limit, n, collective_from);
  if (me != root) {
    const std::vector<rect>& mine = ws.mine;
    if (mine.empty()) return;
    ws.message.reserve(detail::message_capacity<Final>(mine) + region_trailer_bytes(mine.size()));
    ws.sends.reserve(1);
    if (Blend::is_identity(background)) return;
    rect largest{};
    for (const rect& r : mine)
      if (r.area() > largest.area()) largest = r;
    if (largest.area() > detail::region_of<Accum>(ws).bounds().area()) detail::region_of<Accum>(ws).reshape(largest);
    return;
  }
  if (ws.in.size() < std::size_t(n)) ws.in.resize(std::size_t(n));
  ws.expected.assign(std::size_t(n), 0);
  // Each rank's owner regions, counted (the plan's bound on its message: gather_message_bytes).
  ws.owner_pixels.assign(std::size_t(n), 0);
  ws.owner_regions.assign(std::size_t(n), 0);
  for (const owner_region& o : s.owners) {
    ws.owner_pixels[std::size_t(o.owner)] += o.region.area();
    ++ws.owner_regions[std::size_t(o.owner)];
  }
  std::size_t total = 0;
  for (int q = 0; q < n; ++q) {
    if (q == root) continue;
    std::size_t& bytes = ws.expected[std::size_t(q)];
    const std::int64_t count = ws.owner_regions[std::size_t(q)];
    bytes = sizes != nullptr ? (*sizes)[std::size_t(q)]
            : count == 0    ? 0
                            : std::size_t(raw_message_bytes(count, ws.owner_pixels[std::size_t(q)], sizeof(Final))) +
                               region_trailer_bytes(std::size_t(count));
    if (bytes == 0) continue;
    if (collective)
      total += detail::gather_units(bytes) * detail::gather_unit;
    else
      ws.in[std::size_t(q)].reserve(bytes);
  }
  ws.all.reserve(total);
  ws.covered.reserve(s.owners.size() + std::size_t(n));
  ws.sizes.reserve(std::size_t(n));
  ws.at.reserve(std::size_t(n));
  ws.counts.reserve(std::size_t(n));
  ws.displs.reserve(std::size_t(n));
  ws.from.reserve(std::size_t(n));
  ws.receives.reserve(std::size_t(n));
  ws.row_start.reserve(std::size_t(l.height) + 1);
  ws.row_next.reserve(std::size_t(l.height) + 1);
  if constexpr (!std::is_same_v<Final, Accum>) out.emplace<Final>().reshape(l.screen());
}

// Collective: gathers every rank's owner regions of s from its `buffer` to
// `root` as an image<Final> of the whole screen in `out` (root) or an empty
// image (elsewhere). The root's buffer must cover the screen; ws (and out)
// must be reserved (reserve_gather), which tells the root each message's
// size. The root's s needs to hold only its own owner regions: the others'
// come named in their messages. Failures are held in `failure`, for the
// caller to agree on (the compositor does so in its frame statistics). Every
// final pixel is written once: the root's own from its buffer (in place with
// a result in the buffer's format), the others' from their messages, the
// background where no owner draws. Returns the bytes this rank copied
// (dsh/traffic.hpp). The buffer is rgba32f, or rgba8 on the native 8-bit path.
template <pixel_format Final, blend_policy Blend = over_blend, pixel_format Accum = rgba32f>
std::int64_t gather(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer, int root, encoding enc,
            const rgba32f& background, any_image& out, gather_workspace& ws, held_failure& failure,
            std::size_t chunk_limit = default_max_message_bytes, int tag = gather_tag,
            int collective_from = collective_gather_ranks) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  (void)s;  // reserve_gather took this rank's owner regions from it (ws.mine)
  const std::vector<rect>& mine = ws.mine;
  const rect drawn = detail::drawn_bounds(l);
  std::int64_t copied = 0;
  const bool collective = detail::gather_collectively<Final>(l.screen(), chunk_limit, n, collective_from);
  std::vector<unsigned long long>& sizes = ws.sizes;
  std::vector<std::size_t>& at = ws.at;
  std::vector<Final>& scratch = ws.scratch<Final>();
  ws.waited = 0;
  // The collective gather of `bytes` of this rank's message (0: none, or failed), timed as waiting.
  auto collect = [&](std::size_t bytes) {
    const double t0 = MPI_Wtime();
    detail::gather_messages(comm, me, n, root, ws.message, bytes, ws.all, sizes, at, ws.counts, ws.displs);
    ws.waited += MPI_Wtime() - t0;
  };
  if (me != root) {
    out = any_image::held_by(root);
    if (mine.empty()) {
      if (collective) collect(0);
      return 0;
    }
    attempt(failure, me, "gather", [&] {
      // Only what lies inside the drawn bounds goes: the root sets the rest
      // (every pixel no message names) to the background.
      detail::clip_regions_into(ws.sent, mine, drawn);
      const std::vector<rect>& sent = ws.sent;
      if (Blend::is_identity(background)) {
        build_message<Final, Accum, Blend>(ws.message, buffer.const_view(), sent, enc, scratch);
        detail::append_region_trailer(ws.message, sent);
        return;
      }
      // The background goes in place, as on the root (the buffer is not
      // read again this frame). An owner region that reaches past this
      // rank's buffer (pixels nobody drew, which get the background too)
      // goes through a region-sized copy.
      start_message(ws.message, sent.size(), gather_message_bytes<Final>(sent));
      auto& row = detail::background_row_of<Accum>(ws);
      image<Accum>& region = detail::region_of<Accum>(ws);
      for (const rect& r : sent) {
        if (buffer.bounds().contains(r)) {
          composite_background<Blend>(buffer.view(), std::span<const rect>(&r, 1), background, row);
          append_piece<Final, Accum, Blend>(ws.message, buffer.const_view().subview(r), r, enc, scratch);
          continue;
        }
        region.reshape(r);
        std::fill(region.pixels().begin(), region.pixels().end(), Blend::template identity<Accum>());
        copied += copy_pixels(buffer.const_view(), region.view()).area() * std::int64_t(sizeof(Accum));
        composite_background<Blend>(region.view(), std::span<const rect>(&r, 1), background, row);
        append_piece<Final, Accum, Blend>(ws.message, region.const_view(), r, enc, scratch);
      }
      detail::append_region_trailer(ws.message, sent);
    });
    if (collective) {
      collect(failure.any() ? 0 : ws.message.size());
      return copied;
    }
    chunked_sends& send = ws.sends;
    send.reset(comm, tag, chunk_limit);
    if (failure.any()) {
      send.post(nullptr, 0, root);
    } else {
      send.post(ws.message.data(), ws.message.size(), root);
    }
    send.wait();
    ws.waited += send.waited_seconds();
    return copied;
  }
  if (ws.in.size() < std::size_t(n) || ws.expected.size() != std::size_t(n))
    throw error(me, "gather", "workspace", "not reserved for " + std::to_string(n) + " ranks (reserve_gather)");
  // The final image: the buffer itself (the same format), or the root's regions rounded once.
  image_view<Final> screen;
  std::uint64_t canvas_id = 0;  // the final image's image::storage()
  bool ready = false;  // the screen is there to receive into
  const rect whole = l.screen();
  ws.covered.assign(mine.begin(), mine.end());
  attempt(failure, me, "gather", [&] {
    if constexpr (std::is_same_v<Final, Accum>) {
      composite_background<Blend>(buffer.view(), mine, background, detail::background_row_of<Accum>(ws));  // the screen
      screen = buffer.view();
      canvas_id = buffer.storage();
    } else {
      // Converted once, and only inside the drawn bounds; the background elsewhere.
      detail::clip_regions_into(ws.sent, mine, drawn);
      composite_background<Blend>(buffer.view(), ws.sent, background, detail::background_row_of<Accum>(ws));
      image<Final>& img = out.emplace<Final>();
      img.reshape(whole);
      const Final bg = convert<Final, rgba32f>(background);
      for (const rect& r : mine)
        copied += detail::write_region<Final>(buffer.const_view(), img.view(), r, intersect(drawn, buffer.bounds()), bg);
      screen = img.view();
      canvas_id = img.storage();
    }
    ready = true;
  });
  // Rank q's message of `bytes` (0: it failed) into the final image.
  auto place = [&](int q, const std::byte* data, std::size_t bytes) {
    if (bytes == 0) {
      failure.peer = true;
      return;
    }
    attempt(failure, me, "gather", [&] {
      std::span<const std::byte> msg(data, bytes);
      std::vector<rect>& regions = ws.named;
      detail::read_region_trailer(regions, msg, whole, q);
      if (!ready) return;  // the root failed above: it only receives
      parse_message_into<Final>(ws.pieces, msg, regions, q);
      for (const piece_view& p : ws.pieces) {
        copy_piece<Final, Final, Blend>(screen, p);
        copied += p.region.area() * std::int64_t(sizeof(Final));
      }
      ws.covered.insert(ws.covered.end(), regions.begin(), regions.end());
    });
  };
  if (collective) {
    collect(0);
    for (int q = 0; q < n; ++q)
      if (q != root && ws.expected[std::size_t(q)] != 0)
        place(q, ws.all.data() + at[std::size_t(q)], std::size_t(sizes[std::size_t(q)]));
  } else {
    chunked_receives& in = ws.receives;
    in.reset(comm, tag, chunk_limit);
    std::vector<int>& from = ws.from;
    from.clear();
    for (int q = 0; q < n; ++q) {
      const std::size_t bytes = ws.expected[std::size_t(q)];
      if (q == root || bytes == 0) continue;
      ws.in[std::size_t(q)].resize(bytes);  // within what reserve_gather reserved
      in.post(ws.in[std::size_t(q)].data(), bytes, q);
      from.push_back(q);
    }
    // Chunks complete as MPI_Waitsome reports them: one call can complete many
    // messages. Under SimGrid one a call (MPI_Waitany, chunked.hpp): O(pending)
    // host time per call, O(n^2) for a gather, but nothing that accumulates.
    while (in.wait_some([&](std::size_t slot, std::size_t bytes) {
      place(from[slot], ws.in[std::size_t(from[slot])].data(), bytes);
    })) {
    }
    ws.waited += in.waited_seconds();
  }
  if (!failure.any()) {
    // Every pixel no owner covers gets the background, but where this canvas
    // already holds it: outside last frame's drawn bounds, when it is last
    // frame's final image (nothing but the owners' regions, which are
    // covered, has been written to it since, apart from pixels the exchange
    // left at the identity outside the drawn bounds: so in the buffer's own
    // format only with a background that is the identity).
    const Final bg = convert<Final, rgba32f>(background);
    std::array<std::byte, 16> bg_bytes{};
    std::memcpy(bg_bytes.data(), &bg, sizeof(Final));
    constexpr bool own_canvas = std::is_same_v<Final, Accum>;
    const bool kept = ws.canvas != 0 && ws.canvas == canvas_id && ws.canvas_screen == whole &&
                      ws.canvas_format == format_of<Final>() && ws.canvas_background == bg_bytes &&
                      (!own_canvas || (Blend::is_identity(background) && Blend::is_identity(bg)));
    const rect to_fill = kept ? intersect(whole, ws.canvas_drawn) : whole;
    if (!to_fill.empty())
      detail::fill_uncovered<Final>(screen.subview(to_fill), ws.covered, bg, ws.row_start, ws.row_next, ws.row_spans);
    ws.canvas = canvas_id;
    ws.canvas_screen = whole;
    ws.canvas_drawn = drawn;
    ws.canvas_format = format_of<Final>();
    ws.canvas_background = bg_bytes;
  } else {
    ws.canvas = 0;
  }
  if constexpr (std::is_same_v<Final, Accum>) {
    image<Final>& img = out.emplace<Final>();
    std::swap(buffer, img);
  }
  return copied;
}

// Collective: the gather above with its errors made collective (two one-int
// MPI_Allreduce: after sizing the buffers and at the end), so a failure on
// any rank is the same dsh::error on every rank.
template <pixel_format Final, blend_policy Blend = over_blend, pixel_format Accum = rgba32f>
std::int64_t gather(MPI_Comm comm, const layout& l, const schedule& s, image<Accum>& buffer, int root, encoding enc,
            const rgba32f& background, any_image& out, gather_workspace& ws, int tag = gather_tag,
            std::size_t chunk_limit = default_max_message_bytes, int collective_from = collective_gather_ranks) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  held_failure failure;
  attempt(failure, me, "gather buffers", [&] {
    detail::check_chunk_limit(chunk_limit);
    reserve_gather<Final, Blend, Accum>(ws, l, s, me, n, root, background, out, nullptr, chunk_limit, collective_from);
  });
  agree(comm, failure.own);
  const std::int64_t copied = gather<Final, Blend, Accum>(comm, l, s, buffer, root, enc, background, out, ws, failure,
                                                          chunk_limit, tag, collective_from);
  agree(comm, failure.own);
  return copied;
}

// This rank's owner regions of `buffer`, background composited, as images of
// format Final (reusing `pieces`' images where it can), then one piece of the
// background for each of `unowned` (the pixels no owner region covers that
// this rank takes, dsh/unowned.hpp). Returns the bytes copied
// (dsh/traffic.hpp).
template <pixel_format Final, blend_policy Blend = over_blend, pixel_format Accum = rgba32f>
std::int64_t keep_owned(const layout& l, const schedule& s, int me, image<Accum>& buffer, const rgba32f& background,
                std::vector<any_image>& pieces, gather_workspace& ws, std::span<const rect> unowned = {}) {
  detail::owned_regions_into(ws.mine, s, me);
  const std::vector<rect>& mine = ws.mine;
  // Outside the drawn bounds (and outside this rank's buffer: pixels nobody
  // drew) a piece is the background, written directly.
  const rect inside = intersect(detail::drawn_bounds(l), buffer.bounds());
  detail::clip_regions_into(ws.sent, mine, inside);
  composite_background<Blend>(buffer.view(), ws.sent, background, detail::background_row_of<Accum>(ws));
  pieces.resize(mine.size() + unowned.size());
  const Final outside = convert<Final, rgba32f>(background);
  std::int64_t copied = 0;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    image<Final>& piece = pieces[i].emplace<Final>();
    piece.reshape(mine[i]);
    copied += detail::write_region<Final, Accum>(buffer.const_view(), piece.view(), mine[i], inside, outside);
  }
  for (std::size_t i = 0; i < unowned.size(); ++i) {
    image<Final>& piece = pieces[mine.size() + i].emplace<Final>();
    piece.reshape(unowned[i]);
    std::fill(piece.pixels().begin(), piece.pixels().end(), outside);
  }
  return copied;
}

}  // namespace dsh::mpi
