// Built against the installed package (dsh::dsh, dsh::json, dsh::scene): plans a
// block grid's schedule, validates it and prints it as JSON.
#include <dsh/dsh.hpp>
#include <dsh/json.hpp>
#include <dsh/scene.hpp>
#include <iostream>

static_assert(dsh::version_major == DSH_PACKAGE_VERSION_MAJOR && dsh::version_minor == DSH_PACKAGE_VERSION_MINOR &&
                  dsh::version_patch == DSH_PACKAGE_VERSION_PATCH,
              "dsh/version.hpp differs from the package version (dshConfigVersion.cmake)");

int main() {
  const dsh::box b{{0, 0, 0}, {1, 1, 1}};
  const dsh::layout l = dsh::block_layout(dsh::uniform_grid(b, 2, 2, 2), dsh::orbit_camera(b.lo, b.hi, 64, 64, dsh::orbit{20, 10}));
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 4, .tile_rows = 4});
  dsh::validate(l, s);
  std::cout << "consumer ok: dsh " << dsh::version_major << "." << dsh::version_minor << ", "
            << dsh::to_json(s)["stats"]["stages"] << " stages\n";
}
