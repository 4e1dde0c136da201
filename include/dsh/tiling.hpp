// dsh/tiling.hpp — the screen cut into tx x ty tiles (D = tx * ty regions).
//
// Column edges x_i = floor(i * W / tx), row edges y_j = floor(j * H / ty),
// tile (i, j) = [x_i, x_{i+1}) x [y_j, y_{j+1}), tile index d = j * tx + i
// (row-major, top-left first). Every tile has at least one pixel: a tiling
// with more columns than pixel columns (or rows) is an error, and so is one
// with more than tiling::max_tiles (2^20) tiles in all.
#pragma once

#include <cstdint>
#include <string>

#include "dsh/error.hpp"
#include "dsh/rect.hpp"

namespace dsh {

// A rect inside one tile, e.g. the tight bounds of a rank's pixels in tile d.
struct tile_rect {
  int tile = 0;
  rect bounds{};
  friend constexpr bool operator==(const tile_rect&, const tile_rect&) = default;
};

// The tiles that overlap a rect: columns [i0, i1) and rows [j0, j1).
struct tile_range {
  int i0 = 0, i1 = 0, j0 = 0, j1 = 0;
  [[nodiscard]] constexpr bool empty() const noexcept { return i1 <= i0 || j1 <= j0; }
};

class tiling {
 public:
  tiling() = default;

  tiling(int width, int height, int columns, int rows)
      : width_(width), height_(height), columns_(columns), rows_(rows) {
    auto value = [&] { return std::to_string(columns) + "x" + std::to_string(rows); };  // formatted only for an error
    if (width < 1 || height < 1)
      throw error(-1, "screen", std::to_string(width) + "x" + std::to_string(height), "screen must be at least 1x1");
    if (columns < 1 || rows < 1) throw error(-1, "tiles", value(), "need at least one tile in each direction");
    if (columns > width || rows > height)
      throw error(-1, "tiles", value(),
                  "more tiles than pixels on a " + std::to_string(width) + "x" + std::to_string(height) +
                      " screen (at most one tile per pixel column and row)");
    // Counted in 64 bits: 65536 x 65536 tiles would wrap an int to 0.
    const std::int64_t count = std::int64_t(columns) * std::int64_t(rows);
    if (count > max_tiles)
      throw error(-1, "tiles", value(),
                  std::to_string(count) + " tiles; at most " + std::to_string(max_tiles) +
                      " (2^20) tiles in all (planners and engines keep per-tile lists)");
  }

  // The most tiles a tiling may have (columns x rows). Per-tile lists cost
  // memory and time per tile, and count() stays far from int's range.
  static constexpr std::int64_t max_tiles = std::int64_t(1) << 20;

  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] int columns() const noexcept { return columns_; }
  [[nodiscard]] int rows() const noexcept { return rows_; }
  [[nodiscard]] int count() const noexcept { return columns_ * rows_; }
  [[nodiscard]] rect screen() const noexcept { return {0, 0, width_, height_}; }

  [[nodiscard]] int column_edge(int i) const noexcept {
    return int(std::int64_t(i) * width_ / columns_);
  }
  [[nodiscard]] int row_edge(int j) const noexcept { return int(std::int64_t(j) * height_ / rows_); }

  [[nodiscard]] int index(int i, int j) const noexcept { return j * columns_ + i; }
  [[nodiscard]] rect tile(int i, int j) const noexcept {
    return {column_edge(i), row_edge(j), column_edge(i + 1), row_edge(j + 1)};
  }
  [[nodiscard]] rect tile(int d) const noexcept { return tile(d % columns_, d / columns_); }

  // The column i with x_i <= x < x_{i+1}, for 0 <= x < width.
  [[nodiscard]] int column_of(int x) const noexcept {
    return int((std::int64_t(x + 1) * columns_ - 1) / width_);
  }
  [[nodiscard]] int row_of(int y) const noexcept { return int((std::int64_t(y + 1) * rows_ - 1) / height_); }
  [[nodiscard]] int tile_of(int x, int y) const noexcept { return index(column_of(x), row_of(y)); }

  // Tiles overlapping r (clipped to the screen).
  [[nodiscard]] tile_range overlapping(const rect& r) const noexcept {
    const rect c = intersect(r, screen());
    if (c.empty()) return {};
    return {column_of(c.x0), column_of(c.x1 - 1) + 1, row_of(c.y0), row_of(c.y1 - 1) + 1};
  }

  friend bool operator==(const tiling&, const tiling&) = default;

 private:
  int width_ = 1, height_ = 1, columns_ = 1, rows_ = 1;
};

}  // namespace dsh
