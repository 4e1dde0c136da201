// dsh/mpi/compositor.hpp — one call that composites every rank's partial
// image: what a sort-last renderer drops in.
//
//   dsh::mpi::compositor c(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {8, 8},
//                                           .wire = dsh::wire::rgba16f, .result = dsh::result::gather(0)});
//   auto frame = c.composite(local_view, visibility_position);   // frame.final_image on rank 0
//
// Per frame: (1) every rank checks its input and measures the tight bounds of
// its active pixels (per tile for tiled methods); (2) one MPI_Allgather of a
// small fixed record per rank (status, screen size, visibility position,
// bounds, count of tile rects) lets every rank detect the same first error
// and throw the same dsh::error before any pixel moves; an MPI_Allgatherv
// shares the tight per-tile rects; (3) every rank plans the same schedule
// (validated in debug builds; reshaped by dsh::deliver_to when the result is
// gathered); (4) the exchange engine runs it; (5) the
// result is gathered to a root or left distributed. Statistics are reduced
// over ranks (max and mean) for every frame.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dsh/bounds.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/deliver.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/plan.hpp"
#include "dsh/schedule.hpp"
#include "dsh/stats.hpp"
#include "dsh/validate.hpp"
#include "dsh/validate_pixels.hpp"
#include "dsh/wire.hpp"

namespace dsh {

// Where the final image ends up: dsh::result::gather(root) or dsh::result::distributed().
namespace result {
struct spec {
  bool gather = true;
  int root = 0;
};
[[nodiscard]] constexpr spec gather(int root = 0) noexcept { return {true, root}; }
[[nodiscard]] constexpr spec distributed() noexcept { return {false, 0}; }
}  // namespace result

// Tile grid for tiled methods: .tiles = {8, 8}, or .tiles = dsh::auto_tiles
// to let the cost model pick D (dsh/cost_model.hpp).
struct tiles_spec {
  int columns = 8;
  int rows = 8;
  bool automatic = false;
};
inline constexpr tiles_spec auto_tiles{1, 1, true};

namespace mpi {

#ifdef NDEBUG
inline constexpr bool validate_by_default = false;
#else
inline constexpr bool validate_by_default = true;
#endif

struct options {
  dsh::method method = dsh::method::dsh_rf;
  tiles_spec tiles{8, 8};
  std::vector<int> k;                        // radix-k factors (empty: default factorization)
  format wire = format::rgba32f;             // pixel format on the wire (compositing is in float)
  bool active_pixels = true;                 // active-pixel runs where smaller
  result::spec result = result::gather(0);
  bool tight_tiles = true;                   // share tight per-tile rects (tiled methods)
  bool validate = validate_by_default;       // check pixels (NaN/Inf/range) and the schedule
  int width = 0;                             // screen; 0: taken from the local views' bounds (x1, y1)
  int height = 0;
  // Work on a duplicate of the communicator (own tags and error handler).
  // false: use it directly (dsh then uses tags 6001, 6002 and 7000..22999 on
  // it); for simulators where MPI_Comm_dup is expensive.
  bool duplicate_communicator = true;
  int auto_interval = 8;  // tiles = auto: re-estimate every this many frames
  // With result::gather and the rgba32f wire, reshape tiled schedules with
  // dsh::deliver_to: a tile's last transfer out of the root is reversed, and
  // tiles the root has no pixels in are sent to it inside the exchange, so
  // such tiles need no gather message; same image. Narrower wires keep the
  // planner's schedule (a reversed transfer would quantize pixels the owner
  // received once more; the gather is float). false: never reshape.
  bool deliver_to_root = true;
};

struct summary_stats {
  double max = 0, mean = 0;
};

// One frame's statistics; every rank gets the same reduced values.
struct frame_stats {
  std::string method;
  std::string wire;
  int ranks = 0;
  int stages = 0;
  int tile_columns = 1, tile_rows = 1;
  traffic local;                        // this rank
  double plan_seconds = 0, exchange_seconds = 0, gather_seconds = 0, total_seconds = 0;  // this rank
  summary_stats bytes_sent, bytes_received, pixels_sent, pixels_received, messages_sent, messages_received;
  // Seconds, each reduced over ranks on its own (so plan.max + exchange.max
  // can exceed composite.max): composite = plan + exchange on one rank,
  // total = composite + gather on one rank.
  summary_stats plan, exchange, gather, composite, total;

