// dsh/plan/radix_k.hpp — radix-k compositing with bounding rectangles.
//
// Reference: T. Peterka, D. Goodell, R. Ross, H.-W. Shen, R. Thakur, "A
// Configurable Algorithm for Parallel Image-Compositing Applications", SC09.
// Given factors k_0 ... k_{r-1} with product n, ranks are placed in visibility
// order and numbered in mixed radix (digit 0 least significant). Round i
// groups the k_i ranks whose numbers differ only in digit i; the group's
// common region is cut into k_i equal strips along its longer side; member j
// keeps strip j and sends the part of its bounding rect in strip m to member
// m. A member receives k_i - 1 pieces of the same strip in one stage and
// combines them in visibility order (the schedule's canonical order). k = {n}
// is direct send on one region; k = {2, 2, ...} is binary swap.
// Default factors: n's prime factors packed greedily into factors <= 8
// (IceT's default "magic k" is 8), largest first, e.g. 64 -> {8, 8},
// 256 -> {8, 8, 4}, 12 -> {6, 2}; a prime > 8 stays a factor of its own.
#pragma once

#include <algorithm>
#include <functional>
#include <numeric>
#include <string>
#include <vector>

#include "dsh/error.hpp"
#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh::plan {

[[nodiscard]] inline std::vector<int> default_radix_factors(int n, int magic_k = 8) {
  std::vector<int> primes;
  for (int p = 2; n > 1;) {
    if (n % p == 0) {
      primes.push_back(p);
      n /= p;
    } else {
      p = (p * p > n) ? n : p + 1;
    }
  }
  std::sort(primes.begin(), primes.end(), std::greater<>());
  std::vector<int> bins;
  for (int p : primes) {
    auto fit = std::find_if(bins.begin(), bins.end(), [&](int b) { return b * p <= magic_k; });
    if (fit != bins.end()) *fit *= p; else bins.push_back(p);
  }
  std::sort(bins.begin(), bins.end(), std::greater<>());
  return bins;
}

namespace detail {
// Strip j of k equal strips of r along its longer side (width on ties).
inline rect strip(const rect& r, int j, int k) {
  if (r.empty()) return {};
  if (r.width() >= r.height()) {
    const int a = r.x0 + int(std::int64_t(j) * r.width() / k), b = r.x0 + int(std::int64_t(j + 1) * r.width() / k);
    return intersect(r, rect{a, r.y0, b, r.y1});
  }
  const int a = r.y0 + int(std::int64_t(j) * r.height() / k), b = r.y0 + int(std::int64_t(j + 1) * r.height() / k);
  return intersect(r, rect{r.x0, a, r.x1, b});
}
}  // namespace detail

// k empty means default_radix_factors(n). Throws dsh::error if a factor is
// below 2 or the product is not n.
[[nodiscard]] inline schedule radix_k(const layout& l, std::vector<int> k = {}) {
  validate(l);
  const int n = l.size();
  if (k.empty()) k = default_radix_factors(n);
  std::string text;
  std::int64_t product = 1;
  for (int f : k) {
    text += (text.empty() ? "" : ",") + std::to_string(f);
    if (f < 2) throw error(-1, "k", text, "every radix-k factor must be at least 2");
    product *= f;
    if (product > n) break;
  }
  if (product != n)
    throw error(-1, "k", text, "the product of the radix-k factors must equal the number of ranks " + std::to_string(n));
  schedule s;
  s.ranks = n;
  s.width = l.width;
  s.height = l.height;
  for (int f : k) s.parameters += (s.parameters.empty() ? "k=" : ",") + std::to_string(f);
  const std::vector<int> ranks = front_to_back(l);
  std::vector<rect> bounds(static_cast<std::size_t>(n));  // by position
  for (int i = 0; i < n; ++i) bounds[std::size_t(i)] = l.rects[std::size_t(ranks[std::size_t(i)])];
  std::vector<rect> region(static_cast<std::size_t>(n), l.screen());
  std::vector<rect> next_bounds(static_cast<std::size_t>(n));
  int stride = 1;
  for (int round = 0; round < int(k.size()); ++round) {
    const int kr = k[std::size_t(round)];
    for (int i = 0; i < n; ++i) {
      if ((i / stride) % kr != 0) continue;  // i is a group's first member
      const rect common = region[std::size_t(i)];
      for (int j = 0; j < kr; ++j) {
        const int member = i + j * stride;
        const rect mine = detail::strip(common, j, kr);
        rect gathered = intersect(bounds[std::size_t(member)], mine);
        for (int m = 0; m < kr; ++m) {
          if (m == j) continue;
          const int other = i + m * stride;
          const rect piece = intersect(bounds[std::size_t(other)], mine);
          if (!piece.empty()) {
            s.tasks.push_back(task{0, round, ranks[std::size_t(other)], ranks[std::size_t(member)], piece, m < j});
            gathered = unite(gathered, piece);
          }
        }
        next_bounds[std::size_t(member)] = gathered;
        region[std::size_t(member)] = mine;
      }
    }
    bounds.swap(next_bounds);
    stride *= kr;
  }
  for (int i = 0; i < n; ++i)
    if (!region[std::size_t(i)].empty()) s.owners.push_back(owner_region{region[std::size_t(i)], ranks[std::size_t(i)]});
  return s;
}

}  // namespace dsh::plan
