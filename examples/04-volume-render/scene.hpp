// scene.hpp — the scene description dsh-render and reference/raycast.py share.
//
// {
//   "image": [W, H],
//   "camera": {"projection": "orthographic" | "perspective", "azimuth": deg, "elevation": deg,
//              "zoom": 1.0, "fov": deg},
//   "transfer_function": {"range": [lo, hi], "points": [[x, r, g, b, a], ...]},
//   "step": 0.5,                      // sample spacing in units of the smallest voxel spacing
//   "background": [r, g, b],          // for the 8-bit picture only
//   "spacing": {"x": .., "y": .., "z": ..},  // optional; else the file's (NIfTI) or 1
//   "isosurface": {"value": v, "colour": [r, g, b]},  // optional; dsh-render --mode isosurface
//   "shading": false                  // volumes: light each sample (raycast.hpp); isosurfaces always are
// }
// Transfer function: x = (value - lo) / (hi - lo); (r, g, b, a) piecewise
// linear over the points (x ascending), clamped outside; a is the opacity of
// one step of one voxel, corrected for the sample step as 1 - (1 - a)^step.
#pragma once

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dsh/scene/camera.hpp"
#include "dsh/json.hpp"
#include "volume_io.hpp"

namespace dsh_render {

struct transfer_function {
  double lo = 0, hi = 1;
  std::vector<std::array<double, 5>> points;  // x, r, g, b, a

  // (r, g, b, a) at normalized x, piecewise linear, clamped.
  [[nodiscard]] std::array<double, 4> at_x(double x) const noexcept {
    const auto& first = points.front();
    const auto& last = points.back();
    if (!(x > first[0])) return {first[1], first[2], first[3], first[4]};
    if (!(x < last[0])) return {last[1], last[2], last[3], last[4]};
    std::size_t j = 1;
    while (points[j][0] <= x) ++j;  // points[j-1].x <= x < points[j].x
    const auto& a = points[j - 1];
    const auto& b = points[j];
    const double w = (x - a[0]) / (b[0] - a[0]);
    return {a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3]), a[4] + w * (b[4] - a[4])};
  }
  [[nodiscard]] double normalize(double value) const noexcept { return (value - lo) / (hi - lo); }

  // The largest opacity over values in [vmin, vmax] (a linear function's
  // maximum is at an end or at a control point).
  [[nodiscard]] double max_alpha(double vmin, double vmax) const noexcept {
    const double x0 = normalize(vmin), x1 = normalize(vmax);
    double m = std::max(at_x(x0)[3], at_x(x1)[3]);
    for (const auto& p : points)
      if (p[0] > x0 && p[0] < x1) m = std::max(m, p[4]);
    return m;
  }
};

// The opaque surface value >= `value` (first hit on the global sample grid,
// raycast.hpp), drawn in `colour` with Lambert shading (raycast.hpp). The
// value may come from the command line (--iso) instead.
struct isosurface_spec {
  std::optional<double> value;
  std::array<double, 3> colour{0.9, 0.9, 0.9};
};

struct scene {
  int width = 0, height = 0;
  dsh::orbit camera;
  transfer_function tf;
  double step = 0.5;
  std::array<double, 3> background{0, 0, 0};
  std::optional<spacing3> spacing;
  isosurface_spec isosurface;
  bool shading = false;
};

namespace detail {
inline double number(const nlohmann::json& j, const char* key, double fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) throw dsh::parse_error(-1, where + "." + key, dsh::detail::shown(j[key]), "expected a number");
  return j[key].get<double>();
}

// A JSON integer in [1, INT_MAX], read without wrapping (2^32 + 64 is not 64).
inline bool positive_int(const nlohmann::json& v) {
  if (v.is_number_unsigned()) return v.get<std::uint64_t>() >= 1 && v.get<std::uint64_t>() <= std::uint64_t(INT_MAX);
  return v.is_number_integer() && v.get<std::int64_t>() >= 1 && v.get<std::int64_t>() <= INT_MAX;
}
}  // namespace detail

