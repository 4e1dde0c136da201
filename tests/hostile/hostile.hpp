// tests/hostile/hostile.hpp — a seeded generator of hostile input for dsh:
// layouts (empty, full-screen, one-pixel and overlapping rects, tight rects),
// schedules broken on purpose (mutations of real plans), and JSON text
// (truncation, deep nesting, duplicate keys, huge numbers, wrong types).
//
// Every case is drawn from its own seed, printed on failure, so one case
// reruns alone:  DSH_HOSTILE_SEED=<seed> DSH_HOSTILE_SOAK=1 build/bin/dsh-hostile "<test>"
// CI runs the fixed base seed; DSH_HOSTILE_SOAK=N runs N times as many cases
// (a soak, outside CI). The Python side (test_cli_hostile.py) reads the same
// two variables.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsh/dsh.hpp"

namespace dsh_hostile {

// The first seed (DSH_HOSTILE_SEED, default fixed) and the soak factor.
inline std::uint64_t base_seed() {
  const char* s = std::getenv("DSH_HOSTILE_SEED");
  return s ? std::strtoull(s, nullptr, 10) : 20261215u;
}
inline int soak() {
  const char* s = std::getenv("DSH_HOSTILE_SOAK");
  const int n = s ? std::atoi(s) : 1;
  return n < 1 ? 1 : n;
}
// How many cases a test runs: `base` in CI, base x DSH_HOSTILE_SOAK in a soak.
inline int cases(int base) { return base * soak(); }

class rng {
 public:
  explicit rng(std::uint64_t seed) : g_(seed) {}
  // Uniform in [lo, hi] (both included).
  int in(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(g_); }
  std::int64_t in64(std::int64_t lo, std::int64_t hi) { return std::uniform_int_distribution<std::int64_t>(lo, hi)(g_); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(g_) < p; }
  template <class T>
  const T& pick(const std::vector<T>& v) {
    return v[std::size_t(in(0, int(v.size()) - 1))];
  }
  std::mt19937_64& engine() { return g_; }