  [[nodiscard]] std::string to_json() const {
    auto num = [](double v) {
      char b[40];
      std::snprintf(b, sizeof b, "%.9g", v);
      return std::string(b);
    };
    auto sum = [&](const summary_stats& s) { return "{\"max\":" + num(s.max) + ",\"mean\":" + num(s.mean) + "}"; };
    return "{\"method\":\"" + method + "\",\"wire\":\"" + wire + "\",\"ranks\":" + std::to_string(ranks) +
           ",\"stages\":" + std::to_string(stages) + ",\"tiles\":[" + std::to_string(tile_columns) + "," +
           std::to_string(tile_rows) + "],\"bytes_sent\":" + sum(bytes_sent) + ",\"bytes_received\":" +
           sum(bytes_received) + ",\"pixels_sent\":" + sum(pixels_sent) + ",\"pixels_received\":" +
           sum(pixels_received) + ",\"messages_sent\":" + sum(messages_sent) + ",\"messages_received\":" +
           sum(messages_received) + ",\"seconds\":{\"plan\":" + sum(plan) + ",\"exchange\":" + sum(exchange) +
           ",\"gather\":" + sum(gather) + ",\"composite\":" + sum(composite) + ",\"total\":" + sum(total) + "}}";
  }
};

struct frame {
  image<rgba32f> final_image;                // gather: the whole screen on the root, empty elsewhere
  std::vector<image<rgba32f>> owned;         // distributed: this rank's final regions (bounds = region)
  frame_stats stats;
};

class compositor {
 public:
  explicit compositor(MPI_Comm comm, options o = {})
      : comm_(std::make_unique<detail::owned_comm>(comm, o.duplicate_communicator)), options_(std::move(o)) {
    const int n = comm_->size();
    if (options_.result.gather && (options_.result.root < 0 || options_.result.root >= n))
      throw error(-1, "result root", std::to_string(options_.result.root), "outside 0.." + std::to_string(n - 1));
  }

  [[nodiscard]] int rank() const noexcept { return comm_->rank(); }
  [[nodiscard]] int size() const noexcept { return comm_->size(); }
  [[nodiscard]] const options& settings() const noexcept { return options_; }
  // The layout and schedule of the last frame (the same on every rank).
  [[nodiscard]] const layout& last_layout() const noexcept { return layout_; }
  [[nodiscard]] const schedule& last_schedule() const noexcept { return schedule_; }
  // Estimates of every candidate tiling when tiles are automatic (the latest).
  [[nodiscard]] const std::vector<tiles_estimate>& last_tile_estimates() const noexcept { return estimates_; }

  // The cost model's parameters, measured on the first call (collective).
  const cost_model& model() {
    if (!model_) model_ = calibrate();
    return *model_;
  }

  // Collective: every rank calls it with its partial image (premultiplied,
  // any pixel format) and its visibility position (0 = front-most).
  template <class P>
  frame composite(image_view<P> local, int visibility_position) {
    frame f;
    composite_into(local, visibility_position, f);
    return f;
  }

