// dsh/detail/merge_rule.hpp — the rule validate() checks at every pixel and
// explain_pixel() at one: how a sent range of contributions joins the range
// the receiver holds (dsh/schedule.hpp's semantics), and the words for a
// broken one. Shared so that the two can never disagree.
#pragma once

#include <string>
#include <vector>

namespace dsh::detail {

enum class merge_fault { none, used_twice, front_but_behind, behind_but_front, not_adjacent };

// Joins the sent range [slo, shi] into the held range [dlo, dhi] (a range is
// empty when hi < lo). An empty sent range (transparent pixels) changes
// nothing; into an empty held range it is taken as it is; otherwise it must
// lie on the side src_in_front says, adjacent, and not overlap. On a fault
// the held range is left unchanged.
[[nodiscard]] constexpr merge_fault merge_range(int slo, int shi, int& dlo, int& dhi, bool src_in_front) noexcept {
  if (shi < slo) return merge_fault::none;
  if (dhi < dlo) {
    dlo = slo;
    dhi = shi;
    return merge_fault::none;
  }
  if (slo <= dhi && dlo <= shi) return merge_fault::used_twice;
  if (src_in_front) {
    if (slo > dhi) return merge_fault::front_but_behind;
    if (shi + 1 != dlo) return merge_fault::not_adjacent;
    dlo = slo;
  } else {
    if (shi < dlo) return merge_fault::behind_but_front;
    if (dhi + 1 != slo) return merge_fault::not_adjacent;
    dhi = shi;
  }
  return merge_fault::none;
}

[[nodiscard]] inline const char* fault_text(merge_fault f) noexcept {
  switch (f) {
    case merge_fault::used_twice: return "a contribution would be used twice";
    case merge_fault::front_but_behind: return "src_in_front, but the sent pixels lie behind the receiver's";
    case merge_fault::behind_but_front: return "src behind, but the sent pixels lie in front of the receiver's";
    case merge_fault::not_adjacent: return "not adjacent, contributions in between would be skipped";
    case merge_fault::none: break;
  }
  return "";
}

inline std::string range_text(int lo, int hi) {
  if (hi < lo) return "nothing";
  return lo == hi ? "contribution " + std::to_string(lo) : "contributions " + std::to_string(lo) + ".." + std::to_string(hi);
}

// A set of contributions (the unordered rule): "nothing", "contribution 2",
// "contributions {0, 3, 4}"; members in increasing order.
inline std::string set_text(const std::vector<int>& members) {
  if (members.empty()) return "nothing";
  if (members.size() == 1) return "contribution " + std::to_string(members[0]);
  std::string t = "contributions {";
  for (std::size_t i = 0; i < members.size(); ++i) t += (i ? ", " : "") + std::to_string(members[i]);
  return t + "}";
}

// "rank 2 sends contribution 1 of 3, rank 1 holds contribution 0": the two
// ranges of a merge, as the messages of a broken rule give them.
inline std::string merge_text(int src, int slo, int shi, int m, int dst, int dlo, int dhi) {
  return "rank " + std::to_string(src) + " sends " + range_text(slo, shi) + " of " + std::to_string(m) + ", rank " +
         std::to_string(dst) + " holds " + range_text(dlo, dhi);
}

// The same for the unordered rule's sets.
inline std::string merge_set_text(int src, const std::vector<int>& sent, int m, int dst, const std::vector<int>& held) {
  return "rank " + std::to_string(src) + " sends " + set_text(sent) + " of " + std::to_string(m) + ", rank " +
         std::to_string(dst) + " holds " + set_text(held);
}

}  // namespace dsh::detail
