// dsh/svg.hpp — draws a layout and its schedule as an SVG figure for teaching.
//
// Panels, left to right and top to bottom: the layout (tiles, each rank's
// rect coloured by visibility position, front = red ... back = blue), one
// panel per stage (each transfer's region filled in the sender's colour with
// an arrow to the receiver), and the final ownership of the screen.
// Labels (rank numbers, "src→dst") are drawn only where they fit: inside
// their rect, and clear of every label already in the panel, so a 1024-rank
// stage stays legible (its heading gives the counts; dsh-plan --html is the
// interactive view). Text width is estimated as 0.6 em per character.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/stats.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

struct svg_options {
  double panel_width = 320;  // pixels per panel (the screen is scaled to fit)
  int columns = 4;           // panels per row
  int max_stage_panels = 64; // later stages are summarised in one line
  bool labels = true;        // rank numbers on rects and transfers
};

namespace detail {
inline std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}
inline std::string colour(int position, int n) {
  const double hue = n > 1 ? 240.0 * double(position) / double(n - 1) : 0.0;
  return "hsl(" + fmt(hue) + ",75%,48%)";
}
}  // namespace detail

[[nodiscard]] inline std::string schedule_svg(const layout& l, const schedule& s, const svg_options& o = {}) {
  const int n = l.size();
  const tiling tiles(l.width, l.height, s.tile_columns, s.tile_rows);
  const int stages = s.stage_count();
  const int stage_panels = std::min(stages, o.max_stage_panels);
  const int panels = 2 + stage_panels;
  const int columns = std::max(1, std::min(o.columns, panels));
  const int rows = (panels + columns - 1) / columns;
  const double scale = o.panel_width / double(std::max(l.width, l.height));
  const double pw = l.width * scale, ph = l.height * scale;
  const double title = 34, gap = 16;
  const double cell_w = pw + gap, cell_h = ph + title + gap;
  const double total_w = columns * cell_w + gap, total_h = rows * cell_h + gap + 30;
  const schedule_stats st = compute_stats(s);

  std::string out;
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + detail::fmt(total_w) + "\" height=\"" +
         detail::fmt(total_h) + "\" viewBox=\"0 0 " + detail::fmt(total_w) + " " + detail::fmt(total_h) +
         "\" font-family=\"sans-serif\">\n";
  out += "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"6\" "
         "markerHeight=\"6\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\" fill=\"#222\"/></marker></defs>\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  out += "<text x=\"" + detail::fmt(gap) + "\" y=\"22\" font-size=\"15\" font-weight=\"bold\">" +
         s.method + ": n = " + std::to_string(n) + ", " + std::to_string(l.width) + "x" +
         std::to_string(l.height) + " screen, " + std::to_string(s.tile_columns) + "x" + std::to_string(s.tile_rows) +
         " tiles, " + std::to_string(stages) + " stages, " + std::to_string(st.messages) + " messages, " +
         std::to_string(st.total_pixels) + " pixels sent</text>\n";

  auto rect_el = [&](double ox, double oy, const rect& r, const std::string& fill, const std::string& stroke,
                     double opacity, double stroke_width) {
    return "<rect x=\"" + detail::fmt(ox + r.x0 * scale) + "\" y=\"" + detail::fmt(oy + r.y0 * scale) + "\" width=\"" +
           detail::fmt(r.width() * scale) + "\" height=\"" + detail::fmt(r.height() * scale) + "\" fill=\"" + fill +
           "\" fill-opacity=\"" + detail::fmt(opacity) + "\" stroke=\"" + stroke + "\" stroke-width=\"" +
           detail::fmt(stroke_width) + "\"/>\n";
  };
  auto text_el = [&](double x, double y, const std::string& t, double size, const std::string& extra = "") {
    return "<text x=\"" + detail::fmt(x) + "\" y=\"" + detail::fmt(y) + "\" font-size=\"" + detail::fmt(size) +
           "\" text-anchor=\"middle\" dominant-baseline=\"central\"" + extra + ">" + t + "</text>\n";
  };
  // The labels placed in the current panel, as boxes [x0, y0, x1, y1].
  std::vector<std::array<double, 4>> placed;
  // Draws label t (`chars` characters wide) centred in rect r, if it fits
  // there and overlaps no label placed before it in the panel.
  auto label_in = [&](double ox, double oy, const rect& r, const std::string& t, int chars, double size,
                      const std::string& extra = "") {
    const double w = 0.6 * size * chars + 1, h = size + 1;
    if (w > r.width() * scale || h > r.height() * scale) return;
    const double cx = ox + 0.5 * (r.x0 + r.x1) * scale, cy = oy + 0.5 * (r.y0 + r.y1) * scale;
    const std::array<double, 4> b{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2};
    for (const auto& p : placed)
      if (b[0] < p[2] && p[0] < b[2] && b[1] < p[3] && p[1] < b[3]) return;
    placed.push_back(b);
    out += text_el(cx, cy, t, size, extra);
  };
  auto panel = [&](int index, const std::string& heading, auto&& body) {
    const double ox = gap + (index % columns) * cell_w;
    const double oy = 30 + gap + (index / columns) * cell_h + title;
    out += "<g>\n<text x=\"" + detail::fmt(ox) + "\" y=\"" + detail::fmt(oy - 10) + "\" font-size=\"12\">" + heading +
           "</text>\n";
    placed.clear();
    out += rect_el(ox, oy, l.screen(), "#f7f7f7", "#444", 1.0, 1.0);
    for (int d = 0; d < tiles.count(); ++d) out += rect_el(ox, oy, tiles.tile(d), "none", "#bbb", 0.0, 0.5);
    body(ox, oy);
    out += "</g>\n";
  };
  auto centre = [&](double ox, double oy, const rect& r) {
    return std::pair<double, double>{ox + 0.5 * (r.x0 + r.x1) * scale, oy + 0.5 * (r.y0 + r.y1) * scale};
  };

  panel(0, "layout: rank rects (front = red, back = blue)", [&](double ox, double oy) {
    const std::vector<int> ranks = front_to_back(l);
    for (int k = n - 1; k >= 0; --k) {
      const int q = ranks[std::size_t(k)];
      const rect& r = l.rects[std::size_t(q)];
      if (r.empty()) continue;
      out += rect_el(ox, oy, r, detail::colour(k, n), detail::colour(k, n), 0.12, 1.2);
      if (o.labels) {
        const std::string t = std::to_string(q);
        label_in(ox, oy, r, t, int(t.size()), 9, " fill=\"" + detail::colour(k, n) + "\"");
      }
    }
  });

  for (int stage = 0; stage < stage_panels; ++stage) {
    std::int64_t pixels = 0;
    int count = 0;
    for (const task& t : s.tasks)
      if (t.stage == stage) {
        pixels += t.region.area();
        ++count;
      }
    panel(1 + stage, "stage " + std::to_string(stage) + ": " + std::to_string(count) + " transfers, " +
                         std::to_string(pixels) + " pixels",
          [&](double ox, double oy) {
            for (const task& t : s.tasks) {
              if (t.stage != stage) continue;
              const int k = l.order[std::size_t(t.src)];
              out += rect_el(ox, oy, t.region, detail::colour(k, n), detail::colour(k, n), 0.35, 0.8);
              const rect target_area = intersect(l.rects[std::size_t(t.dst)], tiles.tile(t.tile));
              const auto [x0, y0] = centre(ox, oy, t.region);
              auto [x1, y1] = centre(ox, oy, target_area.empty() ? tiles.tile(t.tile) : target_area);
              if (std::abs(x1 - x0) + std::abs(y1 - y0) < 4) {
                x1 += 6;
                y1 += 6;
              }
              out += "<line x1=\"" + detail::fmt(x0) + "\" y1=\"" + detail::fmt(y0) + "\" x2=\"" + detail::fmt(x1) +
                     "\" y2=\"" + detail::fmt(y1) + "\" stroke=\"#222\" stroke-width=\"0.8\" marker-end=\"url(#arrow)\"/>\n";
              if (o.labels) {
                const std::string a = std::to_string(t.src), b = std::to_string(t.dst);
                label_in(ox, oy, t.region, a + "&#8594;" + b, int(a.size() + 1 + b.size()), 7);
              }
            }
          });
  }
  panel(1 + stage_panels, "final owners" + std::string(stages > stage_panels ? " (" + std::to_string(stages - stage_panels) + " stages not drawn)" : ""),
        [&](double ox, double oy) {
          for (const owner_region& ow : s.owners) {
            const int k = l.order[std::size_t(ow.owner)];
            out += rect_el(ox, oy, ow.region, detail::colour(k, n), "#444", 0.45, 0.5);
            if (o.labels) {
              const std::string t = std::to_string(ow.owner);
              label_in(ox, oy, ow.region, t, int(t.size()), 8);
            }
          }
        });
  out += "</svg>\n";
  return out;
}

}  // namespace dsh
