// dsh-plan — plans a compositing schedule for a layout, checks it, prints its
// statistics, and writes it as JSON, as an SVG figure and as an interactive
// explorer page.
//
//   dsh-plan --layout FILE.json --method dsh-rf --tiles 8x8 [--out s.json] [--svg s.svg]
//   dsh-plan --grid 4x4x4 --volume 512,512,269 --screen 512x512 --azimuth 30 [--elevation 20] ...
//   dsh-plan ... --html explorer.html [--compare bswap]   (open the file in a browser)
//   dsh-plan ... --explain 100,80 [--explain-json p.json]  (one pixel's account)
//
// Shows: building a layout from a block grid and a camera, make_plan(),
// validate(), explain_pixel(), compute_stats(), to_json() and schedule_svg().
// Bad input is reported on one line ("dsh-plan: error: ...") with exit status 2.
#include <algorithm>
#include <charconv>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>

#include "dsh/dsh.hpp"
#include "dsh/json.hpp"
#include "dsh/scene.hpp"
#include "explorer_page.hpp"

namespace {

// The parts of text between separators, empty ones included ("1x2x" -> "1", "2", "").
std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  for (std::size_t begin = 0;;) {
    const std::size_t end = std::min(text.find(sep, begin), text.size());
    parts.push_back(text.substr(begin, end - begin));
    if (end == text.size()) return parts;
    begin = end + 1;
  }
}

// "AxB" or "AxBxC" (or "a,b,c" with sep ',') -> integers; count 0 = any
// number. Every part must be a whole decimal integer: "1x1x4x", "1xx4" and
// " 4" are errors. Throws dsh::error naming the option.
std::vector<int> parse_ints(const std::string& text, const std::string& option, std::size_t count, char sep = 'x') {
  const std::string what = count == 0 ? std::string("integers") : std::to_string(count) + " integers";
  const auto fail = [&] { throw dsh::error(-1, option, text, "expected " + what + " separated by '" + sep + "'"); };
  std::vector<int> out;
  for (const std::string& part : split(text, sep)) {
    int v = 0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (part.empty() || ec != std::errc() || end != part.data() + part.size()) fail();
    out.push_back(v);
  }
  if (count != 0 && out.size() != count) fail();
  return out;
}

std::vector<double> parse_numbers(const std::string& text, const std::string& option, std::size_t count) {
  std::vector<double> out;
  for (const std::string& part : split(text, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      throw dsh::error(-1, option, text, "expected numbers separated by ','");
    }
  }
  if (out.size() != count)
    throw dsh::error(-1, option, text, "expected " + std::to_string(count) + " numbers separated by ','");
  return out;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw dsh::error(-1, "file", path, "cannot open for writing");
  f << text;
  if (!f) throw dsh::error(-1, "file", path, "write failed");
}

// The explorer page with the layout and schedules in it. The JSON sits in a
// <script> element, so "</" is written "<\/" (the same JSON) to keep the
// element from ending early.
std::string explorer_html(const dsh::layout& l, const std::vector<dsh::schedule>& schedules) {
  nlohmann::json data;
  data["layout"] = dsh::to_json(l);
  data["schedules"] = nlohmann::json::array();
  for (const dsh::schedule& s : schedules) data["schedules"].push_back(dsh::to_json(s));
  std::string text = data.dump();
  for (std::size_t at = 0; (at = text.find("</", at)) != std::string::npos; at += 3) text.replace(at, 2, "<\\/");
  std::string page = explorer_page;
  const std::string slot = "/*@DSH_DATA@*/";
  page.replace(page.find(slot), slot.size(), text);
  return page;
}

std::string summary_line(const char* what, const dsh::summary& s) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "  %-22s max %10.0f   mean %12.1f\n", what, s.max, s.mean);
  return buf;
}

