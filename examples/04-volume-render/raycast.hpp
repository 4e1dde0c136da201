// raycast.hpp — segmented ray casting of one block (Hsu 1993).
//
// Every ray samples ONE global grid, t_k = t_0 + k * delta from its entry t_0
// into the volume box — the grid of reference/raycast.py, computed with the
// same operations. Sample k belongs to the block whose half-open coordinate
// range [e_lo, e_hi) contains it on every axis (the last block includes the
// volume's far face), so every sample of the full ray is taken by exactly one
// block, and compositing the segments in visibility order reproduces the
// whole ray. A segment is accumulated in double (front to back) and stored
// as float: the only float roundings are that store and the compositing.
//
// Empty-space skipping: the block is cut into macro-cells of 8^3 voxels with
// the min and max of the voxels their samples interpolate; a cell whose value
// range the transfer function maps to opacity 0 contributes exactly nothing,
// so its samples are skipped (jumping to one sample before the cell's exit).
// Early ray termination (optional) stops a segment at a given opacity.
// With the scene's "shading": true, each sample's colour (not its opacity) is
// lit as an isosurface's is (below): colour x (0.2 + 0.8 |N . L|).
//
// Isosurfaces (render_isosurface): the first sample k of the same global grid
// whose trilinear value is >= the iso value is the ray's hit; a block finds
// the first among the samples it owns, so the nearest of the blocks' hits is
// the whole ray's (the z-buffer, dsh/zbuffer.hpp, composites them). The hit
// is shaded with a headlight (light along the view ray) and two-sided
// Lambert: colour x (0.2 + 0.8 |N . L|), N the normalized gradient: central
// differences on the global voxel grid, (v[i+1] - v[i-1]) / 2 per axis (the
// index clamped to the volume at its faces), interpolated trilinearly to the
// hit like the value, then divided by the spacing (world units); a zero
// gradient counts as facing the light. The differences reach one voxel past
// a block on each side: an isosurface block is read with a ghost layer of one
// voxel below and two above (block_read_range), as is a shaded volume's. Its depth is linear
// in the distance t along the ray: z = (t - (D - r)) / (2 r), D the eye's
// distance to the volume box's centre and r the box's bounding radius (0 at
// the near side of the bounding sphere, 1 at its far side). Samples are at
// least 2^-20 of the diagonal apart (max_samples_per_ray), so two samples of
// one ray never round to the same float depth. No hit: the far pixel (z = 1,
// colour 0). reference/raycast.py (--mode isosurface) computes the same
// doubles in the same order, so the composite equals it bit for bit.
//
// Mixed scenes (render_options::mixed): the translucent volume, and inside
// it the opaque isosurface: the first owned sample >= the iso value adds the
// surface's shaded colour with opacity 1 (shaded as an isosurface hit is)
// and ends the segment. The ray's later blocks lie behind that sample, so
// over in visibility order composites them to nothing: no depth is needed.
// A macro-cell is empty only if the transfer function gives it no opacity
// and no sample in it can reach the iso value.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "dsh/depth_pixel.hpp"
#include "dsh/image.hpp"
#include "dsh/scene/camera.hpp"
#include "dsh/scene/order.hpp"
#include "dsh/zbuffer.hpp"
#include "scene.hpp"
#include "volume_io.hpp"

