// dsh/plan/direct_send.hpp — direct send over a tiled screen.
//
// References: W. M. Hsu, "Segmented Ray Casting for Data Parallel Volume
// Rendering", PRS 1993; U. Neumann, "Parallel Volume-Rendering Algorithm
// Performance on Mesh-Connected Multicomputers", PRS 1993.
// The screen is cut into D tiles; tile d is statically owned by rank d mod n
// (interleaved, independent of the view). In one stage every rank with pixels
// in tile d sends its rect in the tile (tight or rect ∩ tile) to the owner,
// which combines all pieces in visibility order. Every tile has an owner,
// including empty ones. Fewest pixels moved, but up to n - 1 messages per owner.
// With `only` (ascending tile indices) the schedule holds just those tiles,
// exactly as the full schedule lists them.
#pragma once

#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"
#include "dsh/tiling.hpp"

namespace dsh::plan {

// The owner of tile d among n ranks.
[[nodiscard]] constexpr int direct_send_owner(int tile, int ranks) noexcept { return tile % ranks; }

[[nodiscard]] inline schedule direct_send(const layout& l, const tiling& t, const std::vector<int>* only = nullptr) {
  validate(l);
  const tile_participants p = participants(l, t, only);
  schedule s;
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  s.tile_columns = t.columns();
  s.tile_rows = t.rows();
  const int tiles = only ? int(only->size()) : t.count();
  for (int k = 0; k < tiles; ++k) {
    const int d = only ? (*only)[std::size_t(k)] : k;
    const int owner = direct_send_owner(d, l.size());
    for (int e = p.offsets[std::size_t(d)]; e < p.offsets[std::size_t(d) + 1]; ++e) {
      const int q = p.ranks[std::size_t(e)];
      if (q == owner) continue;
      s.tasks.push_back(task{d, 0, q, owner, p.bounds[std::size_t(e)],
                             l.order[std::size_t(q)] < l.order[std::size_t(owner)]});
    }
    s.owners.push_back(owner_region{t.tile(d), owner});
  }
  return s;
}

}  // namespace dsh::plan
