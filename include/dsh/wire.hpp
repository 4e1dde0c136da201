// dsh/wire.hpp — what goes on the wire: messages of pieces, in a wire pixel
// format, optionally with active-pixel (run-length) encoding.
//
// One message carries all of a (src, dst, stage)'s task regions, in task-list
// order. Layout, all fields uint32 (so pixel data stays 4-byte aligned):
//   [piece count] then per piece: [encoding] [payload bytes] [payload]
//   raw payload:         the region's pixels, row-major, in the wire format
//   active-runs payload: repeated [skip] [count] [count pixels]: skip pixels
//                        that are all-zero bits, then count stored pixels
// Runs are used for a piece only when they are smaller than raw (IceT's
// active-pixel encoding does the same for whole images). Skipping an
// all-zero pixel is exactly what compositing it would do (over with a
// transparent operand returns the other operand; only a -0.0 channel would
// become +0.0), so both encodings give the same image.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "dsh/detail/pieces.hpp"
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

enum class encoding : std::uint32_t { raw = 0, active_runs = 1 };

// A parsed piece of a received message.
struct piece_view {
  rect region{};
  encoding kind = encoding::raw;
  const std::byte* payload = nullptr;
  std::size_t bytes = 0;
};

namespace detail {

inline void put_u32(std::vector<std::byte>& out, std::uint32_t v) {
  const std::size_t at = out.size();
  out.resize(at + 4);
  std::memcpy(out.data() + at, &v, 4);
}

inline std::uint32_t get_u32(const std::byte* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

template <pixel_format W>
inline bool all_zero_bits(const W& p) noexcept {
  static constexpr W zero{};
  return std::memcmp(&p, &zero, sizeof(W)) == 0;
}

template <class T>
inline std::uint32_t checked_u32(T v, const char* what) {
  if (v > T(0xffffffffu)) throw error(std::string(what) + " does not fit in a 32-bit message field");
  return std::uint32_t(v);
}

}  // namespace detail

// Upper bound on the bytes of a message with these regions (raw is the
// largest encoding, plus the per-piece headers).
template <pixel_format Wire>
[[nodiscard]] std::size_t max_message_bytes(std::span<const rect> regions) noexcept {
  std::size_t bytes = 4;
  for (const rect& r : regions) bytes += 8 + std::size_t(r.area()) * sizeof(Wire);
  return bytes;
}

// Appends one piece: region of buf converted to Wire (pixels of the region
// outside buf are transparent), active runs if allowed and smaller.
// Returns the payload bytes written.
template <pixel_format Wire, pixel_format Accum>
std::size_t append_piece(std::vector<std::byte>& out, image_view<const Accum> buf, const rect& region,
                         bool allow_runs, std::vector<Wire>& scratch) {
  const std::size_t n = std::size_t(region.area());
  scratch.resize(n);
  detail::pack_region<Wire, Accum>(buf, region, scratch);
  const std::size_t raw_bytes = n * sizeof(Wire);
  if (allow_runs) {
    // Size of the run encoding: 8 bytes per run plus the active pixels.
    std::size_t runs = 0, active = 0;
    for (std::size_t i = 0; i < n;) {
      while (i < n && detail::all_zero_bits(scratch[i])) ++i;
      const std::size_t start = i;
      while (i < n && !detail::all_zero_bits(scratch[i])) ++i;
      ++runs;
      active += i - start;
    }
    const std::size_t run_bytes = runs * 8 + active * sizeof(Wire);
    if (run_bytes < raw_bytes) {
      detail::put_u32(out, std::uint32_t(encoding::active_runs));
      detail::put_u32(out, detail::checked_u32(run_bytes, "a message piece"));
      for (std::size_t i = 0; i < n;) {
        const std::size_t skip_from = i;
        while (i < n && detail::all_zero_bits(scratch[i])) ++i;
        const std::size_t start = i;
        while (i < n && !detail::all_zero_bits(scratch[i])) ++i;
        detail::put_u32(out, std::uint32_t(start - skip_from));
        detail::put_u32(out, std::uint32_t(i - start));
        const std::size_t at = out.size();
        out.resize(at + (i - start) * sizeof(Wire));
        std::memcpy(out.data() + at, scratch.data() + start, (i - start) * sizeof(Wire));
      }
      return run_bytes;
    }
  }
  detail::put_u32(out, std::uint32_t(encoding::raw));
  detail::put_u32(out, detail::checked_u32(raw_bytes, "a message piece"));
  const std::size_t at = out.size();
  out.resize(at + raw_bytes);
  std::memcpy(out.data() + at, scratch.data(), raw_bytes);
  return raw_bytes;
}

// Builds a whole message for these regions of buf.
template <pixel_format Wire, pixel_format Accum>
void build_message(std::vector<std::byte>& out, image_view<const Accum> buf, std::span<const rect> regions,
                   bool allow_runs, std::vector<Wire>& scratch) {
  out.clear();
  out.reserve(max_message_bytes<Wire>(regions));
  detail::put_u32(out, detail::checked_u32(regions.size(), "the piece count"));
  for (const rect& r : regions) append_piece<Wire, Accum>(out, buf, r, allow_runs, scratch);
}

// Splits a received message into its pieces; the receiver knows the regions
// from the schedule. Throws dsh::error if the message does not match them.
template <pixel_format Wire>
[[nodiscard]] std::vector<piece_view> parse_message(std::span<const std::byte> msg, std::span<const rect> regions,
                                                    int src = -1) {
  auto bad = [&](const std::string& why) { throw error(src, "message", std::to_string(msg.size()) + " bytes", why); };
  if (msg.size() < 4) bad("truncated message");
  if (detail::get_u32(msg.data()) != regions.size()) bad("piece count differs from the schedule");
  std::vector<piece_view> pieces;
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
  return pieces;
}

// Composites a piece into buf (which covers its region), in front of buf's
// pixels if in_front, else behind; runs skip their all-zero pixels.
template <pixel_format Accum, pixel_format Wire>
void composite_piece(image_view<Accum> buf, const piece_view& p, bool in_front) {
  const rect& r = p.region;
  const Wire* data = reinterpret_cast<const Wire*>(p.payload);  // 4-byte aligned, see the layout above
  if (p.kind == encoding::raw) {
    detail::composite_piece<Accum, Wire>(buf, r, std::span<const Wire>(data, std::size_t(r.area())), in_front);
    return;
  }
  const std::size_t n = std::size_t(r.area()), w = std::size_t(r.width());
  const std::byte* q = p.payload;
  const std::byte* end = p.payload + p.bytes;
  std::size_t pos = 0;
  while (q < end) {
    if (q + 8 > end) throw error("corrupt active-pixel run header");
    const std::size_t skip = detail::get_u32(q), count = detail::get_u32(q + 4);
    q += 8;
    pos += skip;
    if (pos + count > n || q + count * sizeof(Wire) > end) throw error("active-pixel run outside its region");
    const Wire* px = reinterpret_cast<const Wire*>(q);
    std::size_t left = count;
    while (left > 0) {
      const std::size_t row = pos / w, col = pos % w;
      const std::size_t take = std::min(left, w - col);
      const int y = r.y0 + int(row), x = r.x0 + int(col);
      const std::span<const Wire> src(px, take);
      const std::span<Accum> dst = buf.row(y, x, x + int(take));
      if (in_front)
        over_into_back<Wire, Accum>(src, dst);
      else
        over_into_front<Accum, Wire>(dst, src);
      px += take;
      pos += take;
      left -= take;
    }
    q += count * sizeof(Wire);
  }
}

}  // namespace dsh
