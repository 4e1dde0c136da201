// Messages on the wire (dsh/wire.hpp): raw and active-pixel pieces.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "dsh/receive.hpp"
#include "dsh/wire.hpp"
#include "dsh/zbuffer.hpp"

namespace {
dsh::image<dsh::rgba32f> sparse_image() {
  dsh::image<dsh::rgba32f> img(dsh::rect{0, 0, 10, 6});
  img.at(3, 1) = {0.5f, 0, 0, 0.5f};
  img.at(4, 1) = {0, 0.25f, 0, 0.25f};
  img.at(9, 5) = {0.1f, 0.1f, 0.1f, 1};
  return img;
}
}  // namespace

TEST_CASE("active runs are used when smaller and composite like raw", "[wire]") {
  const auto img = sparse_image();
  const std::vector<dsh::rect> regions{{0, 0, 10, 6}, {2, 1, 6, 2}};
  std::vector<dsh::rgba32f> scratch;
  dsh::byte_buffer raw, runs;
  dsh::build_message<dsh::rgba32f, dsh::rgba32f>(raw, img.const_view(), regions, dsh::encoding::raw, scratch);
  dsh::build_message<dsh::rgba32f, dsh::rgba32f>(runs, img.const_view(), regions, dsh::encoding::active_runs, scratch);
  CHECK(raw.size() == dsh::max_message_bytes<dsh::rgba32f>(regions));
  CHECK(raw.size() == 4 + 8 + 60 * 16 + 8 + 4 * 16);
  CHECK(runs.size() < raw.size());
  const auto pr = dsh::parse_message<dsh::rgba32f>(raw, regions);
  const auto pa = dsh::parse_message<dsh::rgba32f>(runs, regions);
  REQUIRE(pa.size() == 2);
  CHECK(pa[0].kind == dsh::encoding::active_runs);
  // Composite both into the same background, in front and behind: identical.
  for (bool front : {true, false}) {
    dsh::image<dsh::rgba32f> a(dsh::rect{0, 0, 10, 6}), b(dsh::rect{0, 0, 10, 6});
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 10; ++x) a.at(x, y) = b.at(x, y) = {0.05f * float(x % 3), 0, 0.1f, 0.2f};
    for (std::size_t i = 0; i < 2; ++i) {
      dsh::composite_piece<dsh::rgba32f, dsh::rgba32f>(a.view(), pr[i], front);
      dsh::composite_piece<dsh::rgba32f, dsh::rgba32f>(b.view(), pa[i], front);
    }
    CHECK(a == b);
  }
}

TEST_CASE("dense pieces stay raw; wire formats quantize", "[wire]") {
  dsh::image<dsh::rgba32f> img(dsh::rect{0, 0, 4, 4});
  for (auto& p : img.pixels()) p = {0.2f, 0.2f, 0.2f, 0.4f};
  const std::vector<dsh::rect> regions{{0, 0, 4, 4}};
  std::vector<dsh::rgba8> scratch;
  dsh::byte_buffer msg;
  dsh::build_message<dsh::rgba8, dsh::rgba32f>(msg, img.const_view(), regions, dsh::encoding::active_runs, scratch);
  CHECK(msg.size() == 4 + 8 + 16 * 4);
  const auto pieces = dsh::parse_message<dsh::rgba8>(msg, regions);
  CHECK(pieces[0].kind == dsh::encoding::raw);
  dsh::image<dsh::rgba32f> out(dsh::rect{0, 0, 4, 4});
  dsh::composite_piece<dsh::rgba32f, dsh::rgba8>(out.view(), pieces[0], true);
  CHECK(out.at(1, 1) == dsh::decode(dsh::encode<dsh::rgba8>(dsh::rgba32f{0.2f, 0.2f, 0.2f, 0.4f})));
}

TEST_CASE("messages that do not match the schedule are errors", "[wire]") {
  const auto img = sparse_image();
  const std::vector<dsh::rect> regions{{0, 0, 10, 6}};
  std::vector<dsh::rgba16f> scratch;
  dsh::byte_buffer msg;
  dsh::build_message<dsh::rgba16f, dsh::rgba32f>(msg, img.const_view(), regions, dsh::encoding::raw, scratch);
  const std::vector<dsh::rect> other{{0, 0, 10, 5}};
  CHECK_THROWS_WITH(dsh::parse_message<dsh::rgba16f>(msg, other, 3), Catch::Contains("rank 3") && Catch::Contains("raw piece size"));
  const std::vector<dsh::rect> two{{0, 0, 10, 6}, {0, 0, 1, 1}};
  CHECK_THROWS_WITH(dsh::parse_message<dsh::rgba16f>(msg, two), Catch::Contains("piece count"));
  msg.resize(msg.size() - 1);
  CHECK_THROWS_WITH(dsh::parse_message<dsh::rgba16f>(msg, regions), Catch::Contains("truncated"));
}

