// dsh/plan.hpp — one entry point for every planner, chosen by dsh::method.
//
// Each method lives in its own header under dsh/plan/; this header only
// dispatches. Adding a method means adding one planner header and a case here.
#pragma once

#include <vector>

#include "dsh/layout.hpp"
#include "dsh/plan/binary_swap.hpp"
#include "dsh/plan/binary_tree.hpp"
#include "dsh/plan/direct_send.hpp"
#include "dsh/plan/dsh.hpp"
#include "dsh/plan/radix_k.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh {

struct plan_options {
  int tile_columns = 1;  // tx: used by dsh-rf, dsh-sf and direct
  int tile_rows = 1;     // ty
  std::vector<int> k;    // radix-k factors (empty: default factorization)
};

[[nodiscard]] inline schedule make_plan(method m, const layout& l, const plan_options& o = {}) {
  switch (m) {
    case method::dsh_rf: return plan::dsh(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows), plan::dsh_scheme::receiver_first);
    case method::dsh_sf: return plan::dsh(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows), plan::dsh_scheme::sender_first);
    case method::direct: return plan::direct_send(l, tiling(l.width, l.height, o.tile_columns, o.tile_rows));
    case method::bswap: return plan::binary_swap(l);
    case method::radixk: return plan::radix_k(l, o.k);
    case method::tree: return plan::binary_tree(l);
  }
  throw error("unknown method");
}

}  // namespace dsh