  // As composite(), reusing f's images (no new allocation when sizes allow):
  // for renderers that composite frame after frame.
  template <class P>
  void composite_into(image_view<P> local, int visibility_position, frame& f) {
    using In = std::remove_const_t<P>;
    const double t0 = MPI_Wtime();
    const int me = rank(), n = size();
    const bool tiled = is_tiled(options_.method);

    // (1) Local checks and bounds. Errors are held back until everyone knows.
    std::optional<error> local_error;
    int width = options_.width, height = options_.height;
    if (width <= 0 || height <= 0) {
      width = std::max(local.bounds().x1, 0);
      height = std::max(local.bounds().y1, 0);
    }
    rect active{};
    try {
      const rect screen{0, 0, width, height};
      if (!local.empty() && !screen.contains(local.bounds()))
        throw error(me, "view bounds", to_string(local.bounds()),
                    "outside the " + std::to_string(width) + "x" + std::to_string(height) + " screen");
      if (options_.validate) validate_pixels(image_view<const In>(local), me);
    } catch (const error& e) {
      local_error = e;
    }

    // (2) One small collective: everybody's record. With fixed tiles the
    // per-tile bounds come from the same pass over the pixels as the global ones.
    std::vector<std::array<int, 9>> records(static_cast<std::size_t>(n));
    std::vector<tile_rect> my_tiles;
    tiling fixed_tiling;
    const bool fixed = tiled && !options_.tiles.automatic;
    if (!local_error) {
      try {
        if (fixed) fixed_tiling = tiling(width, height, options_.tiles.columns, options_.tiles.rows);
        if (fixed && options_.tight_tiles) {
          my_tiles = active_bounds_per_tile(image_view<const In>(local), fixed_tiling);
          for (const tile_rect& tr : my_tiles) active = unite(active, tr.bounds);
        } else {
          active = active_bounds(image_view<const In>(local));
        }
      } catch (const error& e) {
        local_error = error(me, e.field(), e.value(), e.problem());
      }
    }
    const std::array<int, 9> mine{local_error ? 1 : 0, width, height, visibility_position, active.x0, active.y0,
                                  active.x1, active.y1, int(my_tiles.size())};
    detail::check(MPI_Allgather(mine.data(), 9, MPI_INT, records.data(), 9, MPI_INT, comm_->get()), "MPI_Allgather");
    agree_on_errors(records, local_error);

    // The layout, identical on every rank.
    layout l;
    l.width = records[0][1];
    l.height = records[0][2];
    for (int q = 0; q < n; ++q) {
      const auto& r = records[std::size_t(q)];
      l.order.push_back(r[3]);
      l.rects.push_back(rect{r[4], r[5], r[6], r[7]}.empty() ? rect{} : rect{r[4], r[5], r[6], r[7]});
    }
    plan_options po{1, 1, options_.k};
    if (tiled) {
      if (fixed) {
        po.tile_columns = fixed_tiling.columns();
        po.tile_rows = fixed_tiling.rows();
      } else {
        // Estimating every candidate tiling means planning each: do it on the
        // first frame and every auto_interval frames after, not every frame.
        if (estimates_.empty() || ++frames_since_estimate_ >= options_.auto_interval) {
          estimates_ = estimate_tilings(options_.method, l, model(), bytes_per_pixel(options_.wire), 32, options_.k);
          frames_since_estimate_ = 0;
        }
        const tiles_estimate best = best_tiles(estimates_);
        po.tile_columns = best.columns;
        po.tile_rows = best.rows;
        if (options_.tight_tiles) {
          my_tiles = active_bounds_per_tile(image_view<const In>(local), tiling(l.width, l.height, best.columns, best.rows));
          std::vector<int> counts(static_cast<std::size_t>(n));
          const int count = int(my_tiles.size());
          detail::check(MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_->get()), "MPI_Allgather");
          for (int q = 0; q < n; ++q) records[std::size_t(q)][8] = counts[std::size_t(q)];
        }
      }
      if (options_.tight_tiles) share_tight_rects(l, records, my_tiles, po);
    }
    schedule_ = make_plan(options_.method, l, po);
    if (options_.result.gather && options_.deliver_to_root && options_.wire == format::rgba32f)
      schedule_ = deliver_to(l, std::move(schedule_), options_.result.root);
    layout_ = std::move(l);
    if (options_.validate) validate(layout_, schedule_);
    const double t1 = MPI_Wtime();

    // (3) Exchange and composite.
    const std::vector<rect> hull = dsh::detail::buffer_hulls(layout_, schedule_);
    image<rgba32f>& buffer = buffer_;  // reused from frame to frame: no page faults, no double fill
    // A gathering root works in a whole-screen buffer that becomes the final
    // image, so its own tiles are never copied.
    const bool root_gathers = options_.result.gather && me == options_.result.root;
    const rect buffer_rect = root_gathers ? layout_.screen() : hull[std::size_t(me)];
    // Float partials: only the pixels this rank receives into or owns are
    // copied into the buffer; what it only sends goes out straight from the
    // partial (dsh::detail::plan_fill). Other formats: the whole buffer.
    std::optional<own_pixels<rgba32f>> own;
    if constexpr (std::is_same_v<std::remove_const_t<In>, rgba32f>) {
      fill_ = dsh::detail::plan_fill(layout_, schedule_, me);
      dsh::detail::fill_working_buffer<rgba32f, In>(buffer, layout_, buffer_rect, me, image_view<const In>(local),
                                                    std::span<const rect>(fill_.regions));
      const rect my_rect = intersect(layout_.rects[std::size_t(me)], local.bounds());
      own = own_pixels<rgba32f>{image_view<const rgba32f>(local).subview(my_rect), &fill_.from_partial};
    } else {
      dsh::detail::fill_working_buffer<rgba32f, In>(buffer, layout_, buffer_rect, me, image_view<const In>(local));
    }
    traffic t = visit_format(options_.wire, [&]<class W>() {
      return exchange<W, rgba32f>(comm_->get(), layout_, schedule_, buffer, exchange_options{options_.active_pixels}, nullptr,
                                  &workspace_, own ? &*own : nullptr);
    });
    const double t2 = MPI_Wtime();

