// Half-open rects (dsh/rect.hpp).
#include <catch2/catch.hpp>

#include "dsh/rect.hpp"

using dsh::rect;

TEST_CASE("rects are half-open", "[rect]") {
  const rect r{2, 3, 5, 7};
  CHECK(r.width() == 3);
  CHECK(r.height() == 4);
  CHECK(r.area() == 12);
  CHECK(r.contains(2, 3));
  CHECK_FALSE(r.contains(5, 3));  // x1 is outside
  CHECK_FALSE(r.contains(2, 7));  // y1 is outside
  CHECK(r.contains(4, 6));
  CHECK(rect{}.empty());
  CHECK(rect{3, 3, 3, 9}.empty());
  CHECK(rect{5, 0, 2, 4}.empty());  // inverted counts as empty here; layouts reject it
  CHECK(rect{5, 0, 2, 4}.area() == 0);
}

TEST_CASE("intersect and unite", "[rect]") {
  CHECK(dsh::intersect(rect{0, 0, 4, 4}, rect{2, 1, 6, 3}) == rect{2, 1, 4, 3});
  CHECK(dsh::intersect(rect{0, 0, 4, 4}, rect{4, 0, 6, 4}) == rect{});  // touching edges share no pixel
  CHECK(dsh::intersect(rect{0, 0, 4, 4}, rect{10, 10, 12, 12}) == rect{});
  CHECK(dsh::unite(rect{0, 0, 2, 2}, rect{5, 1, 6, 8}) == rect{0, 0, 6, 8});
  CHECK(dsh::unite(rect{}, rect{5, 1, 6, 8}) == rect{5, 1, 6, 8});
  CHECK(dsh::unite(rect{5, 1, 6, 8}, rect{3, 3, 3, 3}) == rect{5, 1, 6, 8});
  CHECK(dsh::unite(rect{}, rect{}) == rect{});
  CHECK(dsh::overlaps(rect{0, 0, 2, 2}, rect{1, 1, 3, 3}));
  CHECK(rect{0, 0, 10, 10}.contains(rect{2, 2, 10, 10}));
  CHECK_FALSE(rect{0, 0, 10, 10}.contains(rect{2, 2, 11, 10}));
  CHECK(rect{0, 0, 1, 1}.contains(rect{}));
  CHECK(dsh::to_string(rect{1, 2, 3, 4}) == "[1,2,3,4]");
}

TEST_CASE("rect operations agree with pixel sets", "[rect]") {
  for (int a = 0; a < 200; ++a) {
    const rect r{a % 5, (a / 5) % 4, (a % 7) + 1, (a % 3) + 2}, s{(a / 3) % 6, a % 4, (a / 7) % 8, (a / 2) % 5 + 1};
    const rect i = dsh::intersect(r, s), u = dsh::unite(r, s);
    for (int y = -1; y < 10; ++y)
      for (int x = -1; x < 10; ++x) {
        REQUIRE(i.contains(x, y) == (r.contains(x, y) && s.contains(x, y)));
        if (r.contains(x, y) || s.contains(x, y)) REQUIRE(u.contains(x, y));
      }
  }
}
