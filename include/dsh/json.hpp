// dsh/json.hpp — layouts, schedules and statistics as JSON (nlohmann/json).
//
// Target dsh::json (the only pure header that needs a third-party library).
// Layout:   {"screen":[W,H],"ranks":[{"rect":[x0,y0,x1,y1] | null,"order":k}, ...]}
//           rank id = array index, rect half-open, null = empty. Optional tight
//           rects: "tight_tiles":[tx,ty] and per rank "tile_rects":[{"tile":d,"rect":[...]}, ...].
// Schedule: {"method":..., "parameters":"k=8,8", "ranks":n, "screen":[W,H], "tiles":[tx,ty],
//           "tasks":[{"tile":d,"stage":s,"src":i,"dst":j,"rect":[...],"src_in_front":b}, ...],
//           "owners":[{"rect":[...],"owner":j}, ...], "stats":{...}}
// Malformed input throws dsh::parse_error naming the field and the value.
#pragma once

#include <climits>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/stats.hpp"

namespace dsh {

namespace detail {

inline std::string shown(const nlohmann::json& j) {
  std::string s = j.dump();
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

inline const nlohmann::json& member(const nlohmann::json& j, const char* key, const std::string& field, int rank = -1) {
  if (!j.is_object()) throw parse_error(rank, field, shown(j), "expected a JSON object");
  const auto it = j.find(key);
  if (it == j.end()) throw parse_error(rank, field + "." + key, "", "missing");
  return *it;
}

inline int integer(const nlohmann::json& j, const std::string& field, int rank = -1) {
  if (!j.is_number_integer()) throw parse_error(rank, field, shown(j), "expected an integer");
  const auto v = j.get<long long>();
  if (v < INT_MIN || v > INT_MAX) throw parse_error(rank, field, shown(j), "integer out of range");
  return int(v);
}

inline rect rect_from(const nlohmann::json& j, const std::string& field, int rank = -1, bool allow_null = true) {
  if (j.is_null() && allow_null) return rect{};
  if (!j.is_array() || j.size() != 4)
    throw parse_error(rank, field, shown(j), allow_null ? "expected [x0,y0,x1,y1] or null" : "expected [x0,y0,x1,y1]");
  const rect r{integer(j[0], field + "[0]", rank), integer(j[1], field + "[1]", rank), integer(j[2], field + "[2]", rank),
               integer(j[3], field + "[3]", rank)};
  return r;
}

inline std::pair<int, int> pair_from(const nlohmann::json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 2) throw parse_error(-1, field, shown(j), "expected [a,b]");
  return {integer(j[0], field + "[0]"), integer(j[1], field + "[1]")};
}

inline nlohmann::json rect_json(const rect& r) {
  if (r.empty()) return nullptr;
  return nlohmann::json::array({r.x0, r.y0, r.x1, r.y1});
}

}  // namespace detail

// Parses and validates a layout.
[[nodiscard]] inline layout layout_from_json(const nlohmann::json& j) {
  layout l;
  const auto [w, h] = detail::pair_from(detail::member(j, "screen", "layout"), "screen");
  l.width = w;
  l.height = h;
  const nlohmann::json& ranks = detail::member(j, "ranks", "layout");
  if (!ranks.is_array()) throw parse_error(-1, "ranks", detail::shown(ranks), "expected an array");
  const bool tight = j.contains("tight_tiles");
  if (tight) std::tie(l.tight_columns, l.tight_rows) = detail::pair_from(j["tight_tiles"], "tight_tiles");
  for (std::size_t q = 0; q < ranks.size(); ++q) {
    const std::string field = "ranks[" + std::to_string(q) + "]";
    const int rank = int(q);
    l.rects.push_back(detail::rect_from(detail::member(ranks[q], "rect", field, rank), field + ".rect", rank));
    l.order.push_back(detail::integer(detail::member(ranks[q], "order", field, rank), field + ".order", rank));
    if (tight) {
      l.tight.emplace_back();
      if (ranks[q].contains("tile_rects")) {
        const nlohmann::json& list = ranks[q]["tile_rects"];
        if (!list.is_array()) throw parse_error(rank, field + ".tile_rects", detail::shown(list), "expected an array");
        for (std::size_t e = 0; e < list.size(); ++e) {
          const std::string f = field + ".tile_rects[" + std::to_string(e) + "]";
          l.tight.back().push_back(tile_rect{detail::integer(detail::member(list[e], "tile", f, rank), f + ".tile", rank),
                                             detail::rect_from(detail::member(list[e], "rect", f, rank), f + ".rect", rank, false)});
        }
      }
    } else if (ranks[q].contains("tile_rects")) {
      throw parse_error(rank, field + ".tile_rects", "", "given without top-level \"tight_tiles\":[tx,ty]");
    }
  }
  validate(l);
  return l;
}

[[nodiscard]] inline nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
    std::string why = e.what();
    const auto at = why.find("] ");
    if (at != std::string::npos) why = why.substr(at + 2);
    throw parse_error(-1, source, "", "malformed JSON: " + why);
  }
}

[[nodiscard]] inline nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw error(-1, "file", path, "cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_json_text(text.str(), path);
}

[[nodiscard]] inline layout read_layout(const std::string& path) {
  const nlohmann::json j = read_json_file(path);
  try {
    return layout_from_json(j);
  } catch (const error& e) {
    throw parse_error(e.rank(), path + ": " + (e.field().empty() ? std::string("layout") : e.field()), e.value(),
                      e.problem());
  }
}

