// dsh/json.hpp — layouts, schedules and statistics as JSON (nlohmann/json).
//
// Target dsh::json (the only pure header that needs a third-party library).
// Layout:   {"screen":[W,H],"ranks":[{"rect":[x0,y0,x1,y1] | null,"order":k}, ...]}
//           rank id = array index, rect half-open, null = empty. Optional tight
//           rects: "tight_tiles":[tx,ty] and per rank "tile_rects":[{"tile":d,"rect":[...]}, ...].
// Schedule: {"method":..., "parameters":"k=8,8", "ranks":n, "screen":[W,H], "tiles":[tx,ty],
//           "ordered":false (only for a commutative operator; absent: true),
//           "tasks":[{"tile":d,"stage":s,"src":i,"dst":j,"rect":[...],"src_in_front":b}, ...],
//           "owners":[{"rect":[...],"owner":j}, ...], "stats":{...}}
// Malformed input throws dsh::parse_error naming the field and the value.
#pragma once

#include <climits>
#include <cstdint>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsh/error.hpp"
#include "dsh/explain.hpp"
#include "dsh/layout.hpp"
#include "dsh/rect.hpp"
#include "dsh/schedule.hpp"
#include "dsh/stats.hpp"

namespace dsh {

namespace detail {

// Appends j as j.dump() writes it, stopping once out holds more than limit
// characters. Each nesting level writes a bracket before descending, so the
// recursion is never deeper than limit, whatever the depth of j.
inline void append_shown(const nlohmann::json& j, std::string& out, std::size_t limit) {
  if (out.size() > limit) return;
  if (j.is_array()) {
    out += '[';
    bool first = true;
    for (const nlohmann::json& e : j) {
      if (out.size() > limit) return;
      if (!first) out += ',';
      first = false;
      append_shown(e, out, limit);
    }
    out += ']';
  } else if (j.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& [key, value] : j.items()) {
      if (out.size() > limit) return;
      if (!first) out += ',';
      first = false;
      append_shown(nlohmann::json(key.substr(0, limit + 1)), out, limit);
      out += ':';
      append_shown(value, out, limit);
    }
    out += '}';
  } else if (j.is_string()) {
    // Only the part that can be shown; a cut UTF-8 sequence becomes U+FFFD.
    out += nlohmann::json(j.get_ref<const std::string&>().substr(0, limit + 1))
               .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else {
    out += j.dump();
  }
}

// The value as JSON text for an error message: at most 60 characters (longer
// text is cut to 57 and "..."), built without serializing the whole value.
inline std::string shown(const nlohmann::json& j) {
  std::string s;
  append_shown(j, s, 60);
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
  // Integers above INT64_MAX are stored unsigned; reading them as signed would wrap (2^64-1 -> -1).
  const bool in_range = j.is_number_unsigned() ? j.get<std::uint64_t>() <= std::uint64_t(INT_MAX)
                                               : j.get<std::int64_t>() >= INT_MIN && j.get<std::int64_t>() <= INT_MAX;
  if (!in_range) throw parse_error(rank, field, shown(j), "integer out of range");
  return int(j.get<std::int64_t>());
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

namespace detail {

// Text for a message, cut to 60 characters as shown() does.
inline std::string cut(const std::string& s) { return s.size() > 60 ? s.substr(0, 57) + "..." : s; }

// Parser callback state for parse_json_text: where the parser is (for
// messages), how deep, and the keys seen in each open object.
class json_guard {
 public:
  json_guard(const std::string& source, int max_depth) : source_(source), max_depth_(max_depth) {}

  bool operator()(int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using event_t = nlohmann::json::parse_event_t;
    switch (event) {
      case event_t::object_start:
      case event_t::array_start:
        if (int(frames_.size()) >= max_depth_)
          throw parse_error(-1, source_, "",
                            "JSON nested deeper than " + std::to_string(max_depth_) + " levels (at " + cut(path()) + ")");
        frames_.push_back(frame{event == event_t::object_start, 0, {}, {}});
        break;
      case event_t::key: {
        frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second)
          throw parse_error(-1, source_ + ": " + cut(path()), "",
                            "duplicate key (this object has \"" + cut(f.key) + "\" twice; each key may appear once)");
        break;
      }
      case event_t::object_end:
      case event_t::array_end:
        frames_.pop_back();
        element_done();
        break;
      case event_t::value:
        element_done();
        break;
    }
    return true;
  }

  // Where the parser is, as a field name: "ranks[2].rect[0]" ("" at the top).
  [[nodiscard]] std::string path() const {
    std::string p;
    for (const frame& f : frames_) {
      if (f.object) {
        if (!f.keys.empty()) p += (p.empty() ? "" : ".") + f.key;
      } else {
        p += "[" + std::to_string(f.index) + "]";
      }
    }
    return p;
  }

 private:
  struct frame {
    bool object;
    std::size_t index;  // arrays: the element being parsed
    std::string key;    // objects: the member being parsed
    std::set<std::string> keys;
  };
  void element_done() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
  }

  std::string source_;
  int max_depth_;
  std::vector<frame> frames_;
};

}  // namespace detail

// Deepest nesting parse_json_text accepts (layouts, schedules and scenes
// need 5 levels); deeper text is rejected before it is built.
inline constexpr int max_json_depth = 64;

// Parses JSON text. Throws dsh::parse_error naming `source` for malformed
// text (with nlohmann's line and column), numbers beyond double's range,
// nesting deeper than max_json_depth, and duplicate keys in an object (which
// a plain parse would silently resolve to the last one).
[[nodiscard]] inline nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  detail::json_guard guard(source, max_json_depth);
  try {
    return nlohmann::json::parse(text, std::ref(guard));
  } catch (const nlohmann::json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
    std::string why = e.what();
    const auto at = why.find("] ");
    if (at != std::string::npos) why = why.substr(at + 2);
    if (e.id == 406) why += " (numbers must fit in a double)";
    const std::string where = detail::cut(guard.path());
    throw parse_error(-1, source, "", "malformed JSON: " + why + (where.empty() ? "" : " (in " + where + ")"));
  }
}