namespace dsh_render {

// The whole volume's geometry: voxel (i, j, k) at world (i sx, j sy, k sz).
struct volume_geometry {
  std::array<std::int64_t, 3> n{0, 0, 0};  // voxels per axis, (x, y, z)
  std::array<double, 3> s{1, 1, 1};        // spacing, (x, y, z)
  [[nodiscard]] dsh::box box() const noexcept {
    return {{0, 0, 0}, {double(n[0] - 1) * s[0], double(n[1] - 1) * s[1], double(n[2] - 1) * s[2]}};
  }
  [[nodiscard]] double delta(double step) const noexcept { return step * std::min({s[0], s[1], s[2]}); }
};

// The most samples one ray may take. Sample indices are converted from
// doubles to int64, and the work per ray follows them: a step of 1e-300
// voxels made the conversion undefined (an empty image, exit 0), and 1e-6
// ran for minutes. 2^20 samples is ~600 along the diagonal of a 1024^3
// volume at step 0.001.
inline constexpr double max_samples_per_ray = double(1 << 20);

// Throws dsh::error naming "step" unless every ray's samples stay within
// max_samples_per_ray: the longest ray through the volume box is its
// diagonal, and samples are delta = step x the smallest spacing apart.
inline void check_sampling(const volume_geometry& g, double step) {
  const dsh::box b = g.box();
  const double diagonal = std::hypot(b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z);
  const double delta = g.delta(step);
  const double samples = diagonal / delta + 1;
  if (delta > 0 && std::isfinite(delta) && samples <= max_samples_per_ray) return;
  throw dsh::error(-1, "step", dsh::detail::to_text(step),
                   "samples " + dsh::detail::to_text(delta) + " apart (step x the smallest voxel spacing " +
                       dsh::detail::to_text(std::min({g.s[0], g.s[1], g.s[2]})) + ") give " +
                       dsh::detail::to_text(samples) + " samples along the volume's diagonal (" +
                       dsh::detail::to_text(diagonal) + "); at most " + dsh::detail::to_text(max_samples_per_ray) +
                       " samples per ray are allowed: raise \"step\" or the voxel spacing");
}

// One block: sample coordinates u with lo[a] <= u < hi[a] (<= on the volume's
// last voxel plane); data holds voxels lo .. hi inclusive (the +1 ghost).
struct block_extent {
  std::array<std::int64_t, 3> lo{0, 0, 0}, hi{0, 0, 0};  // (x, y, z), voxel coordinates
};

// A bx x by x bz block decomposition of the volume: block edges in voxel
// coordinates floor(i (n - 1) / b) per axis (neighbouring blocks share their
// boundary voxel plane), the world-space grid for visibility order, and a
// rank's block. dsh-render and the benchmarks decompose the same way.
struct block_decomposition {
  std::array<std::vector<std::int64_t>, 3> edges;  // voxel coordinates, per axis (x, y, z)
  dsh::block_grid grid;

  block_decomposition(const volume_geometry& g, const std::array<int, 3>& b) : edges(voxel_edges(g, b)), grid(world(g, edges)) {}

  [[nodiscard]] block_extent block(int rank) const {
    const auto cell = grid.cell(rank);
    block_extent e;
    for (std::size_t a = 0; a < 3; ++a) {
      e.lo[a] = edges[a][std::size_t(cell[a])];
      e.hi[a] = edges[a][std::size_t(cell[a]) + 1];
    }
    return e;
  }

