// dsh/mpi/compositor.hpp — one collective call that composites every rank's
// partial image: what a sort-last renderer drops in.
//
//   dsh::mpi::compositor c(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {8, 8},
//                                           .result = dsh::mpi::result::gather(0), .width = 512, .height = 512});
//   dsh::mpi::frame f = c.composite(local_view, visibility_position);   // f.final_image on rank 0
//
// Per frame, each step in its own header:
//  0. this rank's roles in the frame (which tiles it plans, which buffer it
//     composites in, whether the root learns the gather's sizes), decided
//     in one place from the options and the partial's format (roles.hpp);
//  1. local checks and active bounds (dsh/bounds.hpp, dsh/validate_pixels.hpp);
//     float partials on the native 8-bit path rounded to rgba8 once;
//  2. one MPI_Allgather of fixed records (record.hpp, metadata.hpp): every
//     rank sees the same first problem — options that differ, a local error,
//     positions that are not a permutation — and throws the same dsh::error
//     before any pixel moves (agreement.hpp). When every record says that
//     its rank's part of the layout is the last frame's, the frame is steady
//     (steady_frame): steps 3 and 4 are the last frame's, and the frame goes
//     on to step 5 with no other collective;
//  3. tight per-tile rects, only to the ranks that share a tile
//     (metadata.hpp); planning of the tiles this rank takes part in, a
//     gathering root's too (frame_plan.hpp: the strategy table, dsh/plan.hpp;
//     dsh::deliver_to when gathering; validation if asked, for which a
//     gathering root plans every tile), or the last frame's schedule again
//     when its inputs did not change;
//  4. every large buffer of the frame, allocated at once and agreed on (the
//     root first learns each rank's gather message size when it does not
//     plan every tile);
//  5. the exchange engine (exchange.hpp) over this rank's working buffer;
//  6. background and final format, gathered or kept (gather.hpp);
//  7. statistics reduced over ranks (frame_stats.hpp), which also tell every
//     rank whether any failed in steps 5-6 (the same error everywhere).
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dsh/any_image.hpp"
#include "dsh/blend.hpp"
#include "dsh/convert.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/auto_tiles.hpp"
#include "dsh/mpi/calibration.hpp"
#include "dsh/mpi/communicator.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/frame_buffers.hpp"
#include "dsh/mpi/frame_plan.hpp"
#include "dsh/mpi/frame_stats.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/mpi/roles.hpp"
#include "dsh/message_limits.hpp"
#include "dsh/participation.hpp"
#include "dsh/premultiply.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/unowned.hpp"
#include "dsh/validate.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh::mpi {

// Where a frame's step 2-3 time went, and the metadata it moved (this rank's).
struct frame_times {
  double metadata = 0;  // seconds exchanging records and tight rects
  double planning = 0;  // seconds planning (or checking that the last plan still holds)
  std::int64_t metadata_bytes = 0;  // sent + received
  double agreement = 0;  // seconds in step 4's agreement (an MPI_Allreduce)
};

template <blend_policy Blend = over_blend>
class basic_compositor {
 public:
  // Collective over comm (it duplicates it unless options.duplicate_communicator
  // is false). Problems with the options are reported by the first composite(),
  // the same on every rank.
  explicit basic_compositor(MPI_Comm comm, options o = {})
      : comm_(std::make_unique<detail::owned_comm>(comm, o.duplicate_communicator)),
        options_(std::move(o)),
        options_error_(check_options(options_, comm_->size())),
        fingerprint_(options_fingerprint(options_)) {}

  // Between frames, on every rank alike: the options of the next frames (a
  // window's new size, another background or final format, another method),
  // keeping the communicator, the cost model and the buffers, which grow
  // only when they must. Not collective, and nothing is checked here: bad
  // options, or options that differ between ranks, are the same dsh::error
  // on every rank at the next frame, as at construction (the records carry
  // a fingerprint of the options). duplicate_communicator cannot change.
  void reconfigure(options o) {
    options_ = std::move(o);
    options_error_ = check_options(options_, comm_->size());
    const bool duplicated = comm_->duplicated();
    if (!options_error_ && options_.duplicate_communicator != duplicated)
      options_error_ = error(-1, "options.duplicate_communicator", duplicated ? "false" : "true",
                             "cannot change after construction (reconfigure keeps the communicator)");
    fingerprint_ = options_fingerprint(options_);
    plan_valid_ = false;
    auto_.reset();
  }