int run(int argc, char** argv) {
  CLI::App app{"dsh-plan: plan, check and draw a sort-last compositing schedule"};
  std::string layout_file, grid, volume = "1,1,1", screen = "512x512", method_name = "dsh-rf", tiles = "1x1", k_text;
  std::string out_file, svg_file, layout_out, html_file, compare_name, explain_text, explain_json;
  double azimuth = 0, elevation = 0, zoom = 1, fov = 30;
  bool perspective = false;
  bool unordered = false;
  int print_tasks = 40;
  app.add_option("--layout", layout_file, "layout JSON file");
  app.add_option("--grid", grid, "make the layout from a BXxBYxBZ block grid instead");
  app.add_option("--volume", volume, "volume box extents X,Y,Z for --grid")->capture_default_str();
  app.add_option("--screen", screen, "screen WxH for --grid")->capture_default_str();
  app.add_option("--azimuth", azimuth, "camera azimuth about the z axis in degrees (--grid)");
  app.add_option("--elevation", elevation, "camera elevation in degrees (--grid)");
  app.add_option("--zoom", zoom, "camera zoom (--grid)");
  app.add_flag("--perspective", perspective, "perspective camera instead of orthographic (--grid)");
  app.add_option("--fov", fov, "perspective vertical field of view in degrees");
  app.add_option("--method", method_name, "dsh-rf, dsh-sf, bswap, radixk, direct or tree")->capture_default_str();
  app.add_option("--tiles", tiles, "tile grid TXxTY (dsh-rf, dsh-sf, direct)")->capture_default_str();
  app.add_option("--k", k_text, "radix-k factors, e.g. 4,4,4 (default: n factored into factors <= 8)");
  app.add_option("--out", out_file, "write the schedule (with statistics) as JSON");
  app.add_option("--svg", svg_file, "write an SVG figure of the layout and every stage");
  app.add_option("--layout-out", layout_out, "write the layout used as JSON");
  app.add_option("--html", html_file, "write an interactive explorer page (one self-contained HTML file)");
  app.add_option("--compare", compare_name, "plan a second method too: its statistics, beside the first in --html");
  app.add_option("--explain", explain_text, "X,Y: print what the schedule does to pixel (X, Y), step by step");
  app.add_option("--explain-json", explain_json, "write --explain's account as JSON");
  app.add_flag("--unordered", unordered,
               "plan for a commutative operator (the z-buffer): an unordered schedule; DSH pairs any ranks of a tile");
  app.add_option("--print-tasks", print_tasks, "print at most this many tasks (-1: all)")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "dsh-plan: error: " << e.what() << " (see --help)\n";
    return 2;
  }

  if (layout_file.empty() == grid.empty())
    throw dsh::error(-1, "--layout/--grid", "", "give exactly one of --layout FILE or --grid BXxBYxBZ");
  dsh::layout l;
  if (!layout_file.empty()) {
    l = dsh::read_layout(layout_file);
  } else {
    const auto g = parse_ints(grid, "--grid", 3);
    // One rank per block, and ranks are ints: the product must not wrap.
    const std::int64_t blocks = std::int64_t(g[0]) * g[1] * g[2];
    if (g[0] > 0 && g[1] > 0 && g[2] > 0 && blocks > INT_MAX)
      throw dsh::error(-1, "--grid", grid, std::to_string(blocks) + " blocks; at most " + std::to_string(INT_MAX) + " (one rank each)");
    const auto v = parse_numbers(volume, "--volume", 3);
    const auto s = parse_ints(screen, "--screen", 2);
    const dsh::box b{{0, 0, 0}, {v[0], v[1], v[2]}};
    dsh::orbit o;
    o.azimuth_deg = azimuth;
    o.elevation_deg = elevation;
    o.zoom = zoom;
    o.kind = perspective ? dsh::projection::perspective : dsh::projection::orthographic;
    o.fov_deg = fov;
    l = dsh::block_layout(dsh::uniform_grid(b, g[0], g[1], g[2]), dsh::orbit_camera(b.lo, b.hi, s[0], s[1], o));
  }
  const dsh::strategy& m = dsh::find_strategy(method_name, "--method");
  const auto t = parse_ints(tiles, "--tiles", 2);
  dsh::plan_options po;
  po.tile_columns = t[0];
  po.tile_rows = t[1];
  if (!k_text.empty())
    po.k = parse_ints(k_text, "--k", 0, ',');
  if (!m.tiled) po.tile_columns = po.tile_rows = 1;
  po.ordered = !unordered;
  if (unordered && !html_file.empty())
    throw dsh::error(-1, "--html", html_file, "the explorer page follows the ordered rule only; drop --unordered or --html");

  const dsh::schedule s = dsh::make_plan(m, l, po);
  dsh::validate(l, s);  // a planner bug would stop here, never print a wrong schedule
  const dsh::schedule_stats st = dsh::compute_stats(s);
  std::vector<dsh::schedule> schedules{s};
  if (!compare_name.empty()) {
    const dsh::strategy& c = dsh::find_strategy(compare_name, "--compare");
    dsh::plan_options co = po;
    co.tile_columns = c.tiled ? t[0] : 1;
    co.tile_rows = c.tiled ? t[1] : 1;
    schedules.push_back(dsh::make_plan(c, l, co));
    dsh::validate(l, schedules.back());
  }
  int explain_x = -1, explain_y = -1;
  if (!explain_text.empty()) {
    const auto p = parse_ints(explain_text, "--explain", 2, ',');
    if (p[0] < 0 || p[1] < 0 || p[0] >= l.width || p[1] >= l.height)
      throw dsh::error(-1, "--explain", explain_text,
                       "pixel outside the " + std::to_string(l.width) + "x" + std::to_string(l.height) + " screen");
    explain_x = p[0];
    explain_y = p[1];
  } else if (!explain_json.empty()) {
    throw dsh::error(-1, "--explain-json", explain_json, "needs --explain X,Y");
  }

  std::ostringstream o;
  o << "dsh-plan: " << m.name << ", " << l.size() << " ranks, " << l.width << "x" << l.height << " screen, "
    << s.tile_columns << "x" << s.tile_rows << " tiles";
  if (!m.tiled && !s.parameters.empty()) o << ", " << s.parameters;  // tiled: the tiles are printed already
  o << "\nschedule valid: every pixel's owner holds all contributions, "
    << (s.ordered ? "in visibility order" : "in any order (unordered, for the z-buffer)") << ", each once\n";
  o << "  stages                 " << st.stages << " (most in one tile: " << st.max_tile_stages << ")\n";
  o << "  tasks                  " << st.tasks << "\n";
  o << "  messages               " << st.messages << "\n";
  o << "  pixels sent (total)    " << st.total_pixels << "\n";
  o << summary_line("pixels sent per rank", st.pixels_sent_summary);
  o << summary_line("pixels recv per rank", st.pixels_received_summary);
  o << summary_line("messages sent per rank", st.messages_sent_summary);
  o << summary_line("messages recv per rank", st.messages_received_summary);
  o << "  per stage:   stage  tasks    pixels\n";
  for (int stage = 0; stage < st.stages; ++stage) {
    std::int64_t n = 0, px = 0;
    for (const dsh::task& task : s.tasks)
      if (task.stage == stage) {
        ++n;
        px += task.region.area();
      }
    char buf[96];
    std::snprintf(buf, sizeof buf, "  %16d %6lld %9lld\n", stage, static_cast<long long>(n), static_cast<long long>(px));
    o << buf;
  }
  const std::size_t shown = print_tasks < 0 ? s.tasks.size() : std::min(s.tasks.size(), std::size_t(print_tasks));
  o << "tasks (" << shown << " of " << s.tasks.size() << "): tile stage src -> dst rect [in front?]\n";
  for (std::size_t i = 0; i < shown; ++i) {
    const dsh::task& task = s.tasks[i];
    o << "  " << task.tile << ' ' << task.stage << ' ' << task.src << " -> " << task.dst << ' ' << task.region
      << (task.src_in_front ? " front\n" : " back\n");
  }
  for (std::size_t i = 1; i < schedules.size(); ++i) {
    const dsh::schedule_stats cs = dsh::compute_stats(schedules[i]);
    o << "compare: " << schedules[i].method << " (" << schedules[i].tile_columns << "x" << schedules[i].tile_rows
      << " tiles" << (schedules[i].parameters.empty() || schedules[i].tile_columns * schedules[i].tile_rows > 1 ? "" : ", " + schedules[i].parameters)
      << "), valid: " << cs.stages << " stages, " << cs.messages << " messages, " << cs.total_pixels
      << " pixels sent, busiest rank receives " << static_cast<long long>(cs.pixels_received_summary.max) << " pixels (this: "
      << static_cast<long long>(st.pixels_received_summary.max) << ")\n";
  }
  nlohmann::json explained = nlohmann::json::array();
  if (explain_x >= 0)
    for (const dsh::schedule& e : schedules) {
      const dsh::pixel_explanation px = dsh::explain_pixel(l, e, explain_x, explain_y);
      o << e.method << ", " << dsh::to_text(px);
      nlohmann::json j = dsh::to_json(px);
      j["method"] = e.method;
      explained.push_back(std::move(j));
    }
  std::cout << o.str();
  if (!explain_json.empty()) {
    write_file(explain_json, explained.dump(1) + "\n");
    std::cout << "wrote " << explain_json << "\n";
  }
  if (!html_file.empty()) {
    write_file(html_file, explorer_html(l, schedules));
    std::cout << "wrote " << html_file << "\n";
  }
  if (!out_file.empty()) {
    write_file(out_file, dsh::to_json(s).dump(1) + "\n");
    std::cout << "wrote " << out_file << "\n";
  }
  if (!layout_out.empty()) {
    write_file(layout_out, dsh::to_json(l).dump(1) + "\n");
    std::cout << "wrote " << layout_out << "\n";
  }
  if (!svg_file.empty()) {
    write_file(svg_file, dsh::schedule_svg(l, s));
    std::cout << "wrote " << svg_file << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const dsh::error& e) {
    std::cerr << "dsh-plan: error: " << e.what() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "dsh-plan: error: " << e.what() << "\n";
  }
  return 2;
}
