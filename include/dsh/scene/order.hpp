// dsh/scene/order.hpp — visibility order and screen rects of a regular block
// grid (target dsh::scene: needs GLM).
//
// A volume box cut into bx x by x bz axis-aligned blocks (block index
// i + bx * (j + by * k)). For a camera we return the blocks front to back and
// each block's projected screen rect — how examples and benchmarks turn a
// volume decomposition into a layout.
//
// Why the order is right: along any ray, each axis coordinate is monotone, so
// the ray's slab index on that axis only moves away from the eye's slab
// (perspective) or along the view direction (orthographic). Summing the slab
// distances over the three axes therefore strictly increases from one block
// to the next block the ray enters; sorting blocks by that sum (ties by index)
// never puts a block behind one it occludes. Blocks with equal sums are never
// met by one ray in both orders.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "dsh/scene/camera.hpp"
#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/rect.hpp"

namespace dsh {

struct box {
  glm::dvec3 lo{0.0};
  glm::dvec3 hi{1.0};
};

// Block edges per axis: edges[a] has count(a) + 1 increasing values.
class block_grid {
 public:
  block_grid() = default;
  explicit block_grid(std::array<std::vector<double>, 3> edges) : edges_(std::move(edges)) {
    static constexpr const char* names[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      const auto& e = edges_[std::size_t(a)];
      if (e.size() < 2) throw error(-1, std::string("grid edges ") + names[a], "", "need at least one block per axis");
      for (std::size_t i = 1; i < e.size(); ++i)
        if (!(e[i] > e[i - 1]))
          throw error(-1, std::string("grid edges ") + names[a], detail::to_text(e[i]),
                      "block edges must increase strictly");
    }
  }

  [[nodiscard]] int count(int axis) const noexcept { return int(edges_[std::size_t(axis)].size()) - 1; }
  [[nodiscard]] int size() const noexcept { return count(0) * count(1) * count(2); }
  [[nodiscard]] const std::vector<double>& edges(int axis) const noexcept { return edges_[std::size_t(axis)]; }
  [[nodiscard]] int index(int i, int j, int k) const noexcept { return i + count(0) * (j + count(1) * k); }
  [[nodiscard]] std::array<int, 3> cell(int block) const noexcept {
    return {block % count(0), (block / count(0)) % count(1), block / (count(0) * count(1))};
  }
  [[nodiscard]] box block_box(int block) const noexcept {
    const auto c = cell(block);
    return {{edges_[0][std::size_t(c[0])], edges_[1][std::size_t(c[1])], edges_[2][std::size_t(c[2])]},
            {edges_[0][std::size_t(c[0]) + 1], edges_[1][std::size_t(c[1]) + 1], edges_[2][std::size_t(c[2]) + 1]}};
  }
  [[nodiscard]] box bounds() const noexcept {
    return {{edges_[0].front(), edges_[1].front(), edges_[2].front()},
            {edges_[0].back(), edges_[1].back(), edges_[2].back()}};
  }