[[nodiscard]] inline nlohmann::json to_json(const layout& l) {
  nlohmann::json j;
  j["screen"] = {l.width, l.height};
  j["ranks"] = nlohmann::json::array();
  for (int q = 0; q < l.size(); ++q) {
    nlohmann::json r{{"rect", detail::rect_json(l.rects[std::size_t(q)])}, {"order", l.order[std::size_t(q)]}};
    if (l.has_tight()) {
      r["tile_rects"] = nlohmann::json::array();
      for (const tile_rect& tr : l.tight[std::size_t(q)])
        r["tile_rects"].push_back({{"tile", tr.tile}, {"rect", detail::rect_json(tr.bounds)}});
    }
    j["ranks"].push_back(std::move(r));
  }
  if (l.has_tight()) j["tight_tiles"] = {l.tight_columns, l.tight_rows};
  return j;
}

[[nodiscard]] inline nlohmann::json to_json(const summary& s) { return {{"max", s.max}, {"mean", s.mean}}; }

[[nodiscard]] inline nlohmann::json to_json(const schedule_stats& st) {
  return {{"ranks", st.ranks},
          {"stages", st.stages},
          {"tiles", st.tiles},
          {"tile_stages", st.tile_stages},
          {"max_tile_stages", st.max_tile_stages},
          {"tasks", st.tasks},
          {"messages", st.messages},
          {"total_pixels", st.total_pixels},
          {"pixels_sent", to_json(st.pixels_sent_summary)},
          {"pixels_received", to_json(st.pixels_received_summary)},
          {"messages_sent", to_json(st.messages_sent_summary)},
          {"messages_received", to_json(st.messages_received_summary)},
          {"per_rank",
           {{"pixels_sent", st.pixels_sent},
            {"pixels_received", st.pixels_received},
            {"messages_sent", st.messages_sent},
            {"messages_received", st.messages_received}}}};
}

// The schedule with its statistics.
[[nodiscard]] inline nlohmann::json to_json(const schedule& s) {
  nlohmann::json j;
  j["method"] = s.method;
  j["parameters"] = s.parameters;
  j["ranks"] = s.ranks;
  j["screen"] = {s.width, s.height};
  j["tiles"] = {s.tile_columns, s.tile_rows};
  j["tasks"] = nlohmann::json::array();
  for (const task& t : s.tasks)
    j["tasks"].push_back({{"tile", t.tile},
                          {"stage", t.stage},
                          {"src", t.src},
                          {"dst", t.dst},
                          {"rect", detail::rect_json(t.region)},
                          {"src_in_front", t.src_in_front}});
  j["owners"] = nlohmann::json::array();
  for (const owner_region& o : s.owners) j["owners"].push_back({{"rect", detail::rect_json(o.region)}, {"owner", o.owner}});
  j["stats"] = to_json(compute_stats(s));
  return j;
}

// Parses a schedule (the "stats" member is ignored: it is derived data).
[[nodiscard]] inline schedule schedule_from_json(const nlohmann::json& j) {
  schedule s;
  const nlohmann::json& m = detail::member(j, "method", "schedule");
  if (!m.is_string()) throw parse_error(-1, "method", detail::shown(m), "expected a string");
  s.method = m.get<std::string>();  // informational: any name, nothing depends on it
  if (j.contains("parameters")) {
    const nlohmann::json& p = j["parameters"];
    if (!p.is_string()) throw parse_error(-1, "parameters", detail::shown(p), "expected a string");
    s.parameters = p.get<std::string>();
  }
  s.ranks = detail::integer(detail::member(j, "ranks", "schedule"), "ranks");
  std::tie(s.width, s.height) = detail::pair_from(detail::member(j, "screen", "schedule"), "screen");
  std::tie(s.tile_columns, s.tile_rows) = detail::pair_from(detail::member(j, "tiles", "schedule"), "tiles");
  const nlohmann::json& tasks = detail::member(j, "tasks", "schedule");
  if (!tasks.is_array()) throw parse_error(-1, "tasks", detail::shown(tasks), "expected an array");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const std::string f = "tasks[" + std::to_string(i) + "]";
    const nlohmann::json& t = tasks[i];
    const nlohmann::json& front = detail::member(t, "src_in_front", f);
    if (!front.is_boolean()) throw parse_error(-1, f + ".src_in_front", detail::shown(front), "expected true or false");
    s.tasks.push_back(task{detail::integer(detail::member(t, "tile", f), f + ".tile"),
                           detail::integer(detail::member(t, "stage", f), f + ".stage"),
                           detail::integer(detail::member(t, "src", f), f + ".src"),
                           detail::integer(detail::member(t, "dst", f), f + ".dst"),
                           detail::rect_from(detail::member(t, "rect", f), f + ".rect", -1, false), front.get<bool>()});
  }
  const nlohmann::json& owners = detail::member(j, "owners", "schedule");
  if (!owners.is_array()) throw parse_error(-1, "owners", detail::shown(owners), "expected an array");
  for (std::size_t i = 0; i < owners.size(); ++i) {
    const std::string f = "owners[" + std::to_string(i) + "]";
    s.owners.push_back(owner_region{detail::rect_from(detail::member(owners[i], "rect", f), f + ".rect", -1, false),
                                    detail::integer(detail::member(owners[i], "owner", f), f + ".owner")});
  }
  return s;
}

}  // namespace dsh
