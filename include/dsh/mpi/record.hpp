// dsh/mpi/record.hpp — the fixed record every rank contributes to a frame,
// and the fingerprint of the options every rank must share.
//
// One MPI_Allgather of these records (dsh/mpi/metadata.hpp) tells every rank
// the layout's global part, whether anybody failed and whether the frame is
// steady (every rank's part unchanged: dsh/mpi/compositor.hpp), before any
// pixel moves. The fingerprint is a hash of every option the ranks must agree on;
// when two differ, a second exchange (on that error path only) finds the
// first option that differs and both values.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dsh/blend.hpp"
#include "dsh/bounds.hpp"
#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/rect.hpp"
#include "dsh/tiling.hpp"
#include "dsh/validate_pixels.hpp"

namespace dsh::mpi {

struct frame_record {
  int failed = 0;               // 1: this rank has a local error to report
  int visibility_position = 0;
  rect active{};                // bounds of this rank's active pixels
  int tile_rects = 0;           // how many tight per-tile rects it shares next
  std::uint32_t fingerprint = 0;
  std::int64_t frame_number = no_frame_number;  // the caller's, or none: compared across ranks
  // 1: this rank's part of the layout is the last frame's, and its buffers
  // are sized for the last frame's plan already: when every rank says so,
  // the frame is steady (dsh/mpi/compositor.hpp, steady_frame).
  int unchanged = 0;

