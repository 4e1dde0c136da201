// libFuzzer target: a .npy volume file, read as dsh-render reads one
// (examples/04-volume-render/volume_io.hpp). Input is the file's bytes.
#include <cstddef>
#include <cstdint>

#include "volume_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return dsh_fuzz::run_on_file(data, size, ".npy");
}
