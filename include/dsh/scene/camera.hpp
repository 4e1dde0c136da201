// dsh/scene/camera.hpp — orthographic and perspective cameras, and the orbit
// camera used by examples, benchmarks and the renderer. Part of dsh::scene
// (target dsh::scene), the one component that needs GLM.
//
// Conventions (the NumPy oracle in reference/ implements the same formulas):
//  * World space is right-handed; a volume's body axis is world z.
//  * Screen pixel (x, y) has its centre at (x + 0.5, y + 0.5); x grows right,
//    y grows down. ndc_x = 2 px / W - 1, ndc_y = 1 - 2 py / H.
//  * Orthographic ray: origin = eye + ndc_x hw right + ndc_y hh up, direction = forward.
//    Perspective ray: origin = eye, direction = normalize(forward + ndc_x hw right + ndc_y hh up),
//    with hw, hh the half extents (world units for orthographic, tangents for perspective).
//  * The arithmetic is written out (explicit operation order, normalize as a
//    division by sqrt of the sum of squares, no fused multiply-add) so that
//    reference/raycast.py computes bit-identical rays in NumPy: sample
//    positions, and so which block owns a sample, then agree exactly.
#pragma once

#include <cmath>
#include <numbers>
#include <optional>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "dsh/error.hpp"

namespace dsh {

namespace detail {
// v / |v| with |v| = sqrt((x*x + y*y) + z*z), component by component.
[[nodiscard]] inline glm::dvec3 unit(const glm::dvec3& v) noexcept {
  const double length = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  return {v.x / length, v.y / length, v.z / length};
}
// a x b, the products paired as written.
[[nodiscard]] inline glm::dvec3 cross(const glm::dvec3& a, const glm::dvec3& b) noexcept {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
}  // namespace detail

enum class projection { orthographic, perspective };

struct ray {
  glm::dvec3 origin{0.0};
  glm::dvec3 direction{0.0, 0.0, 1.0};  // unit length
};

struct camera {
  projection kind = projection::orthographic;
  int width = 1;   // screen size in pixels
  int height = 1;
  glm::dvec3 eye{0.0};
  glm::dvec3 forward{0.0, 0.0, -1.0};  // unit viewing direction
  glm::dvec3 right{1.0, 0.0, 0.0};     // unit, screen x
  glm::dvec3 up{0.0, 1.0, 0.0};        // unit, screen -y
  double half_width = 1;   // orthographic: world units; perspective: tan of the half angle
  double half_height = 1;

  // The ray through continuous screen position (px, py); pixel centres are at +0.5.
  [[nodiscard]] ray ray_through(double px, double py) const noexcept {
    const double nx = 2.0 * px / width - 1.0;
    const double ny = 1.0 - 2.0 * py / height;
    const double sx = nx * half_width, sy = ny * half_height;
    if (kind == projection::orthographic)
      return {{eye.x + sx * right.x + sy * up.x, eye.y + sx * right.y + sy * up.y, eye.z + sx * right.z + sy * up.z},
              forward};
    return {eye, detail::unit({forward.x + sx * right.x + sy * up.x, forward.y + sx * right.y + sy * up.y,
                               forward.z + sx * right.z + sy * up.z})};
  }

  // Continuous screen position of world point p, or nothing when p is not in
  // front of a perspective camera's eye.
  [[nodiscard]] std::optional<glm::dvec2> project(const glm::dvec3& p) const noexcept {
    const glm::dvec3 q = p - eye;
    double sx = glm::dot(q, right) / half_width;
    double sy = glm::dot(q, up) / half_height;
    if (kind == projection::perspective) {
      const double z = glm::dot(q, forward);
      if (!(z > 1e-12)) return std::nullopt;
      sx /= z;
      sy /= z;
    }
    return glm::dvec2((sx + 1.0) * 0.5 * width, (1.0 - sy) * 0.5 * height);
  }