  [[nodiscard]] int rank() const noexcept { return comm_->rank(); }
  [[nodiscard]] int size() const noexcept { return comm_->size(); }
  [[nodiscard]] const options& settings() const noexcept { return options_; }
  // The layout and schedule of the last frame, as this rank planned it: the
  // whole screen for strategies that plan every tile on every rank, and on
  // a gathering root (every rank, distributed) with options.validate;
  // otherwise the tiles this rank takes part in (and the tight rects of
  // them), as the whole screen's plan has them (dsh/participation.hpp).
  [[nodiscard]] const layout& last_layout() const noexcept { return layout_; }
  [[nodiscard]] const schedule& last_schedule() const noexcept { return schedule_; }
  [[nodiscard]] const frame_roles& last_roles() const noexcept { return roles_; }  // the last frame's (roles.hpp)
  // Scores of every candidate tiling when tiles are automatic (the latest):
  // the cost model's estimates, corrected by the fit to the frames measured
  // so far (dsh/tile_search.hpp); the same on every rank.
  [[nodiscard]] const std::vector<tiles_estimate>& last_tile_estimates() const noexcept { return auto_.estimates; }

  // Collective: the cost model's parameters, measured on the first call
  // (dsh/mpi/calibration.hpp), then remembered.
  const cost_model& measure_cost_model() {
    if (!model_) model_ = calibrate_cost_model(comm_->get());
    return *model_;
  }

  // Collective: every rank calls it with its partial image (premultiplied,
  // any pixel format, inside the options' screen) and its visibility
  // position (0 = front-most; a permutation across ranks).
  //
  // frame_number (optional; e.g. the time step): when given, it must be the
  // same on every rank, else every rank throws the same dsh::error naming the
  // rank out of step. Without it the compositor cannot tell a rank that
  // skipped a frame from a late one, and composites its next frame with
  // the others' current one.
  //
  // Every rank of the communicator must call it: a rank that never calls
  // leaves the others waiting in MPI, which no MPI program can detect (the
  // rank may yet come); the compositor does not time out.
  template <class P>
  frame composite(image_view<P> local, int visibility_position, std::optional<std::int64_t> frame_number = {}) {
    frame f;
    composite_into(local, visibility_position, f, frame_number);
    return f;
  }
  template <pixel_format P>
  frame composite(const image<P>& local, int visibility_position, std::optional<std::int64_t> frame_number = {}) {
    return composite(local.const_view(), visibility_position, frame_number);
  }

  // As composite(), reusing f's images and this compositor's buffers: a
  // renderer that composites frame after frame allocates only when sizes
  // grow (and not at all while the layout stays the same). The gathering
  // root takes f.final_image back as its canvas and writes the background
  // only where last frame's image may not hold it (outside last frame's
  // drawn bounds it does): a caller that draws into f.final_image between
  // frames must empty it (f.final_image = {}) before passing f again.
  // (Defined after the class, not inline, so that DSH_EXTERN_COMPOSITOR can
  // keep it from being compiled in every file that calls it; see the end.)
  template <class P>
  void composite_into(image_view<P> local, int visibility_position, frame& f,
                      std::optional<std::int64_t> frame_number = {});
  template <pixel_format P>
  void composite_into(const image<P>& local, int visibility_position, frame& f,
                      std::optional<std::int64_t> frame_number = {}) {
    composite_into(local.const_view(), visibility_position, f, frame_number);
  }

 private:
  // Step 0: the partial as the frame reads it: itself, or with
  // options.straight_alpha premultiplied into a buffer kept between frames.
  // A problem is held in `problem` (reported with step 1's).
  template <class In>
  image_view<const In> read_partial(image_view<const In> given, std::optional<error>& problem) {
    if (!options_.straight_alpha) return given;
    if constexpr (is_builtin_format_v<In>) {
      try {
        image<In>& out = straight_.emplace<In>();
        premultiply_into(given, out);
        return out.const_view();
      } catch (const std::bad_alloc&) {
        problem = error(rank(), "straight_alpha buffer", std::to_string(given.bounds().area()) + " pixels",
                        "out of memory");
      }
    } else {
      problem = error(rank(), "options.straight_alpha", "true",
                      "premultiplies rgba32f, rgba16f and rgba8 partials only, not " +
                          std::string(pixel_traits<In>::name));
    }
    return image_view<const In>();
  }

