// libFuzzer target: a message another rank sent (dsh/wire.hpp), with its
// piece headers and active-pixel run headers, parsed against the regions the
// schedule expects and composited into a working buffer as the executor does;
// or a gather message (dsh/mpi/gather.hpp), whose trailer names its regions,
// parsed and copied into the final image as the root does. Framing:
// wire_input.hpp. Every malformed message must be refused with dsh::error.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "dsh/mpi/gather.hpp"
#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
#include "wire_input.hpp"

namespace {

template <dsh::pixel_format Wire>
void receive(const dsh_fuzz::wire_input& in) {
  // Received messages start 4-byte aligned (MPI buffers are), so pixel
  // data is: the copy keeps that, whatever offset the framing left.
  std::vector<std::uint32_t> storage((in.message.size() + 3) / 4);
  if (!in.message.empty()) std::memcpy(storage.data(), in.message.data(), in.message.size());
  const std::span<const std::byte> message(reinterpret_cast<const std::byte*>(storage.data()), in.message.size());
  std::vector<dsh::piece_view> pieces;
  const dsh::rect screen{0, 0, dsh_fuzz::screen_size, dsh_fuzz::screen_size};
  try {
    if (in.gather) {
      // The root: the trailer's regions, then every piece copied into the image.
      std::vector<dsh::rect> regions;
      std::span<const std::byte> msg = message;
      dsh::mpi::detail::read_region_trailer(regions, msg, screen, 1);
      dsh::parse_message_into<Wire>(pieces, msg, regions, 1);
      dsh::image<Wire> final_image(screen);
      for (const dsh::piece_view& p : pieces) dsh::copy_piece<Wire, Wire>(final_image.view(), p);
    } else {
      dsh::parse_message_into<Wire>(pieces, message, in.regions, 1);
      dsh::image<dsh::rgba32f> buf(screen);
      for (const dsh::piece_view& p : pieces) dsh::composite_piece<dsh::rgba32f, Wire>(buf.view(), p, in.in_front);
    }
  } catch (const dsh::error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const dsh_fuzz::wire_input in = dsh_fuzz::frame(data, size);
  switch (in.format) {
    case 1: receive<dsh::rgba16f>(in); break;
    case 2: receive<dsh::rgba8>(in); break;
    default: receive<dsh::rgba32f>(in); break;
  }
  return 0;
}
