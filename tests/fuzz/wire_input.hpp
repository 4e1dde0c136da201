// wire_input.hpp — how fuzz_wire's input is framed, shared by the target and
// the seed writer (make_wire_seeds.cpp):
//   byte 0: bits 0-1 wire format (0 rgba32f, 1 rgba16f, 2 rgba8, 3 rgba32f),
//           bit 2 the piece is composited in front (else behind),
//           bit 3 a gather message (its trailer names its regions, on the
//           screen; bytes 1.. are the message);
//   byte 1: the number of regions the schedule expects (mod 5), then 4 bytes
//           per region (x0, y0, width - 1, height - 1, mod 64, 64, 32, 32),
//           clipped to the screen; the rest is the message.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "dsh/rect.hpp"

namespace dsh_fuzz {

inline constexpr int screen_size = 64;

struct wire_input {
  int format = 0;
  bool in_front = false;
  bool gather = false;
  std::vector<dsh::rect> regions;
  std::span<const std::byte> message;
};

inline wire_input frame(const std::uint8_t* data, std::size_t size) {
  wire_input in;
  if (size == 0) return in;
  in.format = data[0] & 3;
  in.in_front = (data[0] & 4) != 0;
  in.gather = (data[0] & 8) != 0;
  std::size_t at = 1;
  if (!in.gather && at < size) {
    const std::size_t count = data[at++] % 5u;
    for (std::size_t i = 0; i < count && at + 4 <= size; ++i, at += 4) {
      const int x0 = data[at] % screen_size, y0 = data[at + 1] % screen_size;
      in.regions.push_back(dsh::rect{x0, y0, std::min(screen_size, x0 + 1 + data[at + 2] % 32),
                                     std::min(screen_size, y0 + 1 + data[at + 3] % 32)});
    }
  }
  at = std::min(at, size);
  in.message = std::span<const std::byte>(reinterpret_cast<const std::byte*>(data) + at, size - at);
  return in;
}

// The header bytes that frame() reads back as these fields.
inline std::vector<std::uint8_t> header(int format, bool in_front, bool gather, std::span<const dsh::rect> regions) {
  std::vector<std::uint8_t> h{std::uint8_t(format | (in_front ? 4 : 0) | (gather ? 8 : 0))};
  if (gather) return h;
  h.push_back(std::uint8_t(regions.size()));
  for (const dsh::rect& r : regions)
    for (const int v : {r.x0, r.y0, r.width() - 1, r.height() - 1}) h.push_back(std::uint8_t(v));
  return h;
}

}  // namespace dsh_fuzz