  // Step 1 with rounding (options.native_rgba8, rgba32f or rgba16f
  // partials, the rgba8 wire and an rgba8 result: rounds_partials_to_rgba8):
  // the record, and the active pixels rounded to nearest rgba8 once, into a
  // buffer kept between frames; the frame then runs as an rgba8 partial's.
  // The rounding rides on the record's pass (make_record's each_span): each
  // row's span of active pixels is rounded while the row is in cache, into
  // rounded_ as the last frame left it shaped. When every span lies inside
  // that shape, the active rect's pixels outside the spans are zeroed and
  // the frame reads the active rect of rounded_; the float partial is read
  // once. Otherwise (the first frame, a drawn area that grew) rounded_ is
  // reshaped to the active rect widened by a margin (a moving camera's rect
  // drifts) and the active rect rounded again from the view: the same
  // pixels, read twice. With fixed tight tiles the record's per-tile pass
  // does not hand out spans, and the rounding is always that second read.
  // Running out of memory is held as step 1's errors are (reported in step
  // 2, on every rank).
  template <class In>
  image_view<const rgba8> record_rounded(image_view<const In> view, int visibility_position, std::int64_t frame_number,
                                         std::optional<error>& read_error, frame_record& mine) {
    const rect vb = view.bounds();
    const rect shape = rounded_.bounds();
    bool inside = !shape.empty() && !fixed_tight_tiles(options_);
    try {
      rounded_spans_.assign(std::size_t(vb.height()), std::pair<int, int>{0, 0});
    } catch (const std::bad_alloc&) {
      inside = false;
    }
    const image_view<rgba8> out = rounded_.view();
    auto each_span = [&](int y, int x, std::span<const In> pixels) {
      if (!inside) return;
      const int x1 = x + int(pixels.size());
      rounded_spans_[std::size_t(y - vb.y0)] = {x, x1};
      if (shape.contains(rect{x, y, x1, y + 1})) convert<rgba8, In>(pixels, out.row(y, x, x1));
      else inside = false;
    };
    mine = local_record(view, visibility_position, my_tiles_, frame_number, each_span);
    hold_read_error(read_error, mine);
    if (mine.failed || mine.active.empty()) return {};
    const rect a = mine.active;
    if (inside) {
      for (int y = a.y0; y < a.y1; ++y) {  // the active rect's pixels no span wrote
        const auto [x0, x1] = rounded_spans_[std::size_t(y - vb.y0)];
        const std::span<rgba8> row = out.row(y, a.x0, a.x1);
        if (x1 <= x0) {
          std::fill(row.begin(), row.end(), rgba8{});
        } else {
          std::fill(row.begin(), row.begin() + (x0 - a.x0), rgba8{});
          std::fill(row.begin() + (x1 - a.x0), row.end(), rgba8{});
        }
      }
      return rounded_.const_view().subview(a);
    }
    const int mx = std::max(8, vb.width() / 16), my = std::max(8, vb.height() / 16);
    try {
      rounded_.reshape(intersect(rect{a.x0 - mx, a.y0 - my, a.x1 + mx, a.y1 + my}, vb));
    } catch (const std::bad_alloc&) {
      try {
        rounded_.reshape(a);
      } catch (const std::bad_alloc&) {
        local_error_ = error(rank(), "rgba8 buffer", std::to_string(a.area()) + " pixels", "out of memory");
        mine.failed = 1;
        return {};
      }
    }
    const image_view<rgba8> again = rounded_.view();
    for (int y = a.y0; y < a.y1; ++y) convert<rgba8, In>(view.row(y, a.x0, a.x1), again.row(y, a.x0, a.x1));
    return rounded_.const_view().subview(a);
  }

