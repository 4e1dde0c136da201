// libFuzzer target: a scene JSON file, as dsh-render --scene reads it
// (examples/04-volume-render/scene.hpp). Input is the file's text. What
// parses is used as dsh-render uses it: its camera, turned as the orbit
// turns it, projects a 2x2x2 block grid to the layout whose visibility
// order each rank takes.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dsh/scene.hpp"
#include "scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const dsh_render::scene s = dsh_render::parse_scene(dsh::parse_json_text(text, "scene.json"), "scene.json");
    const dsh::box b{{0, 0, 0}, {16, 12, 8}};
    const dsh::block_grid g = dsh::uniform_grid(b, 2, 2, 2);
    for (const double turn : {0.0, 15.0}) {
      dsh::orbit o = s.camera;
      o.azimuth_deg += turn;
      (void)dsh::block_layout(g, dsh::orbit_camera(b.lo, b.hi, s.width, s.height, o));
    }
  } catch (const dsh::error&) {
  }
  return 0;
}
