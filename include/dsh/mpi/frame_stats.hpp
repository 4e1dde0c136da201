// dsh/mpi/frame_stats.hpp — one frame's statistics, reduced over ranks
// (max and mean) with one MPI_Allreduce, and their JSON form. The same
// MPI_Allreduce carries whether any rank failed during the exchange or the
// gather, so that failure costs the success path nothing.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/pixel.hpp"
#include "dsh/schedule.hpp"
#include "dsh/stats.hpp"
#include "dsh/traffic.hpp"

namespace dsh::mpi {

// The same reduced values on every rank; `local` and the *_seconds are this rank's.
struct frame_stats {
  std::string method;
  std::string wire;
  std::string final_format;
  int ranks = 0;
  int stages = 0;  // the most any rank's plan has (ranks that plan their own tiles see only their stages)
  int tile_columns = 1, tile_rows = 1;  // the tiling used (the chosen one with auto tiles)
  traffic local;
  double plan_seconds = 0, exchange_seconds = 0, gather_seconds = 0, total_seconds = 0;
  summary bytes_sent, bytes_received, pixels_sent, pixels_received, messages_sent, messages_received;
  summary bytes_copied;  // between images, per rank (dsh/traffic.hpp)
  // Seconds, each reduced over ranks on its own (so plan.max + exchange.max
  // can exceed composite.max): composite = plan + exchange on one rank,
  // total = composite + gather on one rank.
  summary plan, exchange, gather, composite, total;
  // Metadata and planning (issue 11): within plan, the seconds exchanging
  // frame records and tight per-tile rects (metadata) and planning or
  // checking that last frame's plan holds (planning); the bytes of records
  // and tight rects this rank sent + received; how many ranks reused their
  // plan. Local values first, then the reduced ones.
  double metadata_seconds = 0, planning_seconds = 0;
  std::int64_t local_metadata_bytes = 0;
  bool local_plan_reused = false;
  summary metadata_bytes, metadata, planning;
  int plan_reused = 0;
  // Compute: a rank's frame (total) less the seconds it spent blocked in
  // MPI (collectives, waiting for messages): what it worked. This rank's,
  // then over ranks (max and mean), the gathering root's and the most of
  // any other rank's (root = -1 for a distributed result: then busiest_other
  // is the max). A root that works much more than the others is the frame's
  // critical path (docs/benchmarks.md reports the three).
  double compute_seconds = 0;
  int root = -1;
  summary compute;
  double compute_root = 0, compute_busiest_other = 0;

  [[nodiscard]] std::string to_json() const {
    auto num = [](double v) {
      char b[40];
      std::snprintf(b, sizeof b, "%.9g", v);
      return std::string(b);
    };
    auto sum = [&](const summary& s) { return "{\"max\":" + num(s.max) + ",\"mean\":" + num(s.mean) + "}"; };
    auto str = [](const std::string& s) { return "\"" + s + "\""; };  // names are [a-z0-9-]
    return "{\"method\":" + str(method) + ",\"wire\":" + str(wire) + ",\"final_format\":" + str(final_format) +
           ",\"ranks\":" + std::to_string(ranks) + ",\"stages\":" + std::to_string(stages) + ",\"tiles\":[" +
           std::to_string(tile_columns) + "," + std::to_string(tile_rows) + "],\"metadata_bytes\":" + sum(metadata_bytes) +
           ",\"plan_reused\":" + std::to_string(plan_reused) + ",\"bytes_sent\":" + sum(bytes_sent) +
           ",\"bytes_received\":" + sum(bytes_received) + ",\"pixels_sent\":" + sum(pixels_sent) +
           ",\"pixels_received\":" + sum(pixels_received) + ",\"messages_sent\":" + sum(messages_sent) +
           ",\"messages_received\":" + sum(messages_received) + ",\"bytes_copied\":" + sum(bytes_copied) +
           ",\"seconds\":{\"plan\":" + sum(plan) + ",\"metadata\":" + sum(metadata) + ",\"planning\":" + sum(planning) +
           ",\"exchange\":" + sum(exchange) + ",\"gather\":" + sum(gather) + ",\"composite\":" + sum(composite) +
           ",\"total\":" + sum(total) + ",\"compute\":{\"max\":" + num(compute.max) + ",\"mean\":" + num(compute.mean) +
           ",\"root\":" + num(compute_root) + ",\"busiest_other\":" + num(compute_busiest_other) + "}}}";
  }
};

// This rank's figures for a frame that ran s (the summaries come from reduce_frame_stats).
// Formats by name: the depth formats' too (dsh/depth_pixel.hpp).
[[nodiscard]] inline frame_stats local_frame_stats(std::string_view method, std::string_view wire,
                                                   std::string_view final_format, int ranks, const schedule& s,
                                                   const traffic& t, double plan_s, double exchange_s, double gather_s,
                                                   double total_s) {
  frame_stats st;
  st.method = std::string(method);
  st.wire = std::string(wire);
  st.final_format = std::string(final_format);
  st.ranks = ranks;
  st.stages = s.stage_count();
  st.tile_columns = s.tile_columns;
  st.tile_rows = s.tile_rows;
  st.local = t;
  st.plan_seconds = plan_s;
  st.exchange_seconds = exchange_s;
  st.gather_seconds = gather_s;
  st.total_seconds = total_s;
  return st;
}
[[nodiscard]] inline frame_stats local_frame_stats(std::string_view method, format wire, format final_format, int ranks,
                                                   const schedule& s, const traffic& t, double plan_s,
                                                   double exchange_s, double gather_s, double total_s) {
  return local_frame_stats(method, to_string(wire), to_string(final_format), ranks, s, t, plan_s, exchange_s, gather_s,
                           total_s);
}

namespace detail {
inline constexpr int reduced_fields = 21;  // each reduced by max, then the same by sum

// MPI user operation on blocks of 2 * reduced_fields doubles: max of the first half, sum of the second.
inline void max_then_sum(void* in, void* inout, int* len, MPI_Datatype*) {
  const double* a = static_cast<const double*>(in);
  double* b = static_cast<double*>(inout);
  for (int block = 0; block + 2 * reduced_fields <= *len; block += 2 * reduced_fields) {
    for (int i = 0; i < reduced_fields; ++i) b[block + i] = std::max(a[block + i], b[block + i]);
    for (int i = reduced_fields; i < 2 * reduced_fields; ++i) b[block + i] += a[block + i];
  }
}
}  // namespace detail

// The statistics' reduction operator (max of the first half, sum of the
// second), created once and kept by a compositor rather than made and freed
// every frame. Move-only; freed unless MPI is finalized by then.
class stats_reduction_op {
 public:
  stats_reduction_op() { detail::check(MPI_Op_create(&detail::max_then_sum, 1, &op_), "MPI_Op_create"); }
  stats_reduction_op(stats_reduction_op&& o) noexcept : op_(std::exchange(o.op_, MPI_OP_NULL)) {}
  stats_reduction_op& operator=(stats_reduction_op&& o) noexcept {
    std::swap(op_, o.op_);
    return *this;
  }
  stats_reduction_op(const stats_reduction_op&) = delete;
  stats_reduction_op& operator=(const stats_reduction_op&) = delete;
  ~stats_reduction_op() {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized && op_ != MPI_OP_NULL) MPI_Op_free(&op_);
  }
  [[nodiscard]] MPI_Op get() const noexcept { return op_; }

