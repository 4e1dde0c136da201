// dsh/plan.hpp — the strategy table: every built-in compositing method, one row each.
//
// A row names the method, says what it is, whether it tiles the screen, which
// parameters it reads (dsh/strategy.hpp) and which planner (one header under
// dsh/plan/) makes its schedule. Adding a method = one planner header + one
// row here (+ a named constant below, for convenience); nothing else in dsh
// changes, because engines, deliver_to, the cost model and JSON read only the
// schedule. tests/unit/test_strategy.cpp runs a toy method through all of them.
#pragma once

#include <span>
#include <string>
#include <vector>
#include <string_view>

#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/plan/binary_swap.hpp"
#include "dsh/plan/binary_tree.hpp"
#include "dsh/plan/direct_send.hpp"
#include "dsh/plan/dsh.hpp"
#include "dsh/plan/radix_k.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

namespace detail {
inline constexpr const parameter* tiled_parameters[] = {&tiles_parameter};
inline constexpr const parameter* radix_parameters[] = {&k_parameter};

inline const std::vector<int>* only(const plan_options& o) { return o.only_tiles ? &*o.only_tiles : nullptr; }
inline schedule plan_dsh_rf(const layout& l, const plan_options& o) {
  return plan::dsh(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows), plan::dsh_scheme::receiver_first, only(o),
                   o.ordered ? plan::dsh_pairing::neighbours : plan::dsh_pairing::any);
}
inline schedule plan_dsh_sf(const layout& l, const plan_options& o) {
  return plan::dsh(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows), plan::dsh_scheme::sender_first, only(o),
                   o.ordered ? plan::dsh_pairing::neighbours : plan::dsh_pairing::any);
}
inline schedule plan_direct(const layout& l, const plan_options& o) {
  return plan::direct_send(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows), only(o));
}
inline schedule plan_bswap(const layout& l, const plan_options&) { return plan::binary_swap(l); }
inline schedule plan_radixk(const layout& l, const plan_options& o) { return plan::radix_k(l, o.k); }
inline schedule plan_tree(const layout& l, const plan_options&) { return plan::binary_tree(l); }
}  // namespace detail

// The table. Order is the order tools list methods in.
inline constexpr strategy strategies[] = {
    {"dsh-rf", "divided-screenwise hierarchical, receiver-first (Ino et al., IPDPS 2003)", true,
     detail::tiled_parameters, &detail::plan_dsh_rf, true},
    {"dsh-sf", "divided-screenwise hierarchical, sender-first (Ino et al., IPDPS 2003)", true,
     detail::tiled_parameters, &detail::plan_dsh_sf, true},
    {"bswap", "binary swap with bounding rects, folding for any n (Ma et al., CG&A 1994)", false, {},
     &detail::plan_bswap},
    {"radixk", "radix-k with bounding rects (Peterka et al., SC09)", false, detail::radix_parameters,
     &detail::plan_radixk},
    {"direct", "direct send over tiles, tile d owned by rank d mod n (Hsu; Neumann, PRS 1993)", true,
     detail::tiled_parameters, &detail::plan_direct, true, &plan::direct_send_owner},
    {"tree", "binary tree with bounding rects (Ma et al., CG&A 1994)", false, {}, &detail::plan_tree},
};

// The built-in rows by name: .method = dsh::method::dsh_rf.
namespace method {
inline constexpr const strategy& dsh_rf = strategies[0];
inline constexpr const strategy& dsh_sf = strategies[1];
inline constexpr const strategy& bswap = strategies[2];
inline constexpr const strategy& radixk = strategies[3];
inline constexpr const strategy& direct = strategies[4];
inline constexpr const strategy& tree = strategies[5];
}  // namespace method

// "dsh-rf, dsh-sf, ...": the table's names.
[[nodiscard]] inline std::string strategy_names() {
  std::string names;
  for (const strategy& s : strategies) names += (names.empty() ? "" : ", ") + std::string(s.name);
  return names;
}

// The row named `name`; throws dsh::error naming the field and listing the names.
[[nodiscard]] inline const strategy& find_strategy(std::string_view name, const std::string& field = "method") {
  for (const strategy& s : strategies)
    if (s.name == name) return s;
  throw error(-1, field, std::string(name), "unknown method (expected one of " + strategy_names() + ")");
}

}  // namespace dsh