inline scene parse_scene(const nlohmann::json& j, const std::string& source = "scene") {
  scene s;
  auto bad = [&](const std::string& field, const nlohmann::json& v, const std::string& why) {
    throw dsh::parse_error(-1, source + ": " + field, dsh::detail::shown(v), why);
  };
  if (!j.is_object()) bad("scene", j, "expected a JSON object");
  for (const char* key : {"image", "camera", "transfer_function"})
    if (!j.contains(key)) throw dsh::parse_error(-1, source + ": " + key, "", "missing");
  const auto& img = j["image"];
  if (!img.is_array() || img.size() != 2 || !detail::positive_int(img[0]) || !detail::positive_int(img[1]))
    bad("image", img, "expected [W, H] with integers from 1 to " + std::to_string(INT_MAX));
  s.width = img[0].get<int>();
  s.height = img[1].get<int>();
  const auto& cam = j["camera"];
  if (!cam.is_object()) bad("camera", cam, "expected an object");
  if (cam.contains("projection") && !cam["projection"].is_string())
    bad("camera.projection", cam["projection"], "expected \"orthographic\" or \"perspective\"");
  const std::string projection = cam.value("projection", std::string("orthographic"));
  if (projection != "orthographic" && projection != "perspective")
    bad("camera.projection", cam["projection"], "expected \"orthographic\" or \"perspective\"");
  s.camera.kind = projection == "perspective" ? dsh::projection::perspective : dsh::projection::orthographic;
  s.camera.azimuth_deg = detail::number(cam, "azimuth", 0, source + ": camera");
  s.camera.elevation_deg = detail::number(cam, "elevation", 0, source + ": camera");
  s.camera.zoom = detail::number(cam, "zoom", 1, source + ": camera");
  s.camera.fov_deg = detail::number(cam, "fov", 30, source + ": camera");
  const auto& tf = j["transfer_function"];
  if (!tf.is_object() || !tf.contains("range") || !tf.contains("points")) bad("transfer_function", tf, "expected {\"range\", \"points\"}");
  if (!tf["range"].is_array() || tf["range"].size() != 2 || !tf["range"][0].is_number() || !tf["range"][1].is_number())
    bad("transfer_function.range", tf["range"], "expected [lo, hi]");
  s.tf.lo = tf["range"][0].get<double>();
  s.tf.hi = tf["range"][1].get<double>();
  if (!(s.tf.hi > s.tf.lo)) bad("transfer_function.range", tf["range"], "hi must be greater than lo");
  if (!tf["points"].is_array() || tf["points"].empty()) bad("transfer_function.points", tf["points"], "expected [[x, r, g, b, a], ...]");
  for (std::size_t i = 0; i < tf["points"].size(); ++i) {
    const auto& p = tf["points"][i];
    const std::string field = "transfer_function.points[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() != 5) bad(field, p, "expected [x, r, g, b, a]");
    std::array<double, 5> v{};
    for (std::size_t c = 0; c < 5; ++c) {
      if (!p[c].is_number()) bad(field, p, "expected numbers");
      v[c] = p[c].get<double>();
    }
    if (!s.tf.points.empty() && v[0] < s.tf.points.back()[0]) bad(field, p, "x must be ascending");
    for (std::size_t c = 1; c < 5; ++c)
      if (!(v[c] >= 0 && v[c] <= 1)) bad(field, p, "colour and opacity must be in [0, 1]");
    s.tf.points.push_back(v);
  }
  s.step = detail::number(j, "step", 0.5, source);
  if (!(s.step > 0)) bad("step", j["step"], "must be > 0");
  if (j.contains("background")) {
    const auto& b = j["background"];
    if (!b.is_array() || b.size() != 3 || !b[0].is_number() || !b[1].is_number() || !b[2].is_number())
      bad("background", b, "expected [r, g, b] (numbers)");
    for (std::size_t c = 0; c < 3; ++c) s.background[c] = b[c].get<double>();
  }
  if (j.contains("spacing")) {
    const auto& sp = j["spacing"];
    if (!sp.is_object()) bad("spacing", sp, "expected {\"x\": .., \"y\": .., \"z\": ..}");
    spacing3 v;
    v.x = detail::number(sp, "x", 1, source + ": spacing");
    v.y = detail::number(sp, "y", 1, source + ": spacing");
    v.z = detail::number(sp, "z", 1, source + ": spacing");
    if (!(v.x > 0 && v.y > 0 && v.z > 0)) bad("spacing", sp, "must be positive");
    s.spacing = v;
  }
  if (j.contains("shading")) {
    if (!j["shading"].is_boolean()) bad("shading", j["shading"], "expected true or false");
    s.shading = j["shading"].get<bool>();
  }
  if (j.contains("isosurface")) {
    const auto& iso = j["isosurface"];
    if (!iso.is_object()) bad("isosurface", iso, "expected {\"value\": v, \"colour\": [r, g, b]}");
    if (iso.contains("value")) {
      if (!iso["value"].is_number() || !std::isfinite(iso["value"].get<double>()))
        bad("isosurface.value", iso["value"], "expected a finite number");
      s.isosurface.value = iso["value"].get<double>();
    }
    if (iso.contains("colour")) {
      const auto& c = iso["colour"];
      if (!c.is_array() || c.size() != 3) bad("isosurface.colour", c, "expected [r, g, b] in [0, 1]");
      for (std::size_t k = 0; k < 3; ++k) {
        if (!c[k].is_number() || !(c[k].get<double>() >= 0 && c[k].get<double>() <= 1))
          bad("isosurface.colour", c, "expected [r, g, b] in [0, 1]");
        s.isosurface.colour[k] = c[k].get<double>();
      }
    }
  }
  return s;
}

inline scene read_scene(const std::string& path) { return parse_scene(dsh::read_json_file(path), path); }

}  // namespace dsh_render