  // Step 1: this rank's record; errors are held back until everyone knows.
  template <class In, class EachSpan = dsh::detail::no_span>
  frame_record local_record(image_view<const In> view, int visibility_position, std::vector<tile_rect>& my_tiles,
                            std::int64_t frame_number, EachSpan&& each_span = {}) {
    local_error_.reset();
    return make_record<Blend>(options_, fingerprint_, options_error_, rank(), view, visibility_position, my_tiles,
                              local_error_, frame_number, each_span);
  }
  // Step 0's problem, held as step 1's (when step 1 found none).
  void hold_read_error(std::optional<error>& read_error, frame_record& mine) {
    if (read_error && !local_error_) {
      local_error_ = std::move(read_error);
      mine.failed = 1;
    }
  }

  // Before step 2, whether this rank's part of the frame is the last
  // frame's: the last frame ran to the end, its plan is the one held, and
  // this rank's record (position, rect, count of tight rects, options), its
  // tight rects and its roles are what they were. If so, it sizes every
  // buffer of the frame for that plan now (step 4's reserve, which on a
  // steady frame allocates nothing), so that a failure of it rides on the
  // records (mine.failed) and nothing is left to fail before the exchange.
  template <class In>
  [[nodiscard]] bool expects_steady(frame_record& mine, frame& f) {
    if (!plan_valid_ || mine.failed || (options_.method.tiled && options_.tiles.automatic) ||
        last_records_.size() != std::size_t(size()) || !mine.same_part(last_records_[std::size_t(rank())]) ||
        roles_ != last_roles_ || (fixed_tight_tiles(options_) && my_tiles_ != last_tiles_))
      return false;
    try {
      reserve_buffers<In>(f, true);
    } catch (const error& e) {
      local_error_ = e;
      mine.failed = 1;
      return false;
    }
    return true;
  }

  // After step 2, on every rank alike: the frame is steady when every rank's
  // record says unchanged. Each rank compared its record with its own copy
  // of the last frame's records, and those are the same on every rank (the
  // last frame's, kept only when it ran to the end everywhere), so then the
  // whole layout — every rect, position and tight rect — is the last
  // frame's: so are every rank's plan, gather message size and buffers
  // (reserved in expects_steady). Nothing can fail between the records and
  // the exchange, so the tight rects' messages, the gather sizes' MPI_Gather
  // and step 4's agreement are left out.
  [[nodiscard]] static bool steady_frame(const std::vector<frame_record>& records) noexcept {
    return std::all_of(records.begin(), records.end(), [](const frame_record& r) { return r.unchanged != 0; });
  }
  // After a frame that ran to the end on every rank (its statistics' reduction
  // found no failure anywhere): what the next frame's expects_steady compares with.
  void remember_frame() {
    // The records are the next frame's to overwrite: swapped, not copied, and
    // the lists that take the next frame's keep their room (allocated on the
    // first frame only).
    std::swap(last_records_, records_);
    try {
      if (records_.capacity() < last_records_.size()) records_.reserve(last_records_.size());
    } catch (const std::bad_alloc&) {  // local: this rank just says changed next frame
      std::swap(last_records_, records_);
      last_records_.clear();
    }
    last_tiles_ = my_tiles_;
    last_roles_ = roles_;
  }

  // Step 4's sizing of every buffer for the plan held (plan_unchanged: the
  // last frame's), with the root's gather sizes where it learns them.
  template <class In>
  void reserve_buffers(frame& f, bool plan_unchanged) {
    buffers_.template reserve<In, Blend>(options_, roles_, layout_, schedule_, rank(), size(), f,
                                         roles_.learns_gather_sizes ? &buffers_.root_gather_sizes : nullptr,
                                         plan_unchanged);
  }

  // Step 2: the same verdict on every rank.
  void agree_on_records(const std::vector<frame_record>& records) {
    for (const frame_record& r : records)
      if (r.fingerprint != records[0].fingerprint) throw_options_mismatch(comm_->get(), records, options_);
    if (std::optional<error> skew = frame_number_skew(records)) throw *skew;  // every rank finds the same
    bool any_failed = false;
    for (const frame_record& r : records) any_failed = any_failed || r.failed != 0;
    if (any_failed) {  // every failing rank's error in one message (the lowest rank's first)
      std::vector<int> failed;
      for (int q = 0; q < int(records.size()); ++q)
        if (records[std::size_t(q)].failed) failed.push_back(q);
      throw_every_failure(comm_->get(), failed, local_error_);
    }
  }

