// Built against the installed package's base target alone (dsh::dsh: no GLM,
// no MPI, no JSON): the umbrella header compiles, tiles cover the screen.
#include <dsh/dsh.hpp>

#include <cstdint>
#include <cstdio>

int main() {
  const dsh::tiling tiles(64, 48, 4, 3);
  std::int64_t area = 0;
  for (int d = 0; d < tiles.count(); ++d) area += dsh::intersect(tiles.tile(d), tiles.screen()).area();
  if (area != tiles.screen().area()) {
    std::fprintf(stderr, "consumer-base: tiles cover %lld of %lld pixels\n", (long long)area,
                 (long long)tiles.screen().area());
    return 1;
  }
  std::printf("consumer-base ok: dsh %d.%d.%d, %d tiles\n", dsh::version_major, dsh::version_minor,
              dsh::version_patch, tiles.count());
}
