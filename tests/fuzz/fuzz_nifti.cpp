// libFuzzer target: a NIfTI .nii or .nii.gz volume file, read as dsh-render reads one
// (examples/04-volume-render/volume_io.hpp). Input is the file's bytes.
#include <cstddef>
#include <cstdint>

#include "volume_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Named as a user would name it: .nii.gz when gzip's magic starts it.
  const bool gz = size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
  return dsh_fuzz::run_on_file(data, size, gz ? ".nii.gz" : ".nii");
}
