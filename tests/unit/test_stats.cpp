// Schedule statistics (dsh/stats.hpp).
#include <catch2/catch.hpp>

#include "dsh/plan.hpp"
#include "dsh/stats.hpp"

TEST_CASE("statistics count tasks, messages and pixels per rank", "[stats]") {
  dsh::schedule s;
  s.ranks = 3;
  s.tile_columns = 2;
  s.tile_rows = 1;
  s.tasks = {{0, 0, 1, 0, {0, 0, 2, 2}, false},   // 4 px
             {1, 0, 1, 0, {5, 0, 6, 3}, false},   // same (src, dst, stage): one message
             {1, 1, 2, 0, {5, 0, 7, 1}, true},    // 2 px
             {0, 1, 1, 2, {0, 0, 1, 1}, false}};  // 1 px
  const dsh::schedule_stats st = dsh::compute_stats(s);
  CHECK(st.stages == 2);
  CHECK(st.tasks == 4);
  CHECK(st.messages == 3);
  CHECK(st.total_pixels == 10);
  CHECK(st.pixels_sent == std::vector<std::int64_t>{0, 8, 2});
  CHECK(st.pixels_received == std::vector<std::int64_t>{9, 0, 1});
  CHECK(st.messages_sent == std::vector<std::int64_t>{0, 2, 1});
  CHECK(st.messages_received == std::vector<std::int64_t>{2, 0, 1});
  CHECK(st.tile_stages == std::vector<int>{2, 2});
  CHECK(st.max_tile_stages == 2);
  CHECK(st.pixels_sent_summary.max == 8);
  CHECK(st.pixels_sent_summary.mean == Approx(10.0 / 3));
}