[[nodiscard]] inline nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw error(-1, "file", path, "cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_json_text(text.str(), path);
}

namespace detail {
// parse(read_json_file(path)), its errors naming the file (and `what` when
// they name no field).
template <class F>
[[nodiscard]] auto read_as(const std::string& path, const char* what, F parse) {
  const nlohmann::json j = read_json_file(path);
  try {
    return parse(j);
  } catch (const error& e) {
    throw parse_error(e.rank(), path + ": " + (e.field().empty() ? std::string(what) : e.field()), e.value(), e.problem());
  }
}
}  // namespace detail

[[nodiscard]] inline layout read_layout(const std::string& path) {
  return detail::read_as(path, "layout", [](const nlohmann::json& j) { return layout_from_json(j); });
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
  if (!s.ordered) j["ordered"] = false;  // written only when not the default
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

// What the schedule does to one pixel (dsh/explain.hpp); ranges are [lo, hi]
// pairs, null when empty; an unordered schedule's sets are lists.
[[nodiscard]] inline nlohmann::json to_json(const pixel_explanation& e) {
  auto range = [](int lo, int hi) { return hi < lo ? nlohmann::json(nullptr) : nlohmann::json::array({lo, hi}); };
  nlohmann::json j;
  j["pixel"] = {e.x, e.y};
  j["contributors"] = nlohmann::json::array();
  for (const pixel_contributor& c : e.contributors)
    j["contributors"].push_back({{"rank", c.rank}, {"position", c.position}, {"reaches_owner_stage", c.reaches_owner_stage}});
  j["steps"] = nlohmann::json::array();
  for (const pixel_step& p : e.steps)
    j["steps"].push_back({{"stage", p.stage},
                          {"task", p.task},
                          {"src", p.src},
                          {"dst", p.dst},
                          {"src_in_front", p.src_in_front},
                          {"sent", range(p.sent_lo, p.sent_hi)},
                          {"held", range(p.held_lo, p.held_hi)}});
  if (!e.ordered) {  // the sets themselves (sent/held are then their least and greatest members)
    j["ordered"] = false;
    for (std::size_t i = 0; i < e.steps.size(); ++i) {
      j["steps"][i]["sent_set"] = e.steps[i].sent_set;
      j["steps"][i]["held_set"] = e.steps[i].held_set;
    }
    j["owner_set"] = e.owner_set;
  }
  j["owner"] = e.owner < 0 ? nlohmann::json(nullptr) : nlohmann::json(e.owner);
  j["owner_holds"] = range(e.owner_lo, e.owner_hi);
  j["valid"] = e.valid();
  j["violation"] = e.violation;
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
  if (j.contains("ordered")) {
    const nlohmann::json& o = j["ordered"];
    if (!o.is_boolean()) throw parse_error(-1, "ordered", detail::shown(o), "expected true or false");
    s.ordered = o.get<bool>();
  }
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

// Reads a schedule file; errors name the file. Only its form is checked here:
// validate(layout, schedule) checks it against a layout.
[[nodiscard]] inline schedule read_schedule(const std::string& path) {
  return detail::read_as(path, "schedule", [](const nlohmann::json& j) { return schedule_from_json(j); });
}

}  // namespace dsh