    // (4) The result.
    if (options_.result.gather) {
      f.owned.clear();
      gather(buffer, options_.result.root, f.final_image);
    } else {
      f.final_image = image<rgba32f>();
      // Reuses f.owned's images (composite_into with the same frame allocates
      // only when this rank owns more regions than before).
      std::size_t count = 0;
      for (const owner_region& o : schedule_.owners)
        if (o.owner == me) {
          if (count == f.owned.size()) f.owned.emplace_back();
          image<rgba32f>& piece = f.owned[count++];
          piece.reshape(o.region);
          const rect inside = intersect(o.region, buffer.bounds());
          if (inside != o.region) std::fill(piece.pixels().begin(), piece.pixels().end(), rgba32f{});
          copy_pixels(buffer.const_view(), piece.view());
        }
      f.owned.resize(count);
    }
    const double t3 = MPI_Wtime();
    f.stats = reduce_stats(t, t1 - t0, t2 - t1, t3 - t2, t3 - t0);
  }

  template <pixel_format P>
  frame composite(const image<P>& local, int visibility_position) {
    return composite(local.const_view(), visibility_position);
  }
  template <pixel_format P>
  void composite_into(const image<P>& local, int visibility_position, frame& f) {
    composite_into(local.const_view(), visibility_position, f);
  }

 private:
  // Every rank finds the same first problem and throws the same error.
  void agree_on_errors(const std::vector<std::array<int, 9>>& records, const std::optional<error>& local_error) {
    const int n = size();
    int offender = -1;
    for (int q = 0; q < n && offender < 0; ++q)
      if (records[std::size_t(q)][0] != 0) offender = q;
    if (offender >= 0) {
      // The offender's own message, broadcast so every rank throws the same text.
      std::string blob;
      if (rank() == offender) {
        const error& e = *local_error;
        blob = std::to_string(e.rank()) + '\n' + e.field() + '\n' + e.value() + '\n' + e.problem();
      }
      int length = int(blob.size());
      detail::check(MPI_Bcast(&length, 1, MPI_INT, offender, comm_->get()), "MPI_Bcast");
      blob.resize(std::size_t(length));
      detail::check(MPI_Bcast(blob.data(), length, MPI_CHAR, offender, comm_->get()), "MPI_Bcast");
      std::vector<std::string> parts;
      std::size_t start = 0;
      for (int i = 0; i < 3; ++i) {
        const std::size_t end = blob.find('\n', start);
        parts.push_back(blob.substr(start, end - start));
        start = end + 1;
      }
      parts.push_back(blob.substr(start));
      throw error(std::stoi(parts[0]), parts[1], parts[2], parts[3]);
    }
    const auto& first = records[0];
    for (int q = 1; q < n; ++q) {
      const auto& r = records[std::size_t(q)];
      if (r[1] != first[1] || r[2] != first[2])
        throw error(q, "image size", std::to_string(r[1]) + "x" + std::to_string(r[2]),
                    "differs from rank 0's " + std::to_string(first[1]) + "x" + std::to_string(first[2]));
    }
    if (first[1] < 1 || first[2] < 1)
      throw error(0, "image size", std::to_string(first[1]) + "x" + std::to_string(first[2]),
                  "the screen is empty: give options.width/height or full-screen views");
    std::vector<int> seen(static_cast<std::size_t>(n), -1);
    for (int q = 0; q < n; ++q) {
      const int k = records[std::size_t(q)][3];
      if (k < 0 || k >= n)
        throw error(q, "visibility_position", std::to_string(k),
                    "outside 0.." + std::to_string(n - 1) + " (positions must be a permutation across ranks)");
      if (seen[std::size_t(k)] >= 0)
        throw error(q, "visibility_position", std::to_string(k),
                    "same as rank " + std::to_string(seen[std::size_t(k)]) + "'s (positions must be a permutation across ranks)");
      seen[std::size_t(k)] = q;
    }
  }

