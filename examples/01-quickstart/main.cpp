// Plans a DSH schedule for four made-up partial images, checks it, runs it in
// process and compares it with the plain front-to-back composite.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <dsh/dsh.hpp>

int main() {
  dsh::layout layout{.width = 64, .height = 48, .order = {2, 0, 3, 1},  // visibility position per rank
                     .rects = {{0, 0, 40, 30}, {10, 5, 64, 48}, {0, 20, 30, 48}, {20, 0, 64, 25}}};
  std::vector<dsh::image<dsh::rgba32f>> partials;  // one premultiplied partial image per rank
  for (int q = 0; q < 4; ++q) {
    dsh::image<dsh::rgba32f> img(layout.rects[q]);
    for (auto& p : img.pixels()) p = {0.1f * float(q), 0.05f, 0.2f, 0.3f};
    partials.push_back(std::move(img));
  }
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, layout, {.tile_columns = 4, .tile_rows = 4});
  dsh::validate(layout, s);  // exact check of every pixel's compositing order
  const auto result = dsh::serial::composite(layout, s, partials);
  const auto reference = dsh::serial::composite_front_to_back(layout, partials);
  float worst = 0;
  for (std::size_t i = 0; i < result.pixels().size(); ++i)
    worst = std::max(worst, std::abs(result.pixels()[i].a - reference.pixels()[i].a));
  const auto st = dsh::compute_stats(s);
  // Both are within composite_error_bound of the exact composite, so they differ by at most twice it.
  const double bound = 2 * dsh::composite_error_bound<dsh::rgba32f>(4);
  std::printf("%d stages, %lld messages, max alpha difference %g %s %g\n", st.stages, (long long)st.messages, worst,
              worst <= bound ? "<=" : "> BOUND", bound);
  return worst <= bound ? 0 : 1;
}