  // Step 3: the layout and the schedule. With a strategy that plans tile
  // subsets (DSH, direct send), each rank learns the tight rects of, and
  // plans, only the tiles it takes part in (dsh/participation.hpp), a
  // gathering root too (it learns the other owners' regions from their
  // gather messages), unless it is to validate the whole schedule.
  // The schedule is reused when its inputs (this rank's layout and plan
  // options) are what they were last frame: planning is deterministic.
  template <class In>
  void plan_frame(image_view<const In> view, const std::vector<frame_record>& records, std::vector<tile_rect>& my_tiles,
                  held_failure& failure, frame_times& times) {
    layout& l = incoming_;  // kept between frames for its allocations
    layout_from_records(records, options_.width, options_.height, l, seen_);
    tiling t;
    if (options_.method.tiled) {
      if (!options_.tiles.automatic) {
        t = fixed_tiling(options_);
        const double m0 = MPI_Wtime();
        if (options_.tight_tiles) times.metadata_bytes += share_tight_rects(comm_->get(), l, records, my_tiles, t, options_);
        times.metadata += MPI_Wtime() - m0;
      } else {
        const bool estimate = auto_.due(options_.auto_interval);
        // Collective when measured, so outside anything that may fail locally.
        const cost_model model = !estimate ? cost_model{} : options_.cost_model ? *options_.cost_model : measure_cost_model();
        t = auto_.choose<Blend>(comm_->get(), options_, l, view, records, model, estimate, my_tiles, failure);
      }
    }
    const bool own_tiles = roles_.plans_only_own_tiles;
    // Planning, reshaping and checking reach the same verdict on every rank
    // that plans a tile (they see the same inputs for it); running out of
    // memory is local. Both are held and agreed on in step 4. The plan is
    // a function of the layout and the tiling (the tiles a rank plans follow
    // from them, the other plan options are the compositor's), so a frame
    // with both unchanged reuses it without building anything.
    const double p0 = MPI_Wtime();
    reused_ = plan_valid_ && plan_options_.tile_columns == t.columns() && plan_options_.tile_rows == t.rows() &&
              plan_options_.only_tiles.has_value() == own_tiles && same_layout(l, layout_);
    if (!reused_) {
      plan_valid_ = false;
      attempt(failure, rank(), "planning", [&] {
        plan_options po{t.columns(), t.rows(), options_.k, std::nullopt};
        if (own_tiles) po.only_tiles = tiles_taking_part(options_.method, l, t, rank());
        schedule s = [&] {
          try {
            return frame_plan(options_, l, po);
          } catch (const error& e) {
            throw as_options_error(e);  // "k" is options.k
          }
        }();
        if (options_.validate && !po.only_tiles) validate(l, s);  // a rank's own tiles are not the whole screen
        check_piece_sizes(s, bytes_per_pixel(options_.wire), bytes_per_pixel(options_.final_format),
                          options_.result.gather ? options_.result.root : -1);
        // Distributed: the pixels no owner region covers that this rank
        // takes (dsh/unowned.hpp), so that the ranks' pieces cover the screen.
        if (!options_.result.gather) unowned_regions_into(unowned_, l, s, rank(), unowned_ws_);
        std::swap(layout_, l);  // the old layout's vectors are the next frame's
        schedule_ = std::move(s);
        plan_options_ = std::move(po);
        plan_valid_ = true;
      }, -1);
    }
    times.planning += MPI_Wtime() - p0;
  }

  [[nodiscard]] static bool same_layout(const layout& a, const layout& b) noexcept {
    return a.width == b.width && a.height == b.height && a.order == b.order && a.rects == b.rects &&
           a.tight_columns == b.tight_columns && a.tight_rows == b.tight_rows && a.tight == b.tight;
  }