  void share_tight_rects(layout& l, const std::vector<std::array<int, 9>>& records, const std::vector<tile_rect>& mine,
                         const plan_options& po) {
    const int n = size();
    std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
    int total = 0;
    for (int q = 0; q < n; ++q) {
      counts[std::size_t(q)] = 5 * records[std::size_t(q)][8];
      displs[std::size_t(q)] = total;
      total += counts[std::size_t(q)];
    }
    std::vector<int> send;
    for (const tile_rect& tr : mine) send.insert(send.end(), {tr.tile, tr.bounds.x0, tr.bounds.y0, tr.bounds.x1, tr.bounds.y1});
    std::vector<int> all(std::size_t(std::max(total, 1)));
    detail::check(MPI_Allgatherv(send.data(), int(send.size()), MPI_INT, all.data(), counts.data(), displs.data(),
                                 MPI_INT, comm_->get()),
                  "MPI_Allgatherv");
    l.tight_columns = po.tile_columns;
    l.tight_rows = po.tile_rows;
    l.tight.assign(std::size_t(n), {});
    for (int q = 0; q < n; ++q)
      for (int e = 0; e < counts[std::size_t(q)]; e += 5) {
        const int* v = all.data() + displs[std::size_t(q)] + e;
        l.tight[std::size_t(q)].push_back(tile_rect{v[0], rect{v[1], v[2], v[3], v[4]}});
      }
  }

  // Owners send their regions (float, lossless; active runs if smaller) to
  // the root. The root's buffer covers the screen and already holds its own
  // regions: it receives the others' into it, zeroes what no owner covers,
  // and hands the buffer over as out (out's old pixels become the next
  // frame's buffer, so composite_into() with the same frame allocates once).
  void gather(image<rgba32f>& buffer, int root, image<rgba32f>& out) {
    const int me = rank(), n = size();
    std::vector<std::vector<rect>> regions(static_cast<std::size_t>(n));
    std::int64_t covered = 0;
    for (const owner_region& o : schedule_.owners) {
      regions[std::size_t(o.owner)].push_back(o.region);
      covered += o.region.area();
    }
    if (me != root) {
      out = image<rgba32f>();
      if (regions[std::size_t(me)].empty()) return;
      build_message<rgba32f, rgba32f>(gather_msg_, buffer.const_view(), regions[std::size_t(me)], options_.active_pixels,
                                      gather_scratch_);
      detail::check(MPI_Send(gather_msg_.data(), int(gather_msg_.size()), MPI_BYTE, root, gather_tag, comm_->get()), "MPI_Send");
      return;
    }
    if (gather_in_.size() < std::size_t(n)) gather_in_.resize(std::size_t(n));
    std::vector<dsh::detail::byte_buffer>& in = gather_in_;
    std::vector<MPI_Request> req;
    std::vector<int> from;
    for (int q = 0; q < n; ++q) {
      if (q == root || regions[std::size_t(q)].empty()) continue;
      in[std::size_t(q)].resize(max_message_bytes<rgba32f>(regions[std::size_t(q)]));
      req.emplace_back();
      from.push_back(q);
      detail::check(MPI_Irecv(in[std::size_t(q)].data(), int(in[std::size_t(q)].size()), MPI_BYTE, q, gather_tag,
                              comm_->get(), &req.back()),
                    "MPI_Irecv");
    }
    // Owner regions are disjoint; zero only the pixels that none of them
    // covers (e.g. DSH's empty tiles).
    image_view<rgba32f> screen = buffer.view();
    if (covered != layout_.screen().area()) {
      std::vector<std::vector<std::pair<int, int>>> spans(static_cast<std::size_t>(layout_.height));
      for (const owner_region& o : schedule_.owners)
        for (int y = o.region.y0; y < o.region.y1; ++y) spans[std::size_t(y)].emplace_back(o.region.x0, o.region.x1);
      for (int y = 0; y < layout_.height; ++y) {
        auto& row_spans = spans[std::size_t(y)];
        std::sort(row_spans.begin(), row_spans.end());
        const auto row = screen.row(y);
        int x = 0;
        for (const auto& [a, b] : row_spans) {
          std::fill(row.begin() + x, row.begin() + a, rgba32f{});
          x = b;
        }
        std::fill(row.begin() + x, row.end(), rgba32f{});
      }
    }
    // MPI_Waitsome, not Waitany: one call can complete many messages (and
    // SimGrid's Waitany costs O(pending) per call, O(n^2) for a gather).
    std::vector<int> indices(req.size());
    std::vector<MPI_Status> statuses(req.size());
    for (std::size_t done = 0; done < req.size();) {
      int completed = 0;
      detail::check(MPI_Waitsome(int(req.size()), req.data(), &completed, indices.data(), statuses.data()), "MPI_Waitsome");
      if (completed == MPI_UNDEFINED) break;
      for (int c = 0; c < completed; ++c) {
        int count = 0;
        detail::check(MPI_Get_count(&statuses[std::size_t(c)], MPI_BYTE, &count), "MPI_Get_count");
        const int q = from[std::size_t(indices[std::size_t(c)])];
        in[std::size_t(q)].resize(std::size_t(count));
        for (const piece_view& p : parse_message<rgba32f>(std::span<const std::byte>(in[std::size_t(q)]), regions[std::size_t(q)], q))
          copy_piece<rgba32f, rgba32f>(screen, p);
      }
      done += std::size_t(completed);
    }
    std::swap(buffer, out);
  }