 private:
  static std::array<std::vector<std::int64_t>, 3> voxel_edges(const volume_geometry& g, const std::array<int, 3>& b) {
    std::array<std::vector<std::int64_t>, 3> e;
    for (std::size_t a = 0; a < 3; ++a) {
      if (b[a] < 1 || b[a] > g.n[a] - 1)
        throw dsh::error(-1, "grid", std::to_string(b[0]) + "x" + std::to_string(b[1]) + "x" + std::to_string(b[2]),
                         "needs 1 to (voxels - 1) blocks on every axis");
      for (int i = 0; i <= b[a]; ++i) e[a].push_back(std::int64_t(i) * (g.n[a] - 1) / b[a]);
    }
    return e;
  }
  static std::array<std::vector<double>, 3> world(const volume_geometry& g, const std::array<std::vector<std::int64_t>, 3>& e) {
    std::array<std::vector<double>, 3> w;
    for (std::size_t a = 0; a < 3; ++a)
      for (std::int64_t v : e[a]) w[a].push_back(double(v) * g.s[a]);
    return w;
  }
};

struct render_options {
  bool skip_empty = true;
  double early_termination = 2.0;  // > 1: off
  int cell = 8;                    // macro-cell edge in voxels
  // Isosurface mode (render_isosurface): the value, and the empty cells are
  // those whose voxels all lie below it (no sample there can reach it).
  std::optional<double> iso;
  std::array<double, 3> iso_colour{0.9, 0.9, 0.9};
  // Mixed scenes (render(), with iso): the surface inside the volume.
  bool mixed = false;
};

// The voxels (x, y, z: lo, hi inclusive) a block reads: lo .. hi (the +1
// ghost of every block), and when it shades (isosurfaces, shaded volumes)
// one more on each side, for the central differences of the gradient
// (clamped to the volume).
struct read_range {
  std::array<std::int64_t, 3> lo{0, 0, 0}, hi{0, 0, 0};
};
[[nodiscard]] inline read_range block_read_range(const volume_geometry& g, const block_extent& e, bool shaded) {
  read_range r{e.lo, e.hi};
  if (shaded)
    for (std::size_t a = 0; a < 3; ++a) {
      r.lo[a] = std::max<std::int64_t>(e.lo[a] - 1, 0);
      r.hi[a] = std::min<std::int64_t>(e.hi[a] + 1, g.n[a] - 1);
    }
  return r;
}

// The depth mapping of the header comment, for a camera of the volume box.
struct depth_range {
  double near = 0, span = 1;  // z = (t - near) / span
  depth_range(const dsh::camera& cam, const dsh::box& b) {
    const double ex = b.hi.x - b.lo.x, ey = b.hi.y - b.lo.y, ez = b.hi.z - b.lo.z;
    const double r = 0.5 * std::sqrt(ex * ex + ey * ey + ez * ez);
    const double cx = 0.5 * (b.lo.x + b.hi.x) - cam.eye.x, cy = 0.5 * (b.lo.y + b.hi.y) - cam.eye.y,
                 cz = 0.5 * (b.lo.z + b.hi.z) - cam.eye.z;
    const double d = std::sqrt(cx * cx + cy * cy + cz * cz);
    near = d - r;
    span = 2.0 * r;
  }
};

struct render_counters {
  std::int64_t rays = 0, samples = 0, skipped_samples = 0;
};

// Entry (>= 0) and exit of a ray into box b, in reference/raycast.py's order.
inline void slab(const dsh::ray& r, const dsh::box& b, double& t0, double& t1) noexcept {
  double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double o = r.origin[a], d = r.direction[a];
    if (d != 0) {
      const double u = (b.lo[a] - o) / d, v = (b.hi[a] - o) / d;
      tmin = std::max(tmin, std::min(u, v));
      tmax = std::min(tmax, std::max(u, v));
    } else if (o < b.lo[a] || o > b.hi[a]) {
      tmax = -std::numeric_limits<double>::infinity();
    }
  }
  t0 = std::max(tmin, 0.0);
  t1 = tmax;
}

class block_renderer {
 public:
  block_renderer(const volume_geometry& g, const block_extent& e, const block_data& data, const scene& sc,
                 const render_options& o)
      : g_(g), e_(e), data_(data), scene_(sc), options_(o) {
    build_cells();
  }

  // The block's world box (its sample range).
  [[nodiscard]] dsh::box world_box() const noexcept {
    return {{double(e_.lo[0]) * g_.s[0], double(e_.lo[1]) * g_.s[1], double(e_.lo[2]) * g_.s[2]},
            {double(e_.hi[0]) * g_.s[0], double(e_.hi[1]) * g_.s[1], double(e_.hi[2]) * g_.s[2]}};
  }

  // The block's partial image over its projected rect (premultiplied, float).
  dsh::image<dsh::rgba32f> render(const dsh::camera& cam, render_counters& counters) const {
    return cast<dsh::rgba32f>(cam, counters, [&](const dsh::ray& ray, double t0, double delta, std::int64_t k_lo,
                                                 std::int64_t k_hi, std::int64_t& samples, std::int64_t& skipped) {
      return march(ray, t0, delta, k_lo, k_hi, samples, skipped);
    });
  }

  // The block's first hits (render_options::iso) over its projected rect:
  // shaded colour and depth, the far pixel where no owned sample hits.
  dsh::image<dsh::rgbz32f> render_isosurface(const dsh::camera& cam, render_counters& counters) const {
    const depth_range depth(cam, g_.box());
    return cast<dsh::rgbz32f>(cam, counters, [&](const dsh::ray& ray, double t0, double delta, std::int64_t k_lo,
                                                 std::int64_t k_hi, std::int64_t& samples, std::int64_t& skipped) {
      return first_hit(ray, t0, delta, k_lo, k_hi, depth, samples, skipped);
    });
  }