  // GLM matrices for renderers that want them (same camera; OpenGL clip space).
  [[nodiscard]] glm::dmat4 view_matrix() const { return glm::lookAt(eye, eye + forward, up); }
  [[nodiscard]] glm::dmat4 projection_matrix(double near_plane, double far_plane) const {
    if (kind == projection::orthographic)
      return glm::ortho(-half_width, half_width, -half_height, half_height, near_plane, far_plane);
    return glm::perspective(2.0 * std::atan(half_height), half_width / half_height, near_plane, far_plane);
  }
};

// A camera on a sphere around a box's centre. Azimuth turns about world z
// (the body axis), elevation lifts towards +z; azimuth 0, elevation 0 looks
// along +y with z up and x to the right.
struct orbit {
  double azimuth_deg = 0;
  double elevation_deg = 0;
  double zoom = 1;          // magnification: 1 fits the box's bounding sphere to the screen height
  projection kind = projection::orthographic;
  double fov_deg = 30;      // perspective: vertical field of view at zoom 1
};

// With c the box centre and r the radius of its bounding sphere:
//   d = (sin az cos el, -cos az cos el, sin el)        (centre -> eye)
//   forward = -d, up = (-sin az sin el, cos az sin el, cos el), right = forward x up
//   orthographic: eye = c + 2r d, hh = r / zoom;  perspective: eye = c + d r / sin(fov/2), hh = tan(fov/2) / zoom
//   hw = hh * width / height.
[[nodiscard]] inline camera orbit_camera(const glm::dvec3& box_min, const glm::dvec3& box_max, int width,
                                         int height, const orbit& o) {
  if (width < 1 || height < 1)
    throw error(-1, "screen", std::to_string(width) + "x" + std::to_string(height), "screen must be at least 1x1");
  if (!(o.zoom > 0) || !std::isfinite(o.zoom)) throw error(-1, "zoom", detail::to_text(o.zoom), "must be > 0");
  if (o.kind == projection::perspective && !(o.fov_deg > 0 && o.fov_deg < 180))
    throw error(-1, "fov", detail::to_text(o.fov_deg), "perspective field of view must be in (0, 180) degrees");
  if (!(box_max.x > box_min.x && box_max.y > box_min.y && box_max.z > box_min.z))
    throw error(-1, "volume box", "", "box must have positive extent on every axis");
  constexpr double deg = std::numbers::pi / 180.0;
  const double az = o.azimuth_deg * deg;
  const double el = o.elevation_deg * deg;
  const glm::dvec3 c(0.5 * (box_min.x + box_max.x), 0.5 * (box_min.y + box_max.y), 0.5 * (box_min.z + box_max.z));
  const glm::dvec3 e(box_max.x - box_min.x, box_max.y - box_min.y, box_max.z - box_min.z);
  const double r = 0.5 * std::sqrt(e.x * e.x + e.y * e.y + e.z * e.z);
  const glm::dvec3 d(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
  camera cam;
  cam.kind = o.kind;
  cam.width = width;
  cam.height = height;
  cam.forward = glm::dvec3(-d.x, -d.y, -d.z);
  cam.up = glm::dvec3(-(std::sin(az) * std::sin(el)), std::cos(az) * std::sin(el), std::cos(el));
  cam.right = detail::unit(detail::cross(cam.forward, cam.up));
  const double aspect = double(width) / double(height);
  if (o.kind == projection::orthographic) {
    const double distance = 2.0 * r;
    cam.eye = glm::dvec3(c.x + distance * d.x, c.y + distance * d.y, c.z + distance * d.z);
    cam.half_height = r / o.zoom;
  } else {
    const double half = 0.5 * o.fov_deg * deg;
    const double distance = r / std::sin(half);
    cam.eye = glm::dvec3(c.x + distance * d.x, c.y + distance * d.y, c.z + distance * d.z);
    cam.half_height = std::tan(half) / o.zoom;
  }
  cam.half_width = cam.half_height * aspect;
  return cam;
}

}  // namespace dsh
