// dsh/strategy.hpp — what a compositing method is, as data: a row of the
// strategy table (dsh/plan.hpp) holds its name, what it does, whether it cuts
// the screen into tiles, the parameters it reads and how they are parsed, and
// its planner. Nothing else in dsh knows methods: engines, dsh::deliver_to,
// the cost model and JSON read the schedule a planner returns.
//
// A user-defined method is just another value:
//   dsh::schedule my_plan(const dsh::layout&, const dsh::plan_options&);
//   constexpr dsh::strategy mine{.name = "mine", .description = "...", .plan = &my_plan};
// and can be passed wherever dsh takes a method (make_plan, the MPI compositor).
#pragma once

#include <algorithm>
#include <charconv>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh {

// Every planner's input besides the layout; a strategy reads the members its
// parameters name and ignores the others.
struct plan_options {
  int tile_columns = 1;  // "tiles": tx x ty screen tiles (tiled strategies)
  int tile_rows = 1;
  std::vector<int> k{};  // "k": radix-k factors (empty: the default factorization)
  // Only these tiles (ascending, distinct), for a rank that plans just its
  // part of the screen (dsh/participation.hpp). A strategy with
  // plans_tile_subsets returns exactly the tasks and owners its full plan has
  // in these tiles, in the same order; others ignore it and plan everything.
  // Unset: every tile.
  std::optional<std::vector<int>> only_tiles{};
  // false: plan for a commutative operator (the z-buffer, dsh/zbuffer.hpp):
  // the schedule is marked unordered (schedule.ordered) and DSH pairs any two
  // ranks of a tile, not only visibility neighbours (dsh/plan/dsh.hpp). The
  // other methods' schedules are valid either way and do not change.
  bool ordered = true;
  friend bool operator==(const plan_options&, const plan_options&) = default;
};

// One parameter a strategy takes: its name, its text syntax (for command
// lines and messages) and a parser that writes it into plan_options.
struct parameter {
  std::string_view name{};
  std::string_view syntax{};
  std::string_view help{};
  void (*parse)(std::string_view text, plan_options& into) = nullptr;
  std::string (*show)(const plan_options& from) = nullptr;  // the canonical text (schedule::parameters)
};

struct strategy {
  std::string_view name{};       // "dsh-rf": command lines, JSON, statistics
  std::string_view description{};  // one line, with the paper
  bool tiled = false;            // plans over tile_columns x tile_rows tiles (else one region, 1 x 1)
  std::span<const parameter* const> parameters{};
  schedule (*plan)(const layout&, const plan_options&) = nullptr;
  // Tiled strategies whose tiles are planned independently, each from its own
  // participants only, set this: their planner honours plan_options::only_tiles,
  // so that an MPI rank can plan just the tiles it takes part in.
  bool plans_tile_subsets = false;
  // Such a strategy that names tile d's owner before planning, whatever the
  // layout (direct send: d mod n), says so here: the owner then takes part in
  // the tile even where it has no pixels. nullptr: every owner has pixels in its tile.
  int (*fixed_owner)(int tile, int ranks) = nullptr;

  // Strategies are identified by name.
  friend constexpr bool operator==(const strategy& a, const strategy& b) noexcept { return a.name == b.name; }
};

namespace detail {

// "8x8" or "8" (square) -> (8, 8); throws dsh::error naming field and value.
inline std::pair<int, int> parse_grid2(std::string_view text, const std::string& field) {
  auto number = [&](std::string_view part) {
    int v = 0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (part.empty() || ec != std::errc{} || end != part.data() + part.size() || v < 1)
      throw error(-1, field, std::string(text), "expected CxR with positive integers, e.g. 8x8");
    return v;
  };
  const std::size_t x = text.find('x');
  if (x == std::string_view::npos) {
    const int v = number(text);
    return {v, v};
  }
  return {number(text.substr(0, x)), number(text.substr(x + 1))};
}

inline std::vector<int> parse_int_list(std::string_view text, const std::string& field) {
  std::vector<int> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view part = text.substr(start, comma - start);
    int v = 0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (part.empty() || ec != std::errc{} || end != part.data() + part.size())
      throw error(-1, field, std::string(text), "expected comma-separated integers, e.g. 8,8,4");
    out.push_back(v);
    start = comma + 1;
  }
  return out;
}

}  // namespace detail

// The two parameters the built-in strategies take.
inline constexpr parameter tiles_parameter{
    "tiles", "CxR", "screen tiles, columns x rows (D = C * R)",
    [](std::string_view text, plan_options& o) {
      std::tie(o.tile_columns, o.tile_rows) = detail::parse_grid2(text, "tiles");
    },
    [](const plan_options& o) { return std::to_string(o.tile_columns) + "x" + std::to_string(o.tile_rows); }};

inline constexpr parameter k_parameter{
    "k", "k0,k1,...", "radix-k factors, product = ranks (empty: factors <= 8)",
    [](std::string_view text, plan_options& o) { o.k = detail::parse_int_list(text, "k"); },
    [](const plan_options& o) {
      std::string s;
      for (int f : o.k) s += (s.empty() ? "" : ",") + std::to_string(f);
      return s;
    }};

// Sets the named parameter of s from text; throws dsh::error if s takes no
// such parameter (naming the ones it takes) or the text does not parse.
inline void set_parameter(const strategy& s, std::string_view name, std::string_view text, plan_options& o) {
  std::string known;
  for (const parameter* p : s.parameters) {
    if (p->name == name) return p->parse(text, o);
    known += (known.empty() ? "" : ", ") + std::string(p->name);
  }
  throw error(-1, std::string(name), std::string(text),
              std::string(s.name) + " takes no such parameter (" + (known.empty() ? "it takes none" : "it takes " + known) + ")");
}

// "tiles=8x8 k=4,4": the parameters s reads, as planned (for schedule::parameters).
[[nodiscard]] inline std::string describe_parameters(const strategy& s, const plan_options& o) {
  std::string text;
  for (const parameter* p : s.parameters) {
    const std::string v = p->show ? p->show(o) : std::string();
    if (!v.empty()) text += (text.empty() ? "" : " ") + std::string(p->name) + "=" + v;
  }
  return text;
}

// Runs s's planner and stamps the schedule with s's name and parameters.
// Untiled strategies plan over one region whatever o's tiles say (and every
// tile of it, whatever o.only_tiles says).
[[nodiscard]] inline schedule make_plan(const strategy& s, const layout& l, plan_options o = {}) {
  if (s.plan == nullptr) throw error(-1, "method", std::string(s.name), "strategy has no planner");
  if (!s.tiled) {
    o.tile_columns = o.tile_rows = 1;
    o.only_tiles.reset();
  }
  schedule out = s.plan(l, o);
  out.ordered = o.ordered;
  out.method = std::string(s.name);
  if (out.parameters.empty()) out.parameters = describe_parameters(s, o);  // planners may state what they chose
  return out;
}

}  // namespace dsh