 private:
  // Every ray through the block's projected rect that meets the block, on
  // OpenMP threads over rows: pixel(ray, t0, delta, k_lo, k_hi, samples,
  // skipped) gives its pixel from candidate sample indices k_lo..k_hi (one
  // sample of margin each side; the exact ownership test decides).
  template <class P, class Pixel>
  dsh::image<P> cast(const dsh::camera& cam, render_counters& counters, Pixel&& pixel) const {
    const dsh::rect r = dsh::project_box(cam, world_box());
    dsh::image<P> img(r);
    const dsh::box vbox = g_.box();
    const double delta = g_.delta(scene_.step);
    std::int64_t samples = 0, skipped = 0, rays = 0;
#pragma omp parallel for schedule(dynamic, 4) reduction(+ : samples, skipped, rays)
    for (int y = r.y0; y < r.y1; ++y) {
      for (int x = r.x0; x < r.x1; ++x) {
        const dsh::ray ray = cam.ray_through(x + 0.5, y + 0.5);
        double t0, t1;
        slab(ray, vbox, t0, t1);
        if (!(t1 >= t0)) continue;
        double b0, b1;
        slab(ray, world_box(), b0, b1);
        if (!(b1 >= b0)) continue;
        ++rays;
        const std::int64_t k_lo = std::max<std::int64_t>(0, std::int64_t(std::floor((b0 - t0) / delta)) - 1);
        const std::int64_t k_hi = std::min(std::int64_t(std::floor((b1 - t0) / delta)) + 2,
                                           std::int64_t(std::floor((t1 - t0) / delta)) + 2);
        img.at(x, y) = pixel(ray, t0, delta, k_lo, k_hi, samples, skipped);
      }
    }
    counters.rays += rays;
    counters.samples += samples;
    counters.skipped_samples += skipped;
    return img;
  }

  // Lambert with a headlight (header comment): 0.2 + 0.8 |N . L| at cell
  // i, fractions f, for a ray along `direction` (a unit vector).
  [[nodiscard]] double lambert(const std::int64_t i[3], const double f[3], const glm::dvec3& direction) const noexcept {
    const double wx = gradient(i, f, 0) / g_.s[0], wy = gradient(i, f, 1) / g_.s[1], wz = gradient(i, f, 2) / g_.s[2];
    const double length = std::sqrt(wx * wx + wy * wy + wz * wz);
    const double facing = length > 0 ? std::abs(wx * direction.x + wy * direction.y + wz * direction.z) / length : 1.0;
    return 0.2 + 0.8 * facing;
  }

  // Calls sample(t, i, f) on each sample k_lo..k_hi of one ray that this
  // block owns, front to back (t its distance, i its cell, f the fractions
  // in it), skipping empty cells, until it returns true.
  template <class Sample>
  void for_each_sample(const dsh::ray& ray, double t0, double delta, std::int64_t k_lo, std::int64_t k_hi,
                       std::int64_t& samples, std::int64_t& skipped, Sample&& sample) const {
    for (std::int64_t k = k_lo; k <= k_hi; ++k) {
      const double t = t0 + double(k) * delta;
      const double u[3] = {(ray.origin.x + t * ray.direction.x) / g_.s[0], (ray.origin.y + t * ray.direction.y) / g_.s[1],
                           (ray.origin.z + t * ray.direction.z) / g_.s[2]};
      if (!owns(u)) continue;
      std::int64_t i[3];
      double f[3];
      for (int a = 0; a < 3; ++a) {
        i[a] = std::min(std::int64_t(std::floor(u[a])), g_.n[std::size_t(a)] - 2);
        f[a] = u[a] - double(i[a]);
      }
      if (options_.skip_empty && skip_cell(ray, t0, delta, i, k, skipped)) continue;
      ++samples;
      if (sample(t, i, f)) return;
    }
  }

