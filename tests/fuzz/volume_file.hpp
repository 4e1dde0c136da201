// volume_file.hpp — shared by the volume-file fuzz targets: the input is
// written to a file (libzip and niftilib read paths), read as dsh-render
// reads a volume (read_info, then one rank's block), and removed.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "volume_io.hpp"

namespace dsh_fuzz {

// Reads the volume as dsh-render does: its shape, then the block of the
// first (up to) 8 x 8 x 8 voxels, as rank 0 of a fine block grid would.
inline void read_like_dsh_render(const std::string& path) {
  try {
    const dsh_render::volume_info v = dsh_render::read_info(path);
    if (v.shape[0] <= 0 || v.shape[1] <= 0 || v.shape[2] <= 0) return;  // dsh-render refuses an empty volume
    const std::array<std::int64_t, 3> lo{0, 0, 0};
    std::array<std::int64_t, 3> hi{};
    for (std::size_t a = 0; a < 3; ++a) hi[a] = std::min<std::int64_t>(v.shape[a], 8) - 1;
    (void)dsh_render::read_block(path, lo, hi);
  } catch (const dsh::error&) {
  }
}

// Writes data to a fresh file named ...suffix in TMPDIR (or /tmp), reads it
// and removes it.
inline int run_on_file(const std::uint8_t* data, std::size_t size, const char* suffix) {
  const char* dir = std::getenv("TMPDIR");
  std::string path = std::string(dir && *dir ? dir : "/tmp") + "/dsh-fuzz-XXXXXX" + suffix;
  const int fd = mkstemps(path.data(), int(std::string(suffix).size()));
  if (fd < 0) std::abort();
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = write(fd, data + done, size - done);
    if (n <= 0) std::abort();
    done += std::size_t(n);
  }
  close(fd);
  read_like_dsh_render(path);
  std::remove(path.c_str());
  return 0;
}

}  // namespace dsh_fuzz