  static constexpr std::int64_t no_frame_number = INT64_MIN;
  static constexpr int ints = 11;
  [[nodiscard]] std::array<int, ints> pack() const noexcept {
    const auto number = std::bit_cast<std::uint64_t>(frame_number);
    return {failed, visibility_position, active.x0, active.y0, active.x1, active.y1, tile_rects,
            std::bit_cast<int>(fingerprint), std::bit_cast<int>(std::uint32_t(number)),
            std::bit_cast<int>(std::uint32_t(number >> 32)), unchanged};
  }
  // The same layout and options (not the frame number, the verdict or unchanged).
  [[nodiscard]] bool same_part(const frame_record& o) const noexcept {
    return visibility_position == o.visibility_position && active == o.active && tile_rects == o.tile_rects &&
           fingerprint == o.fingerprint;
  }
  [[nodiscard]] static frame_record unpack(const int* v) noexcept {
    frame_record r;
    r.failed = v[0];
    r.visibility_position = v[1];
    r.active = rect{v[2], v[3], v[4], v[5]}.empty() ? rect{} : rect{v[2], v[3], v[4], v[5]};
    r.tile_rects = v[6];
    r.fingerprint = std::bit_cast<std::uint32_t>(v[7]);
    r.frame_number = std::bit_cast<std::int64_t>(std::uint64_t(std::bit_cast<std::uint32_t>(v[8])) |
                                                 std::uint64_t(std::bit_cast<std::uint32_t>(v[9])) << 32);
    r.unchanged = v[10];
    return r;
  }
};

// The tiling a tiled strategy uses with fixed tiles: the options' grid,
// clamped to one tile per pixel row and column.
[[nodiscard]] inline tiling fixed_tiling(const options& o) {
  return tiling(o.width, o.height, std::min(o.tiles.columns, o.width), std::min(o.tiles.rows, o.height));
}
[[nodiscard]] inline bool fixed_tight_tiles(const options& o) noexcept {
  return o.method.tiled && !o.tiles.automatic && o.tight_tiles;
}

// Rank me's record for a frame: its view checked against the screen (and its
// pixels, unless options.check_pixels is off), the bounds of its active pixels — per
// fixed tile into my_tiles with fixed tight tiles. A problem is held in
// local_error (the record says failed) until every rank knows. Without
// fixed tight tiles, each_span(y, x, pixels) is called on each row's span
// from its first active pixel to its last in the same pass (active_bounds);
// with them it is not called at all (fixed_tight_tiles(o): the caller reads
// the active pixels itself).
template <blend_policy Blend, class In, class EachSpan = dsh::detail::no_span>
[[nodiscard]] frame_record make_record(const options& o, std::uint32_t fingerprint, const std::optional<error>& options_error,
                                       int me, image_view<const In> view, int visibility_position,
                                       std::vector<tile_rect>& my_tiles, std::optional<error>& local_error,
                                       std::int64_t frame_number = frame_record::no_frame_number,
                                       EachSpan&& each_span = {}) {
  frame_record r;
  r.visibility_position = visibility_position;
  r.fingerprint = fingerprint;
  r.frame_number = frame_number;
  try {
    if (options_error) throw *options_error;
    const rect screen{0, 0, o.width, o.height};
    if (!view.empty() && !screen.contains(view.bounds()))
      throw error(me, "view bounds", to_string(view.bounds()),
                  "outside the " + std::to_string(o.width) + "x" + std::to_string(o.height) + " screen");
    // The pixels' check (options.check_pixels, and always with validate) in
    // the pass that finds the active bounds.
    const bool check = o.check_pixels || o.validate;
    if (fixed_tight_tiles(o)) {
      if (check) validate_pixels(view, me);
      my_tiles = active_bounds_per_tile<Blend>(view, fixed_tiling(o));
      for (const tile_rect& tr : my_tiles) r.active = unite(r.active, tr.bounds);
    } else {
      r.active = check ? checked_active_bounds<Blend>(view, me, each_span) : active_bounds<Blend>(view, each_span);
    }
  } catch (const error& e) {
    // The options' problems are every rank's (the same options everywhere):
    // they name no rank.
    if (options_error) local_error = e;
    else local_error = error(e.rank() >= 0 ? e.rank() : me, e.field(), e.value(), e.problem());
  } catch (const std::bad_alloc&) {
    local_error = error(me, "bounds", "", "out of memory");
  }
  r.failed = local_error ? 1 : 0;
  r.tile_rects = int(my_tiles.size());
  return r;
}

// The error when the ranks' frame numbers differ (nullopt: they agree):
// some rank skipped or repeated a frame. It blames the first rank whose
// number differs from the one most ranks gave (on a tie the lowest number,
// and a number before none); every rank has every record, so every rank
// finds the same.
[[nodiscard]] inline std::optional<error> frame_number_skew(const std::vector<frame_record>& records) {
  if (records.empty()) return std::nullopt;
  bool same = true;
  for (const frame_record& r : records) same = same && r.frame_number == records[0].frame_number;
  if (same) return std::nullopt;
  std::vector<std::int64_t> numbers;
  numbers.reserve(records.size());
  for (const frame_record& r : records) numbers.push_back(r.frame_number);
  std::sort(numbers.begin(), numbers.end());
  std::int64_t most = numbers[0];
  std::size_t most_count = 0;
  for (std::size_t i = 0; i < numbers.size();) {
    std::size_t j = i;
    while (j < numbers.size() && numbers[j] == numbers[i]) ++j;
    if (j - i > most_count || (j - i == most_count && most == frame_record::no_frame_number))
      most = numbers[i], most_count = j - i;
    i = j;
  }
  auto text = [](std::int64_t v) {
    return v == frame_record::no_frame_number ? std::string("none") : std::to_string(v);
  };
  for (std::size_t q = 0; q < records.size(); ++q)
    if (records[q].frame_number != most)
      return error(int(q), "frame_number", text(records[q].frame_number),
                   "differs from " + text(most) + ", the frame number " + std::to_string(most_count) + " of " +
                       std::to_string(records.size()) +
                       " ranks gave (a rank skipped or repeated a frame, or gave no number where others did)");
  return std::nullopt;
}

// Every option the ranks must agree on, as (name, canonical text).
[[nodiscard]] inline std::vector<std::pair<std::string, std::string>> agreed_options(const options& o) {
  auto ints = [](const std::vector<int>& v) {
    std::string s;
    for (int x : v) s += (s.empty() ? "" : ",") + std::to_string(x);
    return s.empty() ? std::string("default") : s;
  };
  auto yes = [](bool b) { return std::string(b ? "true" : "false"); };
  char bg[96];
  std::snprintf(bg, sizeof bg, "%.9g,%.9g,%.9g,%.9g", double(o.background.r), double(o.background.g),
                double(o.background.b), double(o.background.a));
  std::string model = "measured";
  if (const auto& m = o.cost_model) {  // shortest text that reads back as the same doubles
    model.clear();
    for (const double v : {m->latency, m->seconds_per_byte, m->seconds_per_pixel, m->seconds_per_piece}) {
      char text[32];
      model += (model.empty() ? "" : ",") + std::string(text, std::to_chars(text, text + sizeof text, v).ptr);
    }
  }
  return {{"method", std::string(o.method.name)},
          {"tiles", o.tiles.automatic ? std::string("auto")
                                      : std::to_string(o.tiles.columns) + "x" + std::to_string(o.tiles.rows)},
          {"k", ints(o.k)},
          {"wire", std::string(to_string(o.wire))},
          {"encoding", std::string(to_string(o.encoding))},
          {"result", o.result.gather ? "gather(" + std::to_string(o.result.root) + ")" : std::string("distributed")},
          {"width", std::to_string(o.width)},
          {"height", std::to_string(o.height)},
          {"final_format", std::string(to_string(o.final_format))},
          {"background", bg},
          {"validate", yes(o.validate)},
          {"tight_tiles", yes(o.tight_tiles)},
          {"deliver_to_root", yes(o.deliver_to_root)},
          {"auto_interval", std::to_string(o.auto_interval)},
          {"max_message_bytes", std::to_string(o.max_message_bytes)},
          {"collective_gather_from", std::to_string(o.collective_gather_from)},
          {"cost_model", model},
          {"native_rgba8", yes(o.native_rgba8)},
          {"check_pixels", yes(o.check_pixels)},
          {"straight_alpha", yes(o.straight_alpha)}};
}

namespace detail {
inline std::uint32_t fnv1a(std::string_view text, std::uint32_t h = 2166136261u) noexcept {
  for (char c : text) h = (h ^ std::uint8_t(c)) * 16777619u;
  return h;
}
}  // namespace detail

// Options as (name, canonical text) pairs: a compositor's agreed_options.
using option_fields = std::vector<std::pair<std::string, std::string>>;

[[nodiscard]] inline std::uint32_t fields_fingerprint(const option_fields& fields) {
  std::uint32_t h = 2166136261u;
  for (const auto& [name, value] : fields) h = detail::fnv1a(name + "=" + value + "\n", h);
  return h;
}
[[nodiscard]] inline std::uint32_t options_fingerprint(const options& o) { return fields_fingerprint(agreed_options(o)); }

// Collective, and called by every rank only when the records show that some
// fingerprint differs from rank 0's: throws on every rank the same error
// naming the first such rank, the first option that differs and both values.
// `fields` are this rank's options (each compositor's agreed_options).
[[noreturn]] inline void throw_fields_mismatch(MPI_Comm comm, std::span<const frame_record> records,
                                              const option_fields& fields) {
  int offender = 0;
  while (offender < int(records.size()) && records[std::size_t(offender)].fingerprint == records[0].fingerprint)
    ++offender;
  const int count = int(fields.size());
  std::vector<int> hashes(fields.size());
  for (std::size_t f = 0; f < fields.size(); ++f) hashes[f] = std::bit_cast<int>(detail::fnv1a(fields[f].second));
  std::vector<int> all(records.size() * fields.size());
  detail::check(MPI_Allgather(hashes.data(), count, MPI_INT, all.data(), count, MPI_INT, comm), "MPI_Allgather");
  int field = 0;
  while (field + 1 < count && all[std::size_t(offender * count + field)] == all[std::size_t(field)]) ++field;
  auto text_of = [&](int root) {
    std::string text = fields[std::size_t(field)].second;
    int length = int(text.size());
    detail::check(MPI_Bcast(&length, 1, MPI_INT, root, comm), "MPI_Bcast");
    text.resize(std::size_t(length));
    detail::check(MPI_Bcast(text.data(), length, MPI_CHAR, root, comm), "MPI_Bcast");
    return text;
  };
  const std::string first = text_of(0), theirs = text_of(offender);
  throw error(offender, "options." + fields[std::size_t(field)].first, theirs,
              "differs from rank 0's " + first + " (every rank must pass the same options)");
}

[[noreturn]] inline void throw_options_mismatch(MPI_Comm comm, std::span<const frame_record> records,
                                               const options& mine) {
  throw_fields_mismatch(comm, records, agreed_options(mine));
}

}  // namespace dsh::mpi
