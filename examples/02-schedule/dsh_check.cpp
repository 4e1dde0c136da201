// dsh-check — checks a schedule made anywhere (another compositor, a hand
// edit) against its layout, exactly, with the validator the engines trust.
//
//   dsh-check --layout layout.json --schedule schedule.json [--json report.json]
//
// Exit status: 0 valid; 1 the schedule breaks a rule (printed: the validator's
// message, then what happens to the first violating pixel step by step, from
// dsh::explain_pixel: its contributions front to back, the merges it went
// through, and the rule the failing one breaks); 2 the files cannot be read
// or are not a layout and a schedule (one line: "dsh-check: error: ...").
// The file formats: docs/design.md#schedules-as-files-json-svg-dsh-plan and
// the JSON Schemas in docs/schema/.
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "dsh/dsh.hpp"
#include "dsh/json.hpp"

namespace {

void write_report(const std::string& path, const nlohmann::json& report) {
  if (path.empty()) return;
  std::ofstream f(path, std::ios::binary);
  if (!f) throw dsh::error(-1, "--json", path, "cannot open for writing");
  f << report.dump(1) << "\n";
  if (!f) throw dsh::error(-1, "--json", path, "write failed");
}

int run(int argc, char** argv) {
  CLI::App app{"dsh-check: check a compositing schedule against its layout, exactly"};
  std::string layout_file, schedule_file, report_file;
  app.add_option("--layout", layout_file, "layout JSON file")->required();
  app.add_option("--schedule", schedule_file, "schedule JSON file")->required();
  app.add_option("--json", report_file, "also write the verdict as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "dsh-check: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  const dsh::layout l = dsh::read_layout(layout_file);
  const dsh::schedule s = dsh::read_schedule(schedule_file);
  nlohmann::json report{{"layout", layout_file}, {"schedule", schedule_file}};
  try {
    dsh::validate(l, s);
  } catch (const dsh::schedule_error& e) {
    report["valid"] = false;
    report["error"] = e.what();
    std::cout << "dsh-check: INVALID: " << e.what() << "\n";
    if (e.has_pixel()) {
      const dsh::pixel_explanation px = dsh::explain_pixel(l, s, e.pixel_x(), e.pixel_y());
      report["explanation"] = dsh::to_json(px);
      std::cout << "what happens to that pixel, step by step (contribution i is the i-th rank from the front):\n"
                << dsh::to_text(px);  // ends with "rule broken: ..."
    }
    write_report(report_file, report);
    return 1;
  }
  report["valid"] = true;
  const dsh::schedule_stats st = dsh::compute_stats(s);
  std::cout << "dsh-check: valid: " << s.method << ", " << l.size() << " ranks, " << l.width << "x" << l.height << ", "
            << st.tasks << " tasks in " << st.stages
            << " stages: every pixel's owner holds all its contributions, "
            << (s.ordered ? "in visibility order" : "in any order (an unordered schedule)") << ", each once\n";
  write_report(report_file, report);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "dsh-check: error: " << e.what() << "\n";
  }
  return 2;
}
