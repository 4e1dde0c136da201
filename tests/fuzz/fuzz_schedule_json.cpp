// libFuzzer target: a schedule JSON file checked against a layout, as a
// schedule produced elsewhere would be. Input is the schedule's text; the
// layout is fixed_layout.hpp's. Whatever parses goes through the exact validator, which must
// refuse a wrong schedule with dsh::error, never crash or accept it silently
// when another planner's result differs.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dsh/dsh.hpp"
#include "dsh/json.hpp"
#include "fixed_layout.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const dsh::layout l = dsh_fuzz::fixed_layout();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const dsh::schedule s = dsh::schedule_from_json(dsh::parse_json_text(text, "schedule.json"));
    dsh::validate(l, s);
  } catch (const dsh::error&) {
  }
  return 0;
}