  // Step 4: every large buffer of the frame at once (frame_buffers), then
  // one MPI_Allreduce: a rank out of memory, or a failure held from step 3,
  // is the same error on every rank before any pixel moves. A gathering root
  // that planned only its own tiles first learns each rank's gather message
  // size (one MPI_Gather of an integer, counted as metadata).
  template <class In>
  void prepare(frame& f, held_failure& failure, frame_times& times) {
    std::vector<std::size_t>& sizes = buffers_.root_gather_sizes;
    const bool sized = roles_.learns_gather_sizes;
    if (sized) {
      std::size_t mine = 0;
      if (!failure.any())
        attempt(failure, rank(), "gather sizes", [&] {
          std::vector<rect>& owned = buffers_.owned;
          detail::owned_regions_into(owned, schedule_, rank());
          mine = visit_format(options_.final_format, [&]<class Final>() { return gather_message_bytes<Final>(owned); });
        });
      const double m0 = MPI_Wtime();
      gather_message_sizes(comm_->get(), mine, options_.result.root, sizes);
      times.metadata += MPI_Wtime() - m0;
      times.metadata_bytes += std::int64_t(sizeof(unsigned long long)) * (rank() == options_.result.root ? size() - 1 : 1);
    }
    attempt(failure, rank(), "buffers", [&] { reserve_buffers<In>(f, reused_); });
    const double a0 = MPI_Wtime();
    agree(comm_->get(), failure.own);
    times.agreement = MPI_Wtime() - a0;
  }

  // Step 5: the exchange. Float partials, and rgba8 partials on the native
  // 8-bit path (options.native_rgba8, into an rgba8 buffer): only the pixels
  // this rank receives into or owns are copied into the buffer; what it only
  // sends goes out straight from the partial (plan_fill). Other formats: the
  // whole buffer, decoded to float. The traffic returned includes the bytes
  // copied into the buffer.
  template <class In>
  traffic run_exchange(image_view<const In> view, held_failure& failure) {
    const int me = rank();
    const exchange_options eo{options_.encoding, exchange_tag_base, options_.max_message_bytes};
    // Composites into `buffer` (of the partial's own format: the partial's
    // pixels are copied, sent from where they are, never converted).
    auto run_in_place = [&]<class Accum>(image<Accum>& buffer, auto wire_tag) {
      using W = typename decltype(wire_tag)::type;
      const fill_plan& fill = buffers_.fill;
      const std::int64_t copied = fill_working_buffer<Accum, In, Blend>(buffer, layout_, buffer.bounds(), me, view,
                                                                        std::span<const rect>(fill.regions));
      const rect my_rect = intersect(layout_.rects[std::size_t(me)], view.bounds());
      const partial_source<Accum> source{view.subview(my_rect), &fill};
      traffic t = exchange<W, Accum, Blend>(comm_->get(), layout_, schedule_, buffer, eo, buffers_.exchange, &source, failure);
      t.note_copied(copied);
      return t;
    };
    if constexpr (std::is_same_v<In, rgba8>) {
      if (roles_.composites_in_rgba8) return run_in_place(buffers_.working8, std::type_identity<rgba8>{});
    }
    if constexpr (std::is_same_v<In, rgba32f>) {
      return visit_format(options_.wire, [&]<class W>() { return run_in_place(buffers_.working, std::type_identity<W>{}); });
    } else {
      image<rgba32f>& buffer = buffers_.working;
      const std::int64_t copied = fill_working_buffer<rgba32f, In, Blend>(buffer, layout_, buffer.bounds(), me, view);
      traffic t = visit_format(options_.wire, [&]<class W>() {
        return exchange<W, rgba32f, Blend>(comm_->get(), layout_, schedule_, buffer, eo, buffers_.exchange, nullptr, failure);
      });
      t.note_copied(copied);
      return t;
    }
  }

  // Step 6: the result, in the final format, with the background, from the
  // float working buffer or (native: the native 8-bit path) the rgba8 one.
  // Returns the bytes this rank copied doing so.
  std::int64_t finish(frame& f, held_failure& failure, bool native) {
    std::int64_t copied = 0;
    auto from = [&]<class Final, class Accum>(image<Accum>& buffer) {
      if (options_.result.gather) {
        f.owned.clear();
        copied = gather<Final, Blend, Accum>(comm_->get(), layout_, schedule_, buffer, options_.result.root,
                                             options_.encoding, options_.background, f.final_image, buffers_.gather,
                                             failure, options_.max_message_bytes, gather_tag,
                                             options_.collective_gather_from);
      } else {
        f.final_image = any_image::held_in_pieces();
        attempt(failure, rank(), "result", [&] {
          copied = keep_owned<Final, Blend, Accum>(layout_, schedule_, rank(), buffer, options_.background, f.owned,
                                                   buffers_.gather, unowned_);
        });
      }
    };
    if (native) {
      from.template operator()<rgba8>(buffers_.working8);
    } else {
      visit_format(options_.final_format, [&]<class Final>() { from.template operator()<Final>(buffers_.working); });
    }
    return copied;
  }