  frame_stats reduce_stats(const traffic& t, double plan_s, double exchange_s, double gather_s, double total_s) {
    frame_stats st;
    st.method = std::string(to_string(options_.method));
    st.wire = std::string(to_string(options_.wire));
    st.ranks = size();
    st.stages = schedule_.stage_count();
    st.tile_columns = schedule_.tile_columns;
    st.tile_rows = schedule_.tile_rows;
    st.local = t;
    st.plan_seconds = plan_s;
    st.exchange_seconds = exchange_s;
    st.gather_seconds = gather_s;
    st.total_seconds = total_s;
    // One reduction: the first eleven entries by max, the next eleven by sum.
    constexpr int fields = stat_fields;
    std::array<double, 2 * fields> v{double(t.bytes_sent), double(t.bytes_received), double(t.pixels_sent),
                                     double(t.pixels_received), double(t.messages_sent), double(t.messages_received),
                                     plan_s, exchange_s, gather_s, plan_s + exchange_s, total_s};
    for (int i = 0; i < fields; ++i) v[std::size_t(fields + i)] = v[std::size_t(i)];
    std::array<double, 2 * fields> r{};
    MPI_Op op = MPI_OP_NULL;
    detail::check(MPI_Op_create(&max_then_sum, 1, &op), "MPI_Op_create");
    const int rc = MPI_Allreduce(v.data(), r.data(), 2 * fields, MPI_DOUBLE, op, comm_->get());
    MPI_Op_free(&op);
    detail::check(rc, "MPI_Allreduce");
    summary_stats* out[fields] = {&st.bytes_sent, &st.bytes_received, &st.pixels_sent, &st.pixels_received,
                                  &st.messages_sent, &st.messages_received, &st.plan, &st.exchange, &st.gather,
                                  &st.composite, &st.total};
    for (int i = 0; i < fields; ++i) *out[i] = {r[std::size_t(i)], r[std::size_t(fields + i)] / double(size())};
    return st;
  }