  // One ray's first owned sample in k_lo..k_hi at or above the iso value.
  dsh::rgbz32f first_hit(const dsh::ray& ray, double t0, double delta, std::int64_t k_lo, std::int64_t k_hi,
                         const depth_range& depth, std::int64_t& samples, std::int64_t& skipped) const {
    const double iso = *options_.iso;
    dsh::rgbz32f hit = dsh::far_pixel<dsh::rgbz32f>();
    for_each_sample(ray, t0, delta, k_lo, k_hi, samples, skipped, [&](double t, const std::int64_t i[3], const double f[3]) {
      if (!(trilinear(i, f) >= iso)) return false;
      const double shade = lambert(i, f, ray.direction);
      const auto& c = options_.iso_colour;
      hit = {float(c[0] * shade), float(c[1] * shade), float(c[2] * shade), float((t - depth.near) / depth.span)};
      return true;
    });
    return hit;
  }

  // Empty-space skipping: whether sample k (in cell i) lies in an empty
  // macro-cell; if so k jumps to one sample before the ray leaves it.
  bool skip_cell(const dsh::ray& ray, double t0, double delta, const std::int64_t i[3], std::int64_t& k,
                 std::int64_t& skipped) const {
    if (!empty_[cell_index(i)]) return false;
    ++skipped;
    const dsh::box cb = cell_box(i);
    double c0, c1;
    slab(ray, cb, c0, c1);
    const std::int64_t next = std::int64_t(std::ceil((c1 - t0) / delta)) - 2;
    if (next > k) {
      skipped += next - k;
      k = next;
    }
    return true;
  }

  // The segment of one ray through this block, front to back.
  dsh::rgba32f march(const dsh::ray& ray, double t0, double delta, std::int64_t k_lo, std::int64_t k_hi,
                     std::int64_t& samples, std::int64_t& skipped) const {
    double c[4] = {0, 0, 0, 0};
    const double power = scene_.step;
    const bool surface = options_.mixed && options_.iso;
    for_each_sample(ray, t0, delta, k_lo, k_hi, samples, skipped, [&](double, const std::int64_t i[3], const double f[3]) {
      const double v = trilinear(i, f);
      if (surface && v >= *options_.iso) {  // the opaque surface: its shaded colour, opacity 1, and the ray ends
        const double shade = lambert(i, f, ray.direction);
        const double transmit = 1.0 - c[3];
        for (int ch = 0; ch < 3; ++ch) c[ch] += transmit * (options_.iso_colour[std::size_t(ch)] * shade);
        c[3] += transmit * 1.0;
        return true;
      }
      auto rgba = scene_.tf.at_x(scene_.tf.normalize(v));
      const double a = 1.0 - std::pow(1.0 - std::clamp(rgba[3], 0.0, 1.0), power);
      // The sample's colour lit as an isosurface's (not its opacity); a
      // transparent sample adds exactly zero either way, so it is not lit.
      if (scene_.shading && a > 0) {
        const double shade = lambert(i, f, ray.direction);
        for (int ch = 0; ch < 3; ++ch) rgba[std::size_t(ch)] = rgba[std::size_t(ch)] * shade;
      }
      const double transmit = 1.0 - c[3];
      c[0] += transmit * (rgba[0] * a);
      c[1] += transmit * (rgba[1] * a);
      c[2] += transmit * (rgba[2] * a);
      c[3] += transmit * a;
      return c[3] >= options_.early_termination;
    });
    return {float(c[0]), float(c[1]), float(c[2]), float(c[3])};
  }

  [[nodiscard]] bool owns(const double u[3]) const noexcept {
    for (int a = 0; a < 3; ++a) {
      const double lo = double(e_.lo[std::size_t(a)]), hi = double(e_.hi[std::size_t(a)]);
      const double last = double(g_.n[std::size_t(a)] - 1);
      if (!(u[a] >= lo)) return false;
      if (hi == last ? !(u[a] <= hi) : !(u[a] < hi)) return false;
    }
    return true;
  }

