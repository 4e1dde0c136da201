// libFuzzer target: a layout JSON file, as dsh-plan --layout reads it.
// Input is the file's text. Whatever parses is planned by every method and
// the schedule validated, as dsh-plan does (small screens and few ranks only,
// so that an execution stays in milliseconds). Anything but dsh::error
// escaping, a crash, a sanitizer report or a hang is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dsh/dsh.hpp"
#include "dsh/json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  dsh::layout l;
  try {
    l = dsh::layout_from_json(dsh::parse_json_text(text, "layout.json"));
  } catch (const dsh::error&) {
    return 0;
  }
  if (l.size() > 16 || std::int64_t(l.width) * l.height > 4096) return 0;
  for (const dsh::strategy& m : dsh::strategies) {
    try {
      dsh::plan_options o;
      o.tile_columns = 2;
      o.tile_rows = 3;
      dsh::validate(l, dsh::make_plan(m, l, o));
    } catch (const dsh::error&) {
      // refused with a message, as dsh-plan would print it
    }
  }
  return 0;
}
