// A compositor of this project's own (front to back, one rank after another,
// in plain float arithmetic), checked with dsh::testing's serial property;
// and a broken one, which the property must reject. Exit 0 when both happen.
#include <cstdio>
#include <vector>

#include <dsh/testing.hpp>

namespace {

dsh::image<dsh::rgba32f> my_composite(const dsh::layout& l, const std::vector<dsh::image<dsh::rgba32f>>& partials, bool broken) {
  dsh::image<dsh::rgba32f> out(l.width, l.height);
  for (auto& p : out.pixels()) p = {0, 0, 0, 0};
  std::vector<int> by_position(static_cast<std::size_t>(l.size()));
  for (int q = 0; q < l.size(); ++q) by_position[std::size_t(l.order[std::size_t(q)])] = q;
  if (broken && l.size() > 1) std::swap(by_position[0], by_position[1]);  // the two front layers swapped
  for (int q : by_position) {
    const dsh::rect r = l.rects[std::size_t(q)];
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        dsh::rgba32f& acc = out.view().at(x, y);
        const dsh::rgba32f s = partials[std::size_t(q)].const_view().at(x, y);
        const float t = 1 - acc.a;
        acc = {acc.r + t * s.r, acc.g + t * s.g, acc.b + t * s.b, acc.a + t * s.a};
      }
  }
  return out;
}

}  // namespace

int main() {
  const bool right = dsh::testing::check_compositor<dsh::rgba32f>(
      "this project's compositor", [](const auto& l, const auto& p) { return my_composite(l, p, false); });
  const bool wrong = dsh::testing::check_compositor<dsh::rgba32f>(
      "this project's compositor with its two front layers swapped", [](const auto& l, const auto& p) { return my_composite(l, p, true); });
  std::printf("correct compositor: %s; broken one: %s\n", right ? "passed" : "FAILED", wrong ? "passed (WRONG)" : "rejected");
  return right && !wrong ? 0 : 1;
}
