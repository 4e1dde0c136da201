// dsh/traffic.hpp — what one rank sends and receives in one run of a
// schedule, counted the same way by every engine and by the statistics; and
// the bytes it copies between images in a frame (the MPI compositor).
//
// bytes_copied counts the bytes written by copying or converting pixels from
// one image or message into another image: a partial into the working
// buffer, a region into a scratch image, the buffer into a final image or
// owned piece (rounding included), a gathered piece into the final image.
// Not counted: compositing (a piece over the buffer), constant fills (the
// identity, the background where no owner draws) and building a message
// (that is bytes_sent).
#pragma once

#include <cstdint>

namespace dsh {

struct traffic {
  std::int64_t bytes_sent = 0, bytes_received = 0;
  std::int64_t pixels_sent = 0, pixels_received = 0;  // region pixels, before encoding
  std::int64_t messages_sent = 0, messages_received = 0;
  std::int64_t bytes_copied = 0;  // see above; 0 from the in-process engine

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
  void note_copied(std::int64_t bytes) noexcept { bytes_copied += bytes; }
  void note_received(std::int64_t pixels, std::int64_t bytes) noexcept {
    bytes_received += bytes;
    pixels_received += pixels;
    ++messages_received;
  }
  friend constexpr bool operator==(const traffic&, const traffic&) = default;
};

}  // namespace dsh