 private:
  MPI_Op op_ = MPI_OP_NULL;
};

// Collective: fills st's summaries from every rank's traffic and seconds
// (st's names, counts and this rank's figures must be set). If any rank
// holds a failure of its own, the lowest such rank's error is thrown on
// every rank instead (dsh/mpi/agreement.hpp). `op`: a stats_reduction_op's
// handle, or MPI_OP_NULL to create one for this call.
inline void reduce_frame_stats(MPI_Comm comm, frame_stats& st, const held_failure& failure = {}, MPI_Op op = MPI_OP_NULL) {
  int me = 0, n = 1;
  detail::check(MPI_Comm_rank(comm, &me), "MPI_Comm_rank");
  detail::check(MPI_Comm_size(comm, &n), "MPI_Comm_size");
  constexpr int fields = detail::reduced_fields;
  const traffic& t = st.local;
  // The last field, by max: n - (lowest failing rank), 0 if none failed.
  std::array<double, 2 * fields> v{double(t.bytes_sent), double(t.bytes_received), double(t.pixels_sent),
                                   double(t.pixels_received), double(t.messages_sent), double(t.messages_received),
                                   double(t.bytes_copied), st.plan_seconds, st.exchange_seconds, st.gather_seconds,
                                   st.plan_seconds + st.exchange_seconds, st.total_seconds,
                                   double(st.local_metadata_bytes), st.metadata_seconds, st.planning_seconds,
                                   st.compute_seconds, me == st.root ? 0.0 : st.compute_seconds,
                                   me == st.root ? st.compute_seconds : 0.0, st.local_plan_reused ? 1.0 : 0.0,
                                   double(st.stages), failure.own ? double(n - me) : 0.0};
  for (int i = 0; i < fields; ++i) v[std::size_t(fields + i)] = v[std::size_t(i)];
  std::array<double, 2 * fields> r{};
  std::optional<stats_reduction_op> own;
  if (op == MPI_OP_NULL) op = own.emplace().get();
  detail::check(MPI_Allreduce(v.data(), r.data(), 2 * fields, MPI_DOUBLE, op, comm), "MPI_Allreduce");
  if (const int first = n - int(r[std::size_t(fields - 1)]); first < n) throw_everywhere(comm, first, failure.own);
  summary* out[] = {&st.bytes_sent, &st.bytes_received, &st.pixels_sent, &st.pixels_received,
                          &st.messages_sent, &st.messages_received, &st.bytes_copied, &st.plan, &st.exchange, &st.gather,
                          &st.composite, &st.total, &st.metadata_bytes, &st.metadata, &st.planning, &st.compute};
  constexpr int summaries = int(sizeof out / sizeof out[0]);
  static_assert(summaries + 5 == fields, "the fields after the summaries: 2 compute, plan_reused, stages, failure");
  for (int i = 0; i < summaries; ++i) *out[i] = {r[std::size_t(i)], r[std::size_t(fields + i)] / double(n)};
  st.compute_busiest_other = r[std::size_t(summaries)];  // the max over ranks but the root
  st.compute_root = r[std::size_t(summaries + 1)];        // the max: only the root's is not 0
  st.plan_reused = int(r[std::size_t(fields + summaries + 2)] + 0.5);  // the sum
  st.stages = int(r[std::size_t(summaries + 3)]);  // the max: ranks that plan their own tiles see their stages

}

}  // namespace dsh::mpi