  // Step 7 (throws on every rank if any rank holds a failure).
  frame_stats frame_statistics(const traffic& t, double plan_s, double exchange_s, double gather_s, double total_s,
                               double compute_s, const frame_times& times, const held_failure& failure) {
    frame_stats st = local_frame_stats(options_.method.name, options_.wire, options_.final_format, size(), schedule_,
                                       t, plan_s, exchange_s, gather_s, total_s);
    st.compute_seconds = compute_s;
    st.root = options_.result.gather ? options_.result.root : -1;
    st.metadata_seconds = times.metadata;
    st.planning_seconds = times.planning;
    st.local_metadata_bytes = times.metadata_bytes;
    st.local_plan_reused = reused_;
    reduce_frame_stats(comm_->get(), st, failure, stats_op_.get());
    return st;
  }

  std::unique_ptr<detail::owned_comm> comm_;
  options options_;
  std::optional<error> options_error_;
  std::uint32_t fingerprint_ = 0;
  std::optional<error> local_error_;
  layout layout_;
  schedule schedule_;
  plan_options plan_options_;  // what schedule_ was planned with
  bool plan_valid_ = false;    // schedule_ is the plan of layout_ and plan_options_
  bool reused_ = false;        // this frame reused it
  // What a steady frame compares with: the last frame's records (the same on
  // every rank), this rank's tight rects and roles then; valid while plan_valid_
  // (set only by a frame that ran to the end, reset with the plan).
  std::vector<frame_record> last_records_;
  std::vector<tile_rect> last_tiles_;
  frame_roles last_roles_;
  frame_roles roles_;          // this frame's, set first (dsh/mpi/roles.hpp)
  auto_tiles_state auto_;
  std::optional<cost_model> model_;
  frame_buffers buffers_;
  stats_reduction_op stats_op_;  // created once, not every frame
  // Per-frame lists kept for their allocations (a steady frame allocates nothing).
  std::vector<tile_rect> my_tiles_;
  std::vector<int> record_ints_, seen_;
  std::vector<frame_record> records_;
  layout incoming_;
  // Distributed: the screen's pixels without an owner region that this rank
  // takes, planned with schedule_ (dsh/unowned.hpp).
  std::vector<rect> unowned_;
  unowned_workspace unowned_ws_;
  any_image straight_;  // options.straight_alpha: this frame's partial, premultiplied
  image<rgba8> rounded_;  // rounds_partials_to_rgba8: this frame's active pixels, rounded (record_rounded)
  std::vector<std::pair<int, int>> rounded_spans_;  // record_rounded: each row's rounded span [x0, x1)

  // Steps 2-7 of a frame whose step 1 made `mine` (t0: when the frame began;
  // copied: the bytes step 1 wrote, the rounded partial's).
  template <class In>
  void run_frame(image_view<const In> view, frame_record mine, frame& f, double t0, std::int64_t copied = 0);
};

template <blend_policy Blend>
template <class P>
void basic_compositor<Blend>::composite_into(image_view<P> local, int visibility_position, frame& f,
                                             std::optional<std::int64_t> frame_number) {
  using In = std::remove_const_t<P>;
  try {
    const double t0 = MPI_Wtime();
    roles_ = roles_of(options_, rank(), format_of_input<In>());
    std::optional<error> read_error;
    const image_view<const In> view = read_partial(image_view<const In>(local), read_error);
    my_tiles_.clear();
    const std::int64_t number = frame_number.value_or(frame_record::no_frame_number);
    if constexpr (std::is_same_v<In, rgba32f> || std::is_same_v<In, rgba16f>) {
      if (roles_.rounds_partials) {
        frame_record mine;
        const image_view<const rgba8> rounded = record_rounded(view, visibility_position, number, read_error, mine);
        run_frame(rounded, mine, f, t0, rounded.bounds().area() * std::int64_t(sizeof(rgba8)));
        return;
      }
    }
    frame_record mine = local_record(view, visibility_position, my_tiles_, number);
    hold_read_error(read_error, mine);
    run_frame(view, mine, f, t0);
  } catch (...) {
    // Every rank gets here alike (the errors above are collective): the
    // next frame estimates tilings afresh on every rank, and plans afresh.
    auto_.reset();
    plan_valid_ = false;
    throw;
  }
}