TEST_CASE("copy_piece writes every pixel of the region; corrupt runs are errors in both readers", "[wire]") {
  const auto img = sparse_image();
  const std::vector<dsh::rect> regions{{0, 0, 10, 6}};
  std::vector<dsh::rgba32f> scratch;
  dsh::byte_buffer msg;
  dsh::build_message<dsh::rgba32f, dsh::rgba32f>(msg, img.const_view(), regions, dsh::encoding::active_runs, scratch);
  const auto pieces = dsh::parse_message<dsh::rgba32f>(msg, regions);
  REQUIRE(pieces[0].kind == dsh::encoding::active_runs);
  dsh::image<dsh::rgba32f> out(dsh::rect{0, 0, 10, 6});
  for (auto& p : out.pixels()) p = {0.3f, 0.3f, 0.3f, 0.9f};  // stale pixels: all must be overwritten
  dsh::copy_piece<dsh::rgba32f, dsh::rgba32f>(out.view(), pieces[0]);
  CHECK(out == img);

  // Hand-made payloads: [skip][count] headers then count pixels.
  auto piece_of = [](std::vector<std::uint32_t> words, std::size_t pixels) {
    auto bytes = std::make_shared<std::vector<std::byte>>(words.size() * 4 + pixels * sizeof(dsh::rgba32f));
    std::memcpy(bytes->data(), words.data(), words.size() * 4);
    return std::make_pair(bytes, dsh::piece_view{dsh::rect{0, 0, 10, 6}, dsh::encoding::active_runs, bytes->data(), bytes->size()});
  };
  dsh::image<dsh::rgba32f> buf(dsh::rect{0, 0, 10, 6});
  const auto past_end = piece_of({58, 3}, 3);        // 3 pixels from 58 of 60
  const auto truncated = piece_of({0, 4}, 2);        // 4 pixels announced, 2 present
  const auto huge = piece_of({0, 0xffffffffu}, 1);   // a count that would overflow pointer arithmetic
  const auto cut_header = piece_of({5}, 0);          // 4 bytes of an 8-byte header
  for (const auto* c : {&past_end, &truncated, &huge}) {
    CHECK_THROWS_WITH((dsh::composite_piece<dsh::rgba32f, dsh::rgba32f>(buf.view(), c->second, true)), Catch::Contains("outside its region"));
    CHECK_THROWS_WITH((dsh::copy_piece<dsh::rgba32f, dsh::rgba32f>(buf.view(), c->second)), Catch::Contains("outside its region"));
  }
  CHECK_THROWS_WITH((dsh::composite_piece<dsh::rgba32f, dsh::rgba32f>(buf.view(), cut_header.second, false)), Catch::Contains("corrupt"));
  CHECK_THROWS_WITH((dsh::copy_piece<dsh::rgba32f, dsh::rgba32f>(buf.view(), cut_header.second)), Catch::Contains("corrupt"));
}

namespace {
// The encoder's scans against the scalar definition, from every start of
// rows of identity pixels and pixels with one set bit (in any byte: each
// lane of the vector path), for each wire format and the z-buffer policy.
template <class P, class Blend = dsh::over_blend>
void check_identity_scans(std::uint32_t seed) {
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t n = std::size_t(rng() % 70);
    std::vector<P> row(n, Blend::template identity<P>());
    const unsigned density = rng() % 4;  // 0: all identity ... 3: mostly set
    for (P& p : row) {
      if (rng() % 4 >= 3 - density) continue;
      unsigned char bytes[sizeof(P)];
      std::memcpy(bytes, &p, sizeof(P));
      bytes[rng() % sizeof(P)] ^= static_cast<unsigned char>(1u << (rng() % 8));
      std::memcpy(&p, bytes, sizeof(P));
    }
    for (std::size_t x = 0; x <= n; ++x) {
      std::size_t zero_end = x, live_end = x;
      while (zero_end < n && Blend::is_identity(row[zero_end])) ++zero_end;
      while (live_end < n && !Blend::is_identity(row[live_end])) ++live_end;
      REQUIRE(dsh::detail::identity_end<Blend>(row.data(), x, n) == zero_end);
      REQUIRE(dsh::detail::active_end<Blend>(row.data(), x, n) == live_end);
    }
  }
}
}  // namespace

TEST_CASE("the active-runs scans agree with is_identity on every pixel", "[wire]") {
  check_identity_scans<dsh::rgba8>(1);
  check_identity_scans<dsh::rgba16f>(2);
  check_identity_scans<dsh::rgba32f>(3);
  check_identity_scans<dsh::rgb8z24, dsh::zbuffer_blend>(4);
  // -0.0 is not the identity (over would turn it into +0.0).
  const std::vector<dsh::rgba32f> row{{}, {}, {}, {}, {}, {-0.0f, 0, 0, 0}, {}, {}};
  CHECK(dsh::detail::identity_end<dsh::over_blend>(row.data(), 0, row.size()) == 5);
  CHECK(dsh::detail::active_end<dsh::over_blend>(row.data(), 5, row.size()) == 6);
}