  [[nodiscard]] double trilinear(const std::int64_t i[3], const double f[3]) const noexcept {
    return interpolate([&](int dx, int dy, int dz) { return double(data_.at(i[2] + dz, i[1] + dy, i[0] + dx)); }, f);
  }

  // Component `axis` (0: x) of the gradient at cell i, fractions f: the
  // central differences of the cell's 8 voxels, interpolated trilinearly.
  [[nodiscard]] double gradient(const std::int64_t i[3], const double f[3], int axis) const noexcept {
    return interpolate([&](int dx, int dy, int dz) {
      std::int64_t hi[3] = {i[0] + dx, i[1] + dy, i[2] + dz}, lo[3] = {i[0] + dx, i[1] + dy, i[2] + dz};
      hi[axis] = std::min(hi[axis] + 1, g_.n[std::size_t(axis)] - 1);
      lo[axis] = std::max<std::int64_t>(lo[axis] - 1, 0);
      return (double(data_.at(hi[2], hi[1], hi[0])) - double(data_.at(lo[2], lo[1], lo[0]))) * 0.5;
    }, f);
  }

  // Trilinear interpolation of v(dx, dy, dz) at fractions f, in
  // reference/raycast.py's order.
  template <class V>
  [[nodiscard]] static double interpolate(V&& v, const double f[3]) noexcept {
    const double fx = f[0], fy = f[1], fz = f[2];
    const double c00 = v(0, 0, 0) * (1 - fx) + v(1, 0, 0) * fx;
    const double c10 = v(0, 1, 0) * (1 - fx) + v(1, 1, 0) * fx;
    const double c01 = v(0, 0, 1) * (1 - fx) + v(1, 0, 1) * fx;
    const double c11 = v(0, 1, 1) * (1 - fx) + v(1, 1, 1) * fx;
    const double c0 = c00 * (1 - fy) + c10 * fy;
    const double c1 = c01 * (1 - fy) + c11 * fy;
    return c0 * (1 - fz) + c1 * fz;
  }

  // Macro-cells: cell (cx, cy, cz) holds samples whose floor(u) is in
  // [lo + c*cell, lo + (c+1)*cell); their values mix voxels up to one more.
  void build_cells() {
    for (int a = 0; a < 3; ++a) {
      const std::int64_t span = std::max<std::int64_t>(e_.hi[std::size_t(a)] - e_.lo[std::size_t(a)], 1);
      cells_[std::size_t(a)] = int((span + options_.cell - 1) / options_.cell);
    }
    empty_.assign(std::size_t(cells_[0]) * std::size_t(cells_[1]) * std::size_t(cells_[2]), 0);
    if (!options_.skip_empty) return;
    for (int cz = 0; cz < cells_[2]; ++cz)
      for (int cy = 0; cy < cells_[1]; ++cy)
        for (int cx = 0; cx < cells_[0]; ++cx) {
          const std::int64_t c[3] = {cx, cy, cz};
          std::int64_t lo[3], hi[3];
          for (int a = 0; a < 3; ++a) {
            lo[a] = e_.lo[std::size_t(a)] + c[a] * options_.cell;
            hi[a] = std::min(lo[a] + options_.cell, e_.hi[std::size_t(a)]);
          }
          float vmin = std::numeric_limits<float>::infinity(), vmax = -std::numeric_limits<float>::infinity();
          for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
            for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
              for (std::int64_t x = lo[0]; x <= hi[0]; ++x) {
                const float v = data_.at(z, y, x);
                vmin = std::min(vmin, v);
                vmax = std::max(vmax, v);
              }
          // Isosurfaces: a sample's value is a convex combination of the
          // cell's voxels, rounded (relative error < 1e-15 of the largest
          // magnitude); the margin keeps a rounded-up sample from reaching
          // an iso value just above vmax in a cell called empty.
          const double margin = 1e-12 * std::max(std::abs(double(vmin)), std::abs(double(vmax)));
          const bool below = options_.iso && double(vmax) + margin < *options_.iso;
          const bool clear = scene_.tf.max_alpha(vmin, vmax) == 0.0;
          const bool empty = !options_.iso ? clear : options_.mixed ? clear && below : below;
          empty_[std::size_t((cz * cells_[1] + cy) * cells_[0] + cx)] = empty ? 1 : 0;
        }
  }