  // Latency and bandwidth from a ping-pong between ranks 0 and 1, compositing
  // cost from timing the over kernel on rank 0; broadcast so that every rank
  // uses the same numbers (and so picks the same tiling).
  cost_model calibrate() {
    std::array<double, 4> m{0, 0, 0, 0};
    const int me = rank(), n = size();
    if (n >= 2 && me < 2) {
      const int peer = 1 - me;
      auto pingpong = [&](std::size_t bytes, int rounds) {
        std::vector<char> buf(bytes);
        double best = 1e300;
        for (int rep = 0; rep < 3; ++rep) {
          const double start = MPI_Wtime();
          for (int i = 0; i < rounds; ++i) {
            if (me == 0) {
              detail::check(MPI_Send(buf.data(), int(bytes), MPI_BYTE, peer, calibrate_tag, comm_->get()), "MPI_Send");
              detail::check(MPI_Recv(buf.data(), int(bytes), MPI_BYTE, peer, calibrate_tag, comm_->get(), MPI_STATUS_IGNORE), "MPI_Recv");
            } else {
              detail::check(MPI_Recv(buf.data(), int(bytes), MPI_BYTE, peer, calibrate_tag, comm_->get(), MPI_STATUS_IGNORE), "MPI_Recv");
              detail::check(MPI_Send(buf.data(), int(bytes), MPI_BYTE, peer, calibrate_tag, comm_->get()), "MPI_Send");
            }
          }
          best = std::min(best, (MPI_Wtime() - start) / (2.0 * rounds));
        }
        return best;
      };
      const double small = pingpong(8, 50);
      const std::size_t big_bytes = std::size_t(1) << 20;
      const double big = pingpong(big_bytes, 5);
      m[0] = small;
      m[1] = std::max(0.0, (big - small) / double(big_bytes));
    }
    if (me == 0) {
      std::vector<rgba32f> back(65536, rgba32f{0.1f, 0.1f, 0.1f, 0.5f});
      const std::vector<rgba32f> front(65536, rgba32f{0.2f, 0.1f, 0.0f, 0.4f});
      double best = 1e300;
      for (int rep = 0; rep < 5; ++rep) {
        const double start = MPI_Wtime();
        over_into_back<rgba32f, rgba32f>(front, back);
        best = std::min(best, MPI_Wtime() - start);
      }
      m[2] = best / 65536.0;
      // Per-piece overhead: messages of 256 one-pixel pieces, built, parsed, applied.
      image<rgba32f> src(rect{0, 0, 16, 16}), dst(rect{0, 0, 16, 16});
      std::vector<rect> regions;
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) regions.push_back({x, y, x + 1, y + 1});
      dsh::detail::byte_buffer msg;
      std::vector<rgba32f> scratch;
      best = 1e300;
      for (int rep = 0; rep < 5; ++rep) {
        const double start = MPI_Wtime();
        build_message<rgba32f, rgba32f>(msg, src.const_view(), regions, true, scratch);
        for (const piece_view& p : parse_message<rgba32f>(std::span<const std::byte>(msg), regions))
          composite_piece<rgba32f, rgba32f>(dst.view(), p, true);
        best = std::min(best, MPI_Wtime() - start);
      }
      m[3] = best / 256.0;
    }
    detail::check(MPI_Bcast(m.data(), 4, MPI_DOUBLE, 0, comm_->get()), "MPI_Bcast");
    return cost_model{m[0], m[1], m[2], m[3]};
  }

  // MPI user operation on blocks of 20 doubles: max of the first ten, sum of the rest.
  static void max_then_sum(void* in, void* inout, int* len, MPI_Datatype*) {
    const double* a = static_cast<const double*>(in);
    double* b = static_cast<double*>(inout);
    for (int block = 0; block + 2 * stat_fields <= *len; block += 2 * stat_fields) {
      for (int i = 0; i < stat_fields; ++i) b[block + i] = std::max(a[block + i], b[block + i]);
      for (int i = stat_fields; i < 2 * stat_fields; ++i) b[block + i] += a[block + i];
    }
  }
  static constexpr int stat_fields = 11;  // reduced by max, then the same by sum

  static constexpr int gather_tag = 6001;
  static constexpr int calibrate_tag = 6002;

  std::unique_ptr<detail::owned_comm> comm_;
  options options_;
  layout layout_;
  schedule schedule_;
  std::vector<tiles_estimate> estimates_;
  int frames_since_estimate_ = 0;
  std::optional<cost_model> model_;
  image<rgba32f> buffer_;  // the working buffer, reused
  dsh::detail::byte_buffer gather_msg_;
  std::vector<dsh::detail::byte_buffer> gather_in_;
  exchange_workspace workspace_;
  dsh::detail::fill_plan fill_;  // this frame's, kept for its allocations
  std::vector<rgba32f> gather_scratch_;
};

}  // namespace mpi
}  // namespace dsh
