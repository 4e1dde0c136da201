// dsh/version.hpp — the library version (kept equal to CMake's project version).
#pragma once

#define DSH_VERSION_MAJOR 0
#define DSH_VERSION_MINOR 1
#define DSH_VERSION_PATCH 0

namespace dsh {
inline constexpr int version_major = DSH_VERSION_MAJOR;
inline constexpr int version_minor = DSH_VERSION_MINOR;
inline constexpr int version_patch = DSH_VERSION_PATCH;
}  // namespace dsh
