// The benchmarks' command-line lists: "a,b,,c" -> {"a", "b", "c"}.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace dsh_bench {

inline std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, sep))
    if (!part.empty()) out.push_back(part);
  return out;
}

}  // namespace dsh_bench
