// dsh/traffic.hpp — what one rank sends and receives in one run of a
// schedule, counted the same way by every engine and by the statistics.
#pragma once

#include <cstdint>

namespace dsh {

struct traffic {
  std::int64_t bytes_sent = 0, bytes_received = 0;
  std::int64_t pixels_sent = 0, pixels_received = 0;  // region pixels, before encoding
  std::int64_t messages_sent = 0, messages_received = 0;

  // One message of `pixels` region pixels in `bytes` bytes, counted at both ends.
  static void count(traffic& src, traffic& dst, std::int64_t pixels, std::int64_t bytes) noexcept {
    src.note_sent(pixels, bytes);
    dst.note_received(pixels, bytes);
  }
  void note_sent(std::int64_t pixels, std::int64_t bytes) noexcept {
    bytes_sent += bytes;
    pixels_sent += pixels;
    ++messages_sent;
  }
  void note_received(std::int64_t pixels, std::int64_t bytes) noexcept {
    bytes_received += bytes;
    pixels_received += pixels;
    ++messages_received;
  }
  friend constexpr bool operator==(const traffic&, const traffic&) = default;
};

}  // namespace dsh
