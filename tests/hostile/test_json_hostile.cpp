// Hostile JSON (dsh/json.hpp): nesting 100k deep, duplicate keys, numbers
// past int64/uint64/double, wrong types, and the seeded generator's mutated
// layouts and schedules. Every case ends in a result or one dsh::error
// naming the field and value, never a signal or a raw nlohmann message.
#include <catch2/catch.hpp>

#include <string>

#include "dsh/dsh.hpp"
#include "dsh/json.hpp"
#include "expect_error.hpp"
#include "hostile.hpp"

namespace {

using dsh_hostile::error_from;

}  // namespace

TEST_CASE("JSON nested 100k deep is a parse_error and no stack overflow", "[hostile][json]") {
  for (const std::string& text :
       {std::string(100000, '[') + std::string(100000, ']'), [] {
          std::string t;
          for (int i = 0; i < 100000; ++i) t += "{\"a\":";
          return t + "1" + std::string(100000, '}');
        }(),
        R"({"screen": )" + std::string(100000, '[') + std::string(100000, ']') + R"(, "ranks": []})"}) {
    CHECK_THROWS_MATCHES(dsh::parse_json_text(text, "deep.json"), dsh::parse_error,
                         Catch::Matchers::Predicate<dsh::parse_error>([](const dsh::parse_error& e) {
                           return e.field() == "deep.json" &&
                                  e.problem().rfind("JSON nested deeper than 64 levels (at ", 0) == 0 &&
                                  e.problem().size() < 160;
                         }));
  }
  // 64 levels are fine.
  CHECK_NOTHROW(dsh::parse_json_text(std::string(64, '[') + std::string(64, ']'), "ok.json"));
}

TEST_CASE("shown() prints a deep or huge value in 60 characters without dumping it", "[hostile][json]") {
  nlohmann::json deep = 1;
  for (int i = 0; i < 200000; ++i) deep = nlohmann::json::array({std::move(deep)});
  const std::string s = dsh::detail::shown(deep);
  CHECK(s == std::string(57, '[') + "...");
  nlohmann::json big = nlohmann::json::array();
  for (int i = 0; i < 1000000; ++i) big.push_back(i);
  CHECK(dsh::detail::shown(big) == "[0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,...");
  // Short values print exactly as dump() does.
  for (const char* text : {R"([0,0,17,8])", R"("wide")", R"({"a":[1,2.5,null],"b":"x\"y"})", "-0.0", "18446744073709551615",
                           R"("\u00e9\u00e9\u00e9")"}) {
    const nlohmann::json j = nlohmann::json::parse(text);
    CHECK(dsh::detail::shown(j) == j.dump());
  }
  // A cut inside a UTF-8 sequence does not throw.
  CHECK_NOTHROW(dsh::detail::shown(nlohmann::json(std::string(59, 'a') + "\xc3\xa9\xc3\xa9")));
}

TEST_CASE("duplicate JSON keys are rejected naming the member", "[hostile][json]") {
  const dsh::error top = error_from([] { (void)dsh::parse_json_text(R"({"screen": [4, 4], "screen": [8, 8], "ranks": []})", "l.json"); });
  CHECK(std::string(top.what()) == "l.json: screen: duplicate key (this object has \"screen\" twice; each key may appear once)");
  const dsh::error inner =
      error_from([] { (void)dsh::parse_json_text(R"({"screen": [4, 4], "ranks": [{"rect": null, "order": 0, "order": 1}]})", "l.json"); });
  CHECK(inner.field() == "l.json: ranks[0].order");
  // Equal keys in different objects are fine.
  CHECK_NOTHROW(dsh::parse_json_text(R"([{"a": 1}, {"a": 2}, {"b": {"a": 3}}])", "ok.json"));
}

TEST_CASE("numbers past int / int64 / uint64 / double are named and never wrapped", "[hostile][json]") {
  auto layout_with_order = [](const std::string& number) {
    return error_from([&] {
      (void)dsh::layout_from_json(dsh::parse_json_text(R"({"screen": [4, 4], "ranks": [{"rect": null, "order": )" + number + "}]}", "l.json"));
    });
  };
  for (const char* n : {"18446744073709551615", "9223372036854775808", "2147483648", "-2147483649", "-9223372036854775808"}) {
    const dsh::error e = layout_with_order(n);
    CHECK(std::string(e.what()) == std::string("rank 0: ranks[0].order = ") + n + ": integer out of range");
  }
  // Past uint64, JSON numbers become doubles: not an integer.
  CHECK_THAT(layout_with_order("18446744073709551616").problem(), Catch::Equals("expected an integer"));
  const dsh::error e400 = layout_with_order("1e400");
  CHECK(e400.field() == "l.json");
  CHECK(e400.problem() == "malformed JSON: number overflow parsing '1e400' (numbers must fit in a double) (in ranks[0].order)");
  CHECK(std::string(e400.what()).find("json.exception") == std::string::npos);
}

// Layout and schedule JSON from the generator: truncated, nested, duplicated,
// retyped and re-numbered. Every one parses and plans, or throws dsh::error
// with a one-line message free of nlohmann's raw text.
TEST_CASE("hostile JSON layouts and schedules end in a result or one dsh::error", "[hostile][json][generator]") {
  const int count = dsh_hostile::cases(600);
  int accepted = 0, refused = 0;
  for (int i = 0; i < count; ++i) {
    const std::uint64_t seed = dsh_hostile::base_seed() + 5000 + std::uint64_t(i);
    INFO("DSH_HOSTILE_SEED=" << seed << " (case " << i << ")");
    dsh_hostile::rng r(seed);
    const dsh::layout base = dsh_hostile::hostile_layout(r, 8, 24);
    const bool schedule_case = r.chance(0.4);
    const dsh::schedule planned = dsh::make_plan(dsh::method::dsh_rf, base, {r.in(1, std::min(base.width, 4)), 1, {}});
    const std::string text =
        dsh_hostile::hostile_json_text(r, schedule_case ? dsh::to_json(planned) : dsh::to_json(base));
    try {
      const nlohmann::json j = dsh::parse_json_text(text, "hostile.json");
      if (schedule_case) {
        const dsh::schedule s = dsh::schedule_from_json(j);
        dsh::validate(base, s);
      } else {
        const dsh::layout l = dsh::layout_from_json(j);
        for (const dsh::strategy& m : dsh::strategies) dsh::validate(l, dsh::make_plan(m, l, {1, 1, {}}));
      }
      ++accepted;
    } catch (const dsh::error& e) {
      const std::string what = e.what();
      INFO(what);
      CHECK(what.find("json.exception") == std::string::npos);
      CHECK(what.find('\n') == std::string::npos);
      CHECK(what.size() < 400);
      ++refused;
    }
  }
  INFO("accepted " << accepted << ", refused " << refused);
  CHECK(refused > count / 2);
  CHECK(accepted > 0);
}
