// tests/support/hand_schedule.hpp — a schedule written by hand in a test: the
// layout's rank count and screen, the given tasks and owners.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "dsh/layout.hpp"
#include "dsh/schedule.hpp"

namespace dsh_test {

inline dsh::schedule schedule_of(const dsh::layout& l, std::vector<dsh::task> tasks, std::vector<dsh::owner_region> owners,
                                 std::string method = "hand") {
  dsh::schedule s;
  s.method = std::move(method);
  s.ranks = l.size();
  s.width = l.width;
  s.height = l.height;
  s.tasks = std::move(tasks);
  s.owners = std::move(owners);
  return s;
}

}  // namespace dsh_test