  [[nodiscard]] std::size_t cell_index(const std::int64_t i[3]) const noexcept {
    std::int64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp<std::int64_t>((i[a] - e_.lo[std::size_t(a)]) / options_.cell, 0, cells_[std::size_t(a)] - 1);
    return std::size_t((c[2] * cells_[1] + c[1]) * cells_[0] + c[0]);
  }

  [[nodiscard]] dsh::box cell_box(const std::int64_t i[3]) const noexcept {
    dsh::box b;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t c = std::clamp<std::int64_t>((i[a] - e_.lo[std::size_t(a)]) / options_.cell, 0, cells_[std::size_t(a)] - 1);
      const std::int64_t lo = e_.lo[std::size_t(a)] + c * options_.cell;
      b.lo[a] = double(lo) * g_.s[std::size_t(a)];
      b.hi[a] = double(std::min(lo + options_.cell, e_.hi[std::size_t(a)])) * g_.s[std::size_t(a)];
    }
    return b;
  }

  volume_geometry g_;
  block_extent e_;
  const block_data& data_;
  const scene& scene_;
  render_options options_;
  std::array<int, 3> cells_{1, 1, 1};
  std::vector<char> empty_;
};


// Rank me's blocks of a decomposition into n * k blocks: blocks me, me + n,
// me + 2n, ... (one block per rank for a grid of n blocks; every n-th z slab
// for interleaved slabs).
inline std::vector<block_extent> rank_blocks(const block_decomposition& d, int me, int n) {
  std::vector<block_extent> out;
  const int blocks = int(d.edges[0].size() - 1) * int(d.edges[1].size() - 1) * int(d.edges[2].size() - 1);
  for (int j = me; j < blocks; j += n) out.push_back(d.block(j));
  return out;
}

// n ranks as bx * by * bz blocks: each prime factor goes to the axis whose
// blocks are longest (world extent / blocks), so blocks stay near cubes.
inline std::array<int, 3> choose_grid(int n, const volume_geometry& g) {
  std::vector<int> primes;
  for (int p = 2, m = n; m > 1;) {
    if (m % p == 0) {
      primes.push_back(p);
      m /= p;
    } else {
      ++p;
    }
  }
  std::sort(primes.rbegin(), primes.rend());
  std::array<int, 3> b{1, 1, 1};
  for (int p : primes) {
    int best = 0;
    double longest = -1;
    for (int a = 0; a < 3; ++a) {
      const double len = double(g.n[std::size_t(a)] - 1) * g.s[std::size_t(a)] / b[std::size_t(a)];
      if (len > longest && (g.n[std::size_t(a)] - 1) >= std::int64_t(b[std::size_t(a)]) * p) {
        longest = len;
        best = a;
      }
    }
    b[std::size_t(best)] *= p;
  }
  return b;
}

// Isosurfaces: this rank's blocks' first hits, merged by depth over the
// union of their rects (one block: its image itself). For dsh-bench-zbuffer,
// which gives IceT and dsh the same one image per rank; dsh-render passes a
// rank's blocks to the compositor as several partials instead.
inline dsh::image<dsh::rgbz32f> first_hits(const std::vector<block_renderer>& renderers, const dsh::camera& cam,
                                    render_counters& counters) {
  if (renderers.size() == 1) return renderers[0].render_isosurface(cam, counters);
  std::vector<dsh::image<dsh::rgbz32f>> parts;
  dsh::rect all{};
  for (const block_renderer& r : renderers) {
    parts.push_back(r.render_isosurface(cam, counters));
    all = dsh::unite(all, parts.back().bounds());
  }
  dsh::image<dsh::rgbz32f> merged(all);  // the far pixel everywhere
  for (const dsh::image<dsh::rgbz32f>& part : parts) {
    const dsh::rect r = part.bounds();
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) merged.at(x, y) = dsh::zmin(merged.at(x, y), part.at(x, y));
  }
  return merged;
}

}  // namespace dsh_render