template <blend_policy Blend>
template <class In>
void basic_compositor<Blend>::run_frame(image_view<const In> view, frame_record mine, frame& f, double t0,
                                        std::int64_t copied) {
  std::vector<tile_rect>& my_tiles = my_tiles_;
  frame_times times;
  mine.unchanged = expects_steady<In>(mine, f) ? 1 : 0;
  const double m0 = MPI_Wtime();
  exchange_records(comm_->get(), mine, record_ints_, records_);
  const std::vector<frame_record>& records = records_;
  times.metadata = MPI_Wtime() - m0;
  times.metadata_bytes = std::int64_t(frame_record::ints * sizeof(int)) * size();  // sent 1, received n - 1
  agree_on_records(records);
  held_failure failure;  // local failures from here on, agreed in steps 4 and 7
  if (steady_frame(records)) {
    reused_ = true;
  } else {
    plan_frame(view, records, my_tiles, failure, times);
    prepare<In>(f, failure, times);
  }
  const double t1 = MPI_Wtime();
  traffic t = run_exchange(view, failure);
  const double t2 = MPI_Wtime();
  t.note_copied(copied + finish(f, failure, roles_.composites_in_rgba8));
  const double t3 = MPI_Wtime();
  // Compute: the frame less what this rank spent blocked in MPI (the
  // metadata's collectives, the agreement, waiting for messages).
  const double waited = times.metadata + times.agreement + buffers_.exchange.waited +
                        (options_.result.gather ? buffers_.gather.waited : 0.0);
  f.stats = frame_statistics(t, t1 - t0, t2 - t1, t3 - t2, t3 - t0, std::max(0.0, (t3 - t0) - waited), times, failure);
  remember_frame();
  // Automatic tiles learn from this frame's time (reduced: the same on every rank).
  if (options_.method.tiled && options_.tiles.automatic) auto_.observe(f.stats.composite.max);
}

// The compositor with ordered premultiplied over.
using compositor = basic_compositor<over_blend>;

// The frame (composite_into, all that a frame runs) for rgba32f, rgba16f and
// rgba8 partials with over, compiled once in a program instead of in every
// file that calls composite() (about 16 s each at -O2, whatever the wire
// and final formats: examples/bench/compile_time.py): define
// DSH_EXTERN_COMPOSITOR for every file (or the whole target) and include
// dsh/mpi/compositor_instances.hpp in exactly one file, which compiles them.
// Other partial formats and blend policies are compiled where they are
// used, as without the macro.
#define DSH_DETAIL_COMPOSITOR_INSTANCES(kind)                                                                        \
  kind template void basic_compositor<over_blend>::composite_into<rgba32f>(image_view<rgba32f>, int, frame&,        \
                                                                           std::optional<std::int64_t>);           \
  kind template void basic_compositor<over_blend>::composite_into<const rgba32f>(image_view<const rgba32f>, int,    \
                                                                                 frame&, std::optional<std::int64_t>); \
  kind template void basic_compositor<over_blend>::composite_into<rgba16f>(image_view<rgba16f>, int, frame&,        \
                                                                           std::optional<std::int64_t>);           \
  kind template void basic_compositor<over_blend>::composite_into<const rgba16f>(image_view<const rgba16f>, int,    \
                                                                                 frame&, std::optional<std::int64_t>); \
  kind template void basic_compositor<over_blend>::composite_into<rgba8>(image_view<rgba8>, int, frame&,            \
                                                                         std::optional<std::int64_t>);             \
  kind template void basic_compositor<over_blend>::composite_into<const rgba8>(image_view<const rgba8>, int, frame&, \
                                                                               std::optional<std::int64_t>);
#if defined(DSH_EXTERN_COMPOSITOR)
DSH_DETAIL_COMPOSITOR_INSTANCES(extern)
#endif

}  // namespace dsh::mpi