 private:
  std::mt19937_64 g_;
};

// A rect on a w x h screen: often empty, full-screen, one pixel or one
// row/column thick (the shapes that find off-by-one errors).
inline dsh::rect hostile_rect(rng& r, int w, int h) {
  switch (r.in(0, 9)) {
    case 0: return {};
    case 1: return {0, 0, w, h};
    case 2: {
      const int x = r.in(0, w - 1), y = r.in(0, h - 1);
      return {x, y, x + 1, y + 1};
    }
    case 3: {
      const int y = r.in(0, h - 1);
      return {0, y, w, y + 1};
    }
    case 4: {
      const int x = r.in(0, w - 1);
      return {x, 0, x + 1, h};
    }
    default: {
      const int x0 = r.in(0, w - 1), y0 = r.in(0, h - 1);
      return {x0, y0, r.in(x0 + 1, w), r.in(y0 + 1, h)};
    }
  }
}

// A valid layout on a screen of at most max_side per axis with 1..max_n
// ranks, in a random visibility order.
inline dsh::layout hostile_layout(rng& r, int max_n, int max_side) {
  dsh::layout l;
  l.width = r.chance(0.2) ? 1 : r.in(1, max_side);
  l.height = r.chance(0.2) ? 1 : r.in(1, max_side);
  const int n = r.chance(0.1) ? 1 : r.in(1, max_n);
  l.order.resize(std::size_t(n));
  std::iota(l.order.begin(), l.order.end(), 0);
  std::shuffle(l.order.begin(), l.order.end(), r.engine());
  for (int q = 0; q < n; ++q) l.rects.push_back(hostile_rect(r, l.width, l.height));
  return l;
}

// Adds tight per-tile rects for a tx x ty tiling: in each tile a rank's rect
// meets, a random non-empty sub-rect (or none).
inline void add_tight(rng& r, dsh::layout& l, int tx, int ty) {
  const dsh::tiling t(l.width, l.height, tx, ty);
  l.tight_columns = tx;
  l.tight_rows = ty;
  l.tight.assign(l.rects.size(), {});
  for (std::size_t q = 0; q < l.rects.size(); ++q) {
    if (l.rects[q].empty()) continue;
    for (int d = 0; d < t.count(); ++d) {
      const dsh::rect c = dsh::intersect(l.rects[q], t.tile(d));
      if (c.empty() || r.chance(0.25)) continue;
      const int x0 = r.in(c.x0, c.x1 - 1), y0 = r.in(c.y0, c.y1 - 1);
      l.tight[q].push_back({d, {x0, y0, r.in(x0 + 1, c.x1), r.in(y0 + 1, c.y1)}});
    }
  }
}

// r, one of its edges moved by -1 or +1 (possibly out of its tile or empty).
inline dsh::rect nudged(rng& r, dsh::rect x) {
  const int by = r.chance(0.5) ? 1 : -1;
  switch (r.in(0, 3)) {
    case 0: x.x0 += by; break;
    case 1: x.y0 += by; break;
    case 2: x.x1 += by; break;
    default: x.y1 += by; break;
  }
  return x;
}

// One change to a schedule: most break it, some (splits) keep it valid.
inline void mutate(rng& r, dsh::schedule& s) {
  const int n = s.ranks;
  auto any_task = [&]() -> dsh::task& { return s.tasks[std::size_t(r.in(0, int(s.tasks.size()) - 1))]; };
  auto any_owner = [&]() -> dsh::owner_region& { return s.owners[std::size_t(r.in(0, int(s.owners.size()) - 1))]; };
  const int what = r.in(0, 15);
  if (what <= 7 && s.tasks.empty()) return;
  if (what >= 8 && what <= 11 && s.owners.empty()) return;
  switch (what) {
    case 0: s.tasks.erase(s.tasks.begin() + r.in(0, int(s.tasks.size()) - 1)); break;
    case 1: {
      dsh::task t = any_task();
      if (r.chance(0.5)) t.stage += r.in(-1, 1);
      s.tasks.push_back(t);
      break;
    }
    case 2: any_task().src_in_front ^= true; break;
    case 3: {
      dsh::task& t = any_task();
      std::swap(t.src, t.dst);
      break;
    }
    case 4: {
      dsh::task& t = any_task();
      t.region = nudged(r, t.region);
      break;
    }
    case 5: any_task().stage += r.chance(0.5) ? 1 : -1; break;
    case 6: any_task().dst = r.in(0, n - 1); break;
    case 7: any_task().src = r.in(0, n - 1); break;
    case 8: s.owners.erase(s.owners.begin() + r.in(0, int(s.owners.size()) - 1)); break;
    case 9: {
      dsh::owner_region o = any_owner();
      o.owner = r.in(0, n - 1);
      if (r.chance(0.5)) o.region = hostile_rect(r, s.width, s.height);
      s.owners.push_back(o);
      break;
    }
    case 10: any_owner().owner = r.in(0, n - 1); break;
    case 11: {
      dsh::owner_region& o = any_owner();
      o.region = nudged(r, o.region);
      break;
    }
    case 12:
    case 13: {  // split a task (valid: the same pixels move) or an owner region in two
      const bool task = what == 12 && !s.tasks.empty();
      if (!task && s.owners.empty()) return;
      dsh::rect& region = task ? any_task().region : any_owner().region;
      dsh::rect a = region, b = region;
      if (region.width() > 1 && r.chance(0.5)) {
        a.x1 = b.x0 = r.in(region.x0 + 1, region.x1 - 1);
      } else if (region.height() > 1) {
        a.y1 = b.y0 = r.in(region.y0 + 1, region.y1 - 1);
      } else {
        return;
      }
      region = a;
      if (task) {
        dsh::task t = s.tasks.back();
        for (const dsh::task& x : s.tasks)
          if (x.region == a) t = x;
        t.region = b;
        s.tasks.push_back(t);
      } else {
        dsh::owner_region o{b, 0};
        for (const dsh::owner_region& x : s.owners)
          if (x.region == a) o.owner = x.owner;
        s.owners.push_back(o);
      }
      break;
    }
    case 14:
      if (!s.tasks.empty()) any_task().tile += r.chance(0.5) ? 1 : -1;
      break;
    default:  // shuffle the task list (order must not matter)
      std::shuffle(s.tasks.begin(), s.tasks.end(), r.engine());
      break;
  }
}

// --- hostile JSON text ---------------------------------------------------------

// Numbers that break naive readers: past int, past int64, past uint64, past
// double, denormal, negative zero.
inline const std::vector<std::string>& hostile_numbers() {
  static const std::vector<std::string> v{"2147483648", "-2147483649", "4294967360", "9223372036854775807",
                                          "9223372036854775808", "18446744073709551615", "18446744073709551616",
                                          "-9223372036854775809", "1e400", "-1e400", "1e-400", "4.9e-324", "-0",
                                          "0.5", "1e308", "-1", "0", "1e-300", "1e-6", "NaN", "Infinity", "0x10"};
  return v;
}

// A JSON value of a random type (not deeper than `depth`).
inline nlohmann::json random_value(rng& r, int depth) {
  switch (r.in(0, depth > 0 ? 7 : 4)) {
    case 0: return nullptr;
    case 1: return r.chance(0.5);
    case 2: return r.in(-3, 100);
    case 3: return r.chance(0.5) ? "wide" : std::string(std::size_t(r.in(0, 200)), 'z');
    case 4: return r.in(-1000, 1000) / 7.0;
    case 5: {
      nlohmann::json a = nlohmann::json::array();
      for (int i = r.in(0, 5); i > 0; --i) a.push_back(random_value(r, depth - 1));
      return a;
    }
    default: {
      nlohmann::json o = nlohmann::json::object();
      for (int i = r.in(0, 4); i > 0; --i) o[r.pick(std::vector<std::string>{"rect", "order", "tile", "screen", "x"})] = random_value(r, depth - 1);
      return o;
    }
  }
}

// Every value position in j, as JSON pointers.
inline void value_pointers(const nlohmann::json& j, const nlohmann::json::json_pointer& at,
                           std::vector<nlohmann::json::json_pointer>& out) {
  out.push_back(at);
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) value_pointers(j[i], at / i, out);
  else if (j.is_object())
    for (const auto& [k, v] : j.items()) value_pointers(v, at / k, out);
}

