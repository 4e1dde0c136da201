// dsh/encoding.hpp — how pixels of a piece are put on the wire.
//
//   raw          every pixel of the region, row-major
//   active_runs  runs of stored pixels between skipped identity pixels (the
//                blend policy's is_identity: all-zero for over), used for a
//                piece only when smaller than raw — IceT's active-pixel
//                encoding does the same for whole images
// As an engine option, the value is the most a piece may use: active_runs
// lets each piece pick the smaller of the two, raw forces raw. The wire
// layout of each is in dsh/wire.hpp; a new encoding is a new value here and
// its writer and reader there.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "dsh/error.hpp"

namespace dsh {

enum class encoding : std::uint32_t { raw = 0, active_runs = 1 };

inline constexpr encoding all_encodings[] = {encoding::raw, encoding::active_runs};

[[nodiscard]] constexpr std::string_view to_string(encoding e) noexcept {
  switch (e) {
    case encoding::raw: return "raw";
    case encoding::active_runs: return "runs";
  }
  return "?";
}

// "raw" or "runs"; throws dsh::error naming the field.
[[nodiscard]] inline encoding parse_encoding(std::string_view text, const std::string& field = "encoding") {
  for (encoding e : all_encodings)
    if (text == to_string(e)) return e;
  throw error(-1, field, std::string(text), "unknown encoding (expected raw or runs)");
}

}  // namespace dsh
