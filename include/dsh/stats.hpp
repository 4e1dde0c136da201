// dsh/stats.hpp — what a schedule costs: stages, messages and pixels per rank.
//
// A message is one (src, dst, stage) triple: the MPI engine sends all of a
// pair's regions for a stage in one message. Pixels are counted per task
// region (what is sent before any active-pixel encoding).
#pragma once

#include <algorithm>
#include <cstdint>
#include <tuple>
#include <vector>

#include "dsh/schedule.hpp"

namespace dsh {

struct summary {
  double max = 0;
  double mean = 0;
};

template <class T>
[[nodiscard]] summary summarize(const std::vector<T>& v) {
  summary s;
  if (v.empty()) return s;
  double total = 0;
  s.max = double(v.front());
  for (const T& x : v) {
    total += double(x);
    s.max = std::max(s.max, double(x));
  }
  s.mean = total / double(v.size());
  return s;
}

struct schedule_stats {
  int ranks = 0;
  int stages = 0;                 // 1 + largest stage index
  int tiles = 1;                  // D
  std::vector<int> tile_stages;   // per tile: distinct stages with tasks in it
  int max_tile_stages = 0;
  std::int64_t tasks = 0;
  std::int64_t messages = 0;      // distinct (src, dst, stage)
  std::int64_t total_pixels = 0;  // sum of all task regions
  std::vector<std::int64_t> pixels_sent, pixels_received;      // per rank
  std::vector<std::int64_t> messages_sent, messages_received;  // per rank
  summary pixels_sent_summary, pixels_received_summary, messages_sent_summary, messages_received_summary;
};

[[nodiscard]] inline schedule_stats compute_stats(const schedule& s) {
  schedule_stats st;
  st.ranks = s.ranks;
  st.stages = s.stage_count();
  st.tiles = s.tile_columns * s.tile_rows;
  st.tasks = std::int64_t(s.tasks.size());
  const std::size_t n = std::size_t(std::max(s.ranks, 0));
  st.pixels_sent.assign(n, 0);
  st.pixels_received.assign(n, 0);
  st.messages_sent.assign(n, 0);
  st.messages_received.assign(n, 0);
  std::vector<std::tuple<int, int, int>> pairs;
  std::vector<std::pair<int, int>> tile_stage;
  pairs.reserve(s.tasks.size());
  tile_stage.reserve(s.tasks.size());
  for (const task& t : s.tasks) {
    const std::int64_t px = t.region.area();
    st.total_pixels += px;
    if (std::size_t(t.src) < n) st.pixels_sent[std::size_t(t.src)] += px;
    if (std::size_t(t.dst) < n) st.pixels_received[std::size_t(t.dst)] += px;
    pairs.emplace_back(t.stage, t.src, t.dst);
    tile_stage.emplace_back(t.tile, t.stage);
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  st.messages = std::int64_t(pairs.size());
  for (const auto& [stage, src, dst] : pairs) {
    if (std::size_t(src) < n) ++st.messages_sent[std::size_t(src)];
    if (std::size_t(dst) < n) ++st.messages_received[std::size_t(dst)];
  }
  std::sort(tile_stage.begin(), tile_stage.end());
  tile_stage.erase(std::unique(tile_stage.begin(), tile_stage.end()), tile_stage.end());
  st.tile_stages.assign(std::size_t(std::max(st.tiles, 1)), 0);
  for (const auto& [tile, stage] : tile_stage)
    if (tile >= 0 && tile < st.tiles) ++st.tile_stages[std::size_t(tile)];
  st.max_tile_stages = st.tile_stages.empty() ? 0 : *std::max_element(st.tile_stages.begin(), st.tile_stages.end());
  st.pixels_sent_summary = summarize(st.pixels_sent);
  st.pixels_received_summary = summarize(st.pixels_received);
  st.messages_sent_summary = summarize(st.messages_sent);
  st.messages_received_summary = summarize(st.messages_received);
  return st;
}

}  // namespace dsh