 private:
  std::array<std::vector<double>, 3> edges_{{{0.0, 1.0}, {0.0, 1.0}, {0.0, 1.0}}};
};

// bx x by x bz equal blocks of box b.
[[nodiscard]] inline block_grid uniform_grid(const box& b, int bx, int by, int bz) {
  const int counts[3] = {bx, by, bz};
  std::array<std::vector<double>, 3> edges;
  for (int a = 0; a < 3; ++a) {
    if (counts[a] < 1)
      throw error(-1, "grid", std::to_string(bx) + "x" + std::to_string(by) + "x" + std::to_string(bz),
                  "need at least one block per axis");
    for (int i = 0; i <= counts[a]; ++i)
      edges[std::size_t(a)].push_back(b.lo[a] + (b.hi[a] - b.lo[a]) * double(i) / double(counts[a]));
  }
  return block_grid(std::move(edges));
}

// A volume of voxels[a] voxels with spacing[a] world units per voxel, split
// at voxel boundaries floor(i * voxels / blocks) (so blocks differ by at most
// one voxel). The volume spans [0, voxels * spacing) on each axis.
[[nodiscard]] inline block_grid voxel_grid(const std::array<int, 3>& voxels, const std::array<double, 3>& spacing,
                                           const std::array<int, 3>& blocks) {
  std::array<std::vector<double>, 3> edges;
  for (int a = 0; a < 3; ++a) {
    if (blocks[std::size_t(a)] < 1 || blocks[std::size_t(a)] > voxels[std::size_t(a)])
      throw error(-1, "grid", std::to_string(blocks[std::size_t(a)]),
                  "blocks per axis must be between 1 and the voxel count " + std::to_string(voxels[std::size_t(a)]));
    for (int i = 0; i <= blocks[std::size_t(a)]; ++i)
      edges[std::size_t(a)].push_back(double(std::int64_t(i) * voxels[std::size_t(a)] / blocks[std::size_t(a)]) *
                                      spacing[std::size_t(a)]);
  }
  return block_grid(std::move(edges));
}

namespace detail {
// The eye's slab on one axis: -1 before the first edge, count past the last.
inline int eye_slab(const std::vector<double>& edges, double e) noexcept {
  const auto it = std::upper_bound(edges.begin(), edges.end(), e);
  return int(it - edges.begin()) - 1;  // -1 .. count
}
}  // namespace detail

// Blocks of g front to back for camera cam: result[k] = the block at
// visibility position k.
[[nodiscard]] inline std::vector<int> visibility_order(const block_grid& g, const camera& cam) {
  std::array<std::vector<int>, 3> key;  // key[a][i]: slab distance of slab i on axis a
  for (int a = 0; a < 3; ++a) {
    const int n = g.count(a);
    key[std::size_t(a)].resize(std::size_t(n));
    if (cam.kind == projection::perspective) {
      const int s = std::min(detail::eye_slab(g.edges(a), cam.eye[a]), n);
      for (int i = 0; i < n; ++i) key[std::size_t(a)][std::size_t(i)] = std::abs(i - s);
    } else {
      const double f = cam.forward[a];
      for (int i = 0; i < n; ++i) key[std::size_t(a)][std::size_t(i)] = f > 0 ? i : (f < 0 ? n - 1 - i : 0);
    }
  }
  std::vector<int> blocks(static_cast<std::size_t>(g.size()));
  std::iota(blocks.begin(), blocks.end(), 0);
  std::vector<int> sum(blocks.size());
  for (int b = 0; b < g.size(); ++b) {
    const auto c = g.cell(b);
    sum[std::size_t(b)] = key[0][std::size_t(c[0])] + key[1][std::size_t(c[1])] + key[2][std::size_t(c[2])];
  }
  std::stable_sort(blocks.begin(), blocks.end(), [&](int a, int b) { return sum[std::size_t(a)] < sum[std::size_t(b)]; });
  return blocks;
}

// The pixels whose centre rays can hit box b: the bounding rect of the
// projected corners, widened by 1e-7 px against rounding, clipped to the
// screen. A perspective box reaching behind the eye covers the whole screen.
[[nodiscard]] inline rect project_box(const camera& cam, const box& b) {
  double x_min = 1e300, x_max = -1e300, y_min = 1e300, y_max = -1e300;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? b.hi.x : b.lo.x, (c & 2) ? b.hi.y : b.lo.y, (c & 4) ? b.hi.z : b.lo.z);
    const auto s = cam.project(p);
    if (!s) return {0, 0, cam.width, cam.height};
    x_min = std::min(x_min, s->x);
    x_max = std::max(x_max, s->x);
    y_min = std::min(y_min, s->y);
    y_max = std::max(y_max, s->y);
  }
  constexpr double slack = 1e-7;
  // Pixel x is covered when x_min <= x + 0.5 <= x_max.
  auto lo = [](double v) { return std::ceil(v - 0.5 - slack); };
  auto hi = [](double v) { return std::floor(v - 0.5 + slack) + 1.0; };
  const double x0 = std::clamp(lo(x_min), 0.0, double(cam.width));
  const double x1 = std::clamp(hi(x_max), 0.0, double(cam.width));
  const double y0 = std::clamp(lo(y_min), 0.0, double(cam.height));
  const double y1 = std::clamp(hi(y_max), 0.0, double(cam.height));
  const rect r{int(x0), int(y0), int(x1), int(y1)};
  return r.empty() ? rect{} : r;
}

// The layout of a block grid seen by cam: rank q renders block q.
[[nodiscard]] inline layout block_layout(const block_grid& g, const camera& cam) {
  layout l;
  l.width = cam.width;
  l.height = cam.height;
  const std::vector<int> front_to_back_blocks = visibility_order(g, cam);
  l.order.assign(std::size_t(g.size()), 0);
  for (int k = 0; k < g.size(); ++k) l.order[std::size_t(front_to_back_blocks[std::size_t(k)])] = k;
  l.rects.resize(std::size_t(g.size()));
  for (int q = 0; q < g.size(); ++q) l.rects[std::size_t(q)] = project_box(cam, g.block_box(q));
  return l;
}

}  // namespace dsh
