// dsh/wire.hpp — what goes on the wire: messages of pieces, in a wire pixel
// format, each piece raw or as active-pixel runs (dsh/encoding.hpp).
//
// One message carries all of a (src, dst, stage)'s task regions, in task-list
// order. Layout, all fields uint32 (so pixel data stays 4-byte aligned):
//   [piece count] then per piece: [encoding] [payload bytes] [payload]
//   raw payload:         the region's pixels, row-major, in the wire format
//   active-runs payload: repeated [skip] [count] [count pixels]: skip pixels
//                        that are the blend policy's identity (all-zero bits
//                        for over), then count stored pixels
// Runs are used for a piece only when they are smaller than raw. Skipping an
// identity pixel is exactly what compositing it would do (dsh/blend.hpp), so
// both encodings give the same image.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/byte_buffer.hpp"
#include "dsh/detail/denormals.hpp"
#include "dsh/detail/identity_scan.hpp"
#include "dsh/detail/pieces.hpp"
#include "dsh/encoding.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"

namespace dsh {

// The wire formats by name, for options: .wire = dsh::wire::rgba16f.
namespace wire {
inline constexpr format rgba32f = format::rgba32f;
inline constexpr format rgba16f = format::rgba16f;
inline constexpr format rgba8 = format::rgba8;
}  // namespace wire

// A parsed piece of a received message.
struct piece_view {
  rect region{};
  encoding kind = encoding::raw;
  const std::byte* payload = nullptr;
  std::size_t bytes = 0;
};

namespace detail {

inline void put_u32(byte_buffer& out, std::uint32_t v) { out.append(&v, 4); }

inline std::uint32_t get_u32(const std::byte* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

template <class T>
inline std::uint32_t checked_u32(T v, const char* what) {
  if (v > T(0xffffffffu)) throw error(std::string(what) + " does not fit in a 32-bit message field");
  return std::uint32_t(v);
}

}  // namespace detail

// The bytes of a message of `pieces` raw pieces holding `pixels` pixels in
// total: the one size formula (active runs can only be smaller).
[[nodiscard]] constexpr std::int64_t raw_message_bytes(std::int64_t pieces, std::int64_t pixels,
                                                       std::int64_t bytes_per_pixel) noexcept {
  return 4 + 8 * pieces + pixels * bytes_per_pixel;
}

// Upper bound on the bytes of a message with these regions.
template <compositing_pixel Wire>
[[nodiscard]] std::size_t max_message_bytes(std::span<const rect> regions) noexcept {
  std::int64_t pixels = 0;
  for (const rect& r : regions) pixels += r.area();
  return std::size_t(raw_message_bytes(std::int64_t(regions.size()), pixels, std::int64_t(sizeof(Wire))));
}

// Appends one piece: region of buf converted to Wire (pixels of the region
// outside buf are the policy's identity), as active runs if allowed and
// smaller than raw. One pass over the region (a second only when runs lose); rows are
// converted through a one-row scratch, and scanned for runs by
// dsh/detail/identity_scan.hpp (SSE2 where the policy is over). Returns the payload bytes written.
// With flush_source (buf is a caller's float image, not an engine buffer),
// float subnormals are flushed to zero on the way, as the engines do when
// they load a partial into their buffer (dsh/detail/denormals.hpp).
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
std::size_t append_piece(byte_buffer& out, image_view<const Accum> buf, const rect& region, encoding allowed,
                         std::vector<Wire>& scratch, bool flush_source = false) {
  const std::size_t n = std::size_t(region.area());
  const std::size_t raw_bytes = n * sizeof(Wire);
  const std::size_t w = std::size_t(region.width());
  const rect inside = intersect(buf.bounds(), region);
  scratch.resize(w);
  // The region's row y in Wire: straight from buf when the formats agree and
  // the row lies inside it, else through the scratch row.
  constexpr bool float_wire = std::is_same_v<Wire, rgba32f>;  // narrower wires encode subnormals as 0
  auto row_of = [&](int y) -> const Wire* {
    if constexpr (std::is_same_v<Wire, Accum>) {
      if (inside.x0 == region.x0 && inside.x1 == region.x1 && y >= inside.y0 && y < inside.y1) {
        const std::span<const Accum> row = buf.row(y, region.x0, region.x1);
        if (!(float_wire && flush_source)) return row.data();
        if constexpr (float_wire) {
          detail::copy_flushing_subnormals(row, std::span<Wire>(scratch.data(), w));
          return scratch.data();
        }
      }
    }
    detail::pack_region<Wire, Accum, Blend>(buf, rect{region.x0, y, region.x1, y + 1}, std::span<Wire>(scratch.data(), w));
    if constexpr (float_wire)
      if (flush_source) detail::flush_subnormals(std::span<Wire>(scratch.data(), w));
    return scratch.data();
  };
  const std::size_t header = out.size();
  detail::put_u32(out, std::uint32_t(encoding::active_runs));
  detail::put_u32(out, 0);  // payload size, patched below
  const std::size_t payload = out.size();
  bool runs = allowed == encoding::active_runs;
  if (runs) {
    std::size_t skip = 0;        // zero pixels since the last run
    std::size_t run_header = 0;  // where the open run's [skip][count] lives
    std::size_t count = 0;       // pixels in the open run
    bool open = false;
    for (int y = region.y0; y < region.y1 && runs; ++y) {
      const Wire* row = row_of(y);
      for (std::size_t x = 0; x < w;) {
        std::size_t end = detail::identity_end<Blend>(row, x, w);
        if (end > x) {  // zeros: close the open run, count them
          if (open) {
            std::uint32_t c = std::uint32_t(count);
            std::memcpy(out.data() + run_header + 4, &c, 4);
            open = false;
            skip = 0;
          }
          skip += end - x;
          x = end;
          continue;
        }
        end = detail::active_end<Blend>(row, x, w);
        if (!open) {
          run_header = out.size();
          detail::put_u32(out, std::uint32_t(skip));
          detail::put_u32(out, 0);
          count = 0;
          open = true;
        }
        const std::size_t span = end - x;
        out.append(row + x, span * sizeof(Wire));
        count += span;
        x = end;
      }
      if (out.size() - payload >= raw_bytes) runs = false;  // runs already lose: write raw
    }
    if (runs) {
      if (open) {
        std::uint32_t c = std::uint32_t(count);
        std::memcpy(out.data() + run_header + 4, &c, 4);
      } else {
        detail::put_u32(out, std::uint32_t(skip));  // trailing zeros
        detail::put_u32(out, 0);
      }
      runs = out.size() - payload < raw_bytes;
    }
  }
  if (!runs) {
    out.resize(payload);
    out.reserve(payload + raw_bytes);
    for (int y = region.y0; y < region.y1; ++y) {
      out.append(row_of(y), w * sizeof(Wire));
    }
  }
  const std::uint32_t kind = std::uint32_t(runs ? encoding::active_runs : encoding::raw);
  const std::uint32_t bytes = detail::checked_u32(out.size() - payload, "a message piece");
  std::memcpy(out.data() + header, &kind, 4);
  std::memcpy(out.data() + header + 4, &bytes, 4);
  return bytes;
}

// Starts a message of `pieces` pieces in out (then append_piece each, in
// the schedule's order); build_message does both.
inline void start_message(byte_buffer& out, std::size_t pieces, std::size_t reserve = 0) {
  out.clear();
  out.reserve(reserve);
  detail::put_u32(out, detail::checked_u32(pieces, "the piece count"));
}

// Builds a whole message for these regions of buf.
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
void build_message(byte_buffer& out, image_view<const Accum> buf, std::span<const rect> regions, encoding allowed,
                   std::vector<Wire>& scratch) {
  start_message(out, regions.size(), max_message_bytes<Wire>(regions));
  for (const rect& r : regions) append_piece<Wire, Accum, Blend>(out, buf, r, allowed, scratch);
}

// The same message, but region i is read from `partial` (a rank's own float
// image, subnormals flushed on the way) where from_partial[i], else from buf.
template <compositing_pixel Wire, compositing_pixel Accum, blend_policy Blend = over_blend>
void build_message(byte_buffer& out, image_view<const Accum> buf, image_view<const Accum> partial,
                   std::span<const rect> regions, std::span<const char> from_partial, encoding allowed,
                   std::vector<Wire>& scratch) {
  start_message(out, regions.size(), max_message_bytes<Wire>(regions));
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const bool direct = i < from_partial.size() && from_partial[i];
    append_piece<Wire, Accum, Blend>(out, direct ? partial : buf, regions[i], allowed, scratch, direct);
  }
}

// Splits a received message into its pieces; the receiver knows the regions
// from the schedule. Throws dsh::error if the message does not match them.
// Into `pieces` (cleared first; its allocation is reused).
template <compositing_pixel Wire>
void parse_message_into(std::vector<piece_view>& pieces, std::span<const std::byte> msg, std::span<const rect> regions,
                        int src = -1) {
  auto bad = [&](const std::string& why) { throw error(src, "message", std::to_string(msg.size()) + " bytes", why); };
  pieces.clear();
  if (msg.size() < 4) bad("truncated message");
  if (detail::get_u32(msg.data()) != regions.size()) bad("piece count differs from the schedule");
  pieces.reserve(regions.size());
  std::size_t at = 4;
  for (const rect& r : regions) {
    if (at + 8 > msg.size()) bad("truncated piece header");
    const std::uint32_t kind = detail::get_u32(msg.data() + at);
    const std::uint32_t bytes = detail::get_u32(msg.data() + at + 4);
    at += 8;
    if (at + bytes > msg.size()) bad("truncated piece");
    if (kind == std::uint32_t(encoding::raw)) {
      if (bytes != std::size_t(r.area()) * sizeof(Wire)) bad("raw piece size differs from its region");
    } else if (kind != std::uint32_t(encoding::active_runs)) {
      bad("unknown piece encoding " + std::to_string(kind));
    }
    pieces.push_back(piece_view{r, encoding(kind), msg.data() + at, bytes});
    at += bytes;
  }
  if (at != msg.size()) bad("trailing bytes after the last piece");
}
template <compositing_pixel Wire>
[[nodiscard]] std::vector<piece_view> parse_message(std::span<const std::byte> msg, std::span<const rect> regions,
                                                    int src = -1) {
  std::vector<piece_view> pieces;
  parse_message_into<Wire>(pieces, msg, regions, src);
  return pieces;
}

}  // namespace dsh
