// dsh/rect.hpp — half-open integer rectangles on the screen.
//
// A rect is [x0, x1) x [y0, y1): x0 and y0 are inside, x1 and y1 are not.
// Screen coordinates: x grows to the right, y grows DOWN (row 0 is the top
// row, as in image files). A rect with x1 <= x0 or y1 <= y0 is empty; all
// operations return the canonical empty rect {0, 0, 0, 0} for empty results,
// so empty rects compare equal.
#pragma once

#include <algorithm>
#include <cstdint>
#include <ostream>
#include <string>

namespace dsh {

struct rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;

  [[nodiscard]] constexpr bool empty() const noexcept { return x1 <= x0 || y1 <= y0; }
  [[nodiscard]] constexpr int width() const noexcept { return empty() ? 0 : x1 - x0; }
  [[nodiscard]] constexpr int height() const noexcept { return empty() ? 0 : y1 - y0; }
  [[nodiscard]] constexpr std::int64_t area() const noexcept {
    return std::int64_t(width()) * std::int64_t(height());
  }
  [[nodiscard]] constexpr bool contains(int x, int y) const noexcept {
    return x >= x0 && x < x1 && y >= y0 && y < y1;
  }
  // True when every pixel of r is in *this (an empty r is in every rect).
  [[nodiscard]] constexpr bool contains(const rect& r) const noexcept {
    return r.empty() || (r.x0 >= x0 && r.x1 <= x1 && r.y0 >= y0 && r.y1 <= y1);
  }
  friend constexpr bool operator==(const rect&, const rect&) = default;
};

// Pixels in both a and b.
[[nodiscard]] constexpr rect intersect(const rect& a, const rect& b) noexcept {
  const rect r{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
  return r.empty() ? rect{} : r;
}

// The bounding rectangle of a and b; an empty operand is ignored.
[[nodiscard]] constexpr rect unite(const rect& a, const rect& b) noexcept {
  if (a.empty()) return b.empty() ? rect{} : b;
  if (b.empty()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

[[nodiscard]] constexpr bool overlaps(const rect& a, const rect& b) noexcept {
  return !intersect(a, b).empty();
}

// "[x0,y0,x1,y1]", the same text as the JSON form.
[[nodiscard]] inline std::string to_string(const rect& r) {
  return "[" + std::to_string(r.x0) + "," + std::to_string(r.y0) + "," + std::to_string(r.x1) + "," +
         std::to_string(r.y1) + "]";
}

inline std::ostream& operator<<(std::ostream& os, const rect& r) { return os << to_string(r); }

}  // namespace dsh