// Text of `good` (a valid document) with 1..3 hostile edits: a value replaced
// by another type or a hostile number, wrapped in deep nesting, a key
// duplicated, the text truncated, or a byte changed.
inline std::string hostile_json_text(rng& r, const nlohmann::json& good) {
  nlohmann::json j = good;
  std::vector<std::string> raw;  // hostile numbers spliced into the text as markers
  for (int edits = r.in(1, 3); edits > 0; --edits) {
    std::vector<nlohmann::json::json_pointer> at;
    value_pointers(j, nlohmann::json::json_pointer(), at);
    const nlohmann::json::json_pointer p = r.pick(at);
    switch (r.in(0, 3)) {
      case 0: j[p] = random_value(r, 3); break;
      case 1: {
        raw.push_back(r.pick(hostile_numbers()));
        j[p] = "@@" + std::to_string(raw.size() - 1) + "@@";
        break;
      }
      case 2: {
        nlohmann::json v = j[p];
        for (int d = r.chance(0.3) ? r.in(50, 80) : r.in(1, 5); d > 0; --d) v = nlohmann::json::array({v});
        j[p] = v;
        break;
      }
      default:
        if (j[p].is_object() && !j[p].empty()) {
          raw.push_back("dup");  // marks "a key twice" below
          j[p]["~~dup" + std::to_string(raw.size() - 1) + "@@"] = j[p].begin().value();
        }
        break;
    }
  }
  std::string text = j.dump();
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const std::string num = "\"@@" + std::to_string(i) + "@@\"";
    for (std::size_t pos; (pos = text.find(num)) != std::string::npos;) text.replace(pos, num.size(), raw[i]);
    const std::string dup = "\"~~dup" + std::to_string(i) + "@@\"";
    // The duplicated key: the first key of the same object (text order).
    for (std::size_t pos; (pos = text.find(dup)) != std::string::npos;) {
      std::size_t open = pos;  // the enclosing '{' (our strings hold no brackets)
      for (int depth = 0; open-- > 0;) {
        const char c = text[open];
        if (c == '}' || c == ']') ++depth;
        if (c == '[' || c == '{') {
          if (depth == 0 && c == '{') break;
          --depth;
        }
      }
      const std::size_t key_end = text.find('"', open + 2);
      text.replace(pos, dup.size(), text.substr(open + 1, key_end - open));
    }
  }
  if (r.chance(0.15)) text.resize(std::size_t(r.in(0, int(text.size()))));
  if (r.chance(0.1) && !text.empty()) text[std::size_t(r.in(0, int(text.size()) - 1))] = char(r.in(0, 255));
  if (r.chance(0.03)) text = std::string(std::size_t(r.in(1000, 100000)), '[');
  return text;
}

}  // namespace dsh_hostile
