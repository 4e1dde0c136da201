// make_seeds DIR — writes the seed inputs of the targets whose inputs dsh
// itself produces, so the fuzzers start from what is really sent and read:
//   DIR/wire:          messages built by dsh's own encoder for each wire
//                      format, region set and encoding, and gather messages
//                      with their trailers (framing: wire_input.hpp);
//   DIR/layout_json:   layouts as dsh-plan --layout-out writes them;
//   DIR/schedule_json: every method's schedule of fixed_layout.hpp.
// (reference/../make_seeds.py writes the volume and scene files.)
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dsh/convert.hpp"
#include "dsh/dsh.hpp"
#include "dsh/json.hpp"
#include "dsh/scene.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/wire.hpp"
#include "fixed_layout.hpp"
#include "wire_input.hpp"

namespace {

int written = 0;

void write_text(const std::string& dir, const std::string& text) {
  std::ofstream out(dir + "/seed-" + std::to_string(written++), std::ios::binary);
  out << text;
}

void write_seed(const std::string& dir, const std::vector<std::uint8_t>& head, const dsh::byte_buffer& msg) {
  std::ofstream out(dir + "/seed-" + std::to_string(written++), std::ios::binary);
  out.write(reinterpret_cast<const char*>(head.data()), std::streamsize(head.size()));
  out.write(reinterpret_cast<const char*>(msg.data()), std::streamsize(msg.size()));
}

template <dsh::pixel_format Wire>
void seeds(const std::string& dir, int format) {
  const dsh::rect screen{0, 0, dsh_fuzz::screen_size, dsh_fuzz::screen_size};
  // A sparse partial: translucent pixels on a band, the rest transparent.
  dsh::image<dsh::rgba32f> partial(screen);
  for (int y = 0; y < screen.y1; ++y)
    for (int x = 0; x < screen.x1; ++x)
      if ((x + 2 * y) % 11 < 4) partial.at(x, y) = dsh::rgba32f{0.25f, 0.125f, 0.0625f, 0.5f};
  dsh::image<Wire> final_image(screen);
  dsh::convert<Wire, dsh::rgba32f>(partial.pixels(), final_image.pixels());
  const std::vector<std::vector<dsh::rect>> sets = {
      {}, {dsh::rect{0, 0, 8, 8}}, {dsh::rect{3, 5, 20, 9}, dsh::rect{40, 40, 64, 64}},
      {dsh::rect{0, 0, 1, 1}, dsh::rect{10, 0, 42, 32}, dsh::rect{63, 63, 64, 64}}};
  std::vector<Wire> scratch;
  dsh::byte_buffer msg;
  for (const auto& regions : sets)
    for (const dsh::encoding e : dsh::all_encodings) {
      dsh::build_message<Wire, dsh::rgba32f>(msg, partial.const_view(), regions, e, scratch);
      write_seed(dir, dsh_fuzz::header(format, regions.size() % 2 == 1, false, regions), msg);
      if (regions.empty()) continue;
      dsh::build_message<Wire, Wire>(msg, final_image.const_view(), regions, e, scratch);
      dsh::mpi::detail::append_region_trailer(msg, regions);
      write_seed(dir, dsh_fuzz::header(format, false, true, regions), msg);
    }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  for (const char* sub : {"wire", "layout_json", "schedule_json"}) std::filesystem::create_directories(dir + "/" + sub);
  seeds<dsh::rgba32f>(dir + "/wire", 0);
  seeds<dsh::rgba16f>(dir + "/wire", 1);
  seeds<dsh::rgba8>(dir + "/wire", 2);
  // Layouts: the fixed one, and block grids seen by a camera, with and
  // without per-tile rects.
  const dsh::layout fixed = dsh_fuzz::fixed_layout();
  write_text(dir + "/layout_json", dsh::to_json(fixed).dump());
  for (const int g : {1, 2}) {
    const dsh::box b{{0, 0, 0}, {32, 32, 16}};
    dsh::orbit o;
    o.azimuth_deg = 30;
    o.elevation_deg = 20;
    const dsh::layout l = dsh::block_layout(dsh::uniform_grid(b, g, g, 2), dsh::orbit_camera(b.lo, b.hi, 48, 32, o));
    write_text(dir + "/layout_json", dsh::to_json(l).dump(1));
  }
  for (const dsh::strategy& m : dsh::strategies) {
    dsh::plan_options o;
    o.tile_columns = 2;
    o.tile_rows = 2;
    write_text(dir + "/schedule_json", dsh::to_json(dsh::make_plan(m, fixed, o)).dump());
  }
  std::printf("make_seeds: %d seeds in %s\n", written, argv[1]);
  return 0;
}
