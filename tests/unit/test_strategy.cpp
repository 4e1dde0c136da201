// The strategy table (dsh/plan.hpp, dsh/strategy.hpp) and extending dsh: a
// toy method and a toy operator, defined outside the library
// (tests/support/toys.hpp), run through every pure engine and tool.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "dsh/bounds.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/deliver.hpp"
#include "dsh/json.hpp"
#include "dsh/plan.hpp"
#include "dsh/serial/execute.hpp"
#include "dsh/serial/front_to_back.hpp"
#include "dsh/stats.hpp"
#include "dsh/svg.hpp"
#include "dsh/validate.hpp"
#include "support/toys.hpp"

namespace {

dsh::layout four_ranks() {
  return dsh::layout{.width = 24, .height = 16, .order = {2, 0, 3, 1},
                     .rects = {{0, 0, 14, 10}, {4, 2, 24, 16}, {0, 8, 12, 16}, {8, 0, 24, 9}}};
}

std::vector<dsh::image<dsh::rgba32f>> partials(const dsh::layout& l) {
  std::vector<dsh::image<dsh::rgba32f>> p;
  for (int q = 0; q < l.size(); ++q) {
    dsh::image<dsh::rgba32f> img(l.rects[std::size_t(q)]);
    int i = 0;
    for (auto& px : img.pixels()) {
      const float a = 0.1f + 0.2f * float((q + i++) % 4);
      px = {a * 0.5f, a * 0.25f * float(q % 2), a * 0.125f * float(q), a};
    }
    p.push_back(std::move(img));
  }
  return p;
}

}  // namespace

TEST_CASE("the strategy table: every row plans, names itself and parses its parameters", "[strategy]") {
  CHECK(std::size(dsh::strategies) == 6);
  CHECK(dsh::method::dsh_rf.tiled);
  CHECK_FALSE(dsh::method::bswap.tiled);
  dsh::plan_options o;
  dsh::set_parameter(dsh::method::dsh_rf, "tiles", "4x2", o);
  CHECK((o.tile_columns == 4 && o.tile_rows == 2));
  dsh::set_parameter(dsh::method::radixk, "k", "2,2", o);
  CHECK(o.k == std::vector<int>{2, 2});
  CHECK_THROWS_WITH(dsh::set_parameter(dsh::method::bswap, "tiles", "4x4", o),
                    Catch::Contains("bswap takes no such parameter (it takes none)"));
  CHECK_THROWS_WITH(dsh::set_parameter(dsh::method::radixk, "k", "2,x", o), Catch::Contains("k = 2,x"));
  CHECK_THROWS_WITH(dsh::set_parameter(dsh::method::direct, "tiles", "0x3", o), Catch::Contains("tiles = 0x3"));
  const dsh::layout l = four_ranks();
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 3, .tile_rows = 2, .k = {2, 2}});
    INFO(m.name);
    CHECK(s.method == m.name);
    CHECK((s.tile_columns == (m.tiled ? 3 : 1) && s.tile_rows == (m.tiled ? 2 : 1)));
    CHECK(s.parameters == (m.tiled ? "tiles=3x2" : m.name == "radixk" ? "k=2,2" : ""));
    CHECK_NOTHROW(dsh::validate(l, s));
  }
}

TEST_CASE("a toy method defined outside dsh runs through every engine, the validator and the tools", "[strategy]") {
  const dsh::layout l = four_ranks();
  const auto p = partials(l);
  const dsh::schedule s = dsh::make_plan(dsh_test::sequential, l);
  CHECK(s.method == "sequential");
  CHECK(s.stage_count() == 3);
  CHECK_NOTHROW(dsh::validate(l, s));
  // The in-process engine, both fills, both encodings, two wire formats.
  const auto reference = dsh::serial::composite_front_to_back(l, p);
  for (const dsh::encoding e : dsh::all_encodings) {
    const auto out = dsh::serial::composite(l, s, p, {.encoding = e});
    const auto partial_fill = dsh::serial::composite(l, s, p, {.encoding = e, .partial_fill = true});
    CHECK(out == partial_fill);
    for (std::size_t i = 0; i < out.pixels().size(); ++i)
      REQUIRE(std::abs(out.pixels()[i].a - reference.pixels()[i].a) <= 1e-6f);
    const auto narrow = dsh::serial::composite<dsh::rgba32f, dsh::rgba16f>(l, s, p, {.encoding = e});
    CHECK(narrow.bounds() == l.screen());
  }
  // deliver_to reads the schedule only: reshaped for a root, still valid, same image.
  for (int root = 0; root < l.size(); ++root) {
    const dsh::schedule d = dsh::deliver_to(l, s, root);
    CHECK_NOTHROW(dsh::validate(l, d));
    CHECK(dsh::serial::composite(l, d, p) == dsh::serial::composite(l, s, p));
  }
  // Statistics, the cost model, JSON and SVG.
  CHECK(dsh::compute_stats(s).messages == 3);
  const auto estimates = dsh::estimate_tilings(dsh_test::sequential, l, {1e-6, 1e-9, 1e-9, 0}, 16);
  CHECK(estimates.size() == 1);  // it does not tile: one candidate
  const nlohmann::json j = dsh::to_json(s);
  CHECK(j["method"] == "sequential");
  CHECK(dsh::schedule_from_json(j) == s);
  CHECK(dsh::schedule_svg(l, s).find("sequential") != std::string::npos);
}

TEST_CASE("a toy operator is a policy type: every engine composites with it", "[strategy][blend]") {
  const dsh::layout l = four_ranks();
  const auto p = partials(l);
  // The per-pixel maximum over the partials, computed directly.
  dsh::image<dsh::rgba32f> want(l.width, l.height);
  for (const auto& img : p)
    for (int y = img.bounds().y0; y < img.bounds().y1; ++y)
      for (int x = img.bounds().x0; x < img.bounds().x1; ++x) want.at(x, y) = dsh_test::max_blend::max_of(want.at(x, y), img.at(x, y));
  std::vector<dsh::image_view<const dsh::rgba32f>> views;
  for (const auto& img : p) views.push_back(img.const_view());
  for (const dsh::strategy& m : dsh::strategies) {
    const dsh::schedule s = dsh::make_plan(m, l, {.tile_columns = 2, .tile_rows = 2});
    INFO(m.name);
    for (const dsh::encoding e : dsh::all_encodings) {
      const auto got = dsh::serial::composite<dsh::rgba32f, dsh::rgba32f, dsh::rgba32f, dsh_test::max_blend>(
          l, s, std::span<const dsh::image_view<const dsh::rgba32f>>(views), {.encoding = e, .partial_fill = true});
      CHECK(got == want);
    }
  }
  // Over is not order-independent: the same engines give a different image.
  const dsh::schedule s = dsh::make_plan(dsh::method::dsh_rf, l, {.tile_columns = 2, .tile_rows = 2});
  CHECK_FALSE(dsh::serial::composite(l, s, p) == want);
  CHECK(dsh::active_bounds<dsh_test::max_blend>(p[0].const_view()) == l.rects[0]);
}
