// dsh/mpi/compositor.hpp — one collective call that composites every rank's
// partial image: what a sort-last renderer drops in.
//
//   dsh::mpi::compositor c(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {8, 8},
//                                           .result = dsh::mpi::result::gather(0), .width = 512, .height = 512});
//   dsh::mpi::frame f = c.composite(local_view, visibility_position);   // f.final_image on rank 0
//
// Per frame, each step in its own header:
//  1. local checks and active bounds (dsh/bounds.hpp, dsh/validate_pixels.hpp);
//  2. one MPI_Allgather of fixed records (record.hpp, metadata.hpp): every
//     rank sees the same first problem — options that differ, a local error,
//     positions that are not a permutation — and throws the same dsh::error
//     before any pixel moves (agreement.hpp);
//  3. tight per-tile rects (metadata.hpp), planning (the strategy table,
//     dsh/plan.hpp; dsh::deliver_to when gathering; validation if asked);
//  4. the exchange engine (exchange.hpp) over this rank's working buffer;
//  5. background and final format, gathered or kept (gather.hpp);
//  6. statistics reduced over ranks (frame_stats.hpp).
#pragma once

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "dsh/any_image.hpp"
#include "dsh/blend.hpp"
#include "dsh/bounds.hpp"
#include "dsh/cost_model.hpp"
#include "dsh/deliver.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/calibration.hpp"
#include "dsh/mpi/communicator.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/frame_stats.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/message_limits.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/validate.hpp"
#include "dsh/validate_pixels.hpp"
#include "dsh/working_buffer.hpp"

namespace dsh::mpi {

struct frame {
  any_image final_image;       // gather: the whole screen on the root (options.final_format), empty elsewhere
  std::vector<any_image> owned;  // distributed: this rank's final regions (bounds = region)
  frame_stats stats;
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

  [[nodiscard]] int rank() const noexcept { return comm_->rank(); }
  [[nodiscard]] int size() const noexcept { return comm_->size(); }
  [[nodiscard]] const options& settings() const noexcept { return options_; }
  // The layout and schedule of the last frame (the same on every rank).
  [[nodiscard]] const layout& last_layout() const noexcept { return layout_; }
  [[nodiscard]] const schedule& last_schedule() const noexcept { return schedule_; }
  // Estimates of every candidate tiling when tiles are automatic (the latest).
  [[nodiscard]] const std::vector<tiles_estimate>& last_tile_estimates() const noexcept { return estimates_; }

  // Collective: the cost model's parameters, measured on the first call
  // (dsh/mpi/calibration.hpp), then remembered.
  const cost_model& measure_cost_model() {
    if (!model_) model_ = calibrate_cost_model(comm_->get());
    return *model_;
  }

  // Collective: every rank calls it with its partial image (premultiplied,
  // any pixel format, inside the options' screen) and its visibility
  // position (0 = front-most; a permutation across ranks).
  template <class P>
  frame composite(image_view<P> local, int visibility_position) {
    frame f;
    composite_into(local, visibility_position, f);
    return f;
  }
  template <pixel_format P>
  frame composite(const image<P>& local, int visibility_position) {
    return composite(local.const_view(), visibility_position);
  }

  // As composite(), reusing f's images and this compositor's buffers: a
  // renderer that composites frame after frame allocates only when sizes grow.
  template <class P>
  void composite_into(image_view<P> local, int visibility_position, frame& f) {
    using In = std::remove_const_t<P>;
    const image_view<const In> view(local);
    const double t0 = MPI_Wtime();
    std::vector<tile_rect> my_tiles;
    const frame_record mine = local_record(view, visibility_position, my_tiles);
    const std::vector<frame_record> records = exchange_records(comm_->get(), mine);
    agree_on_records(records);
    plan_frame(view, records, my_tiles);
    const double t1 = MPI_Wtime();
    const traffic t = run_exchange(view);
    const double t2 = MPI_Wtime();
    finish(f);
    const double t3 = MPI_Wtime();
    f.stats = frame_statistics(t, t1 - t0, t2 - t1, t3 - t2, t3 - t0);
  }
  template <pixel_format P>
  void composite_into(const image<P>& local, int visibility_position, frame& f) {
    composite_into(local.const_view(), visibility_position, f);
  }

 private:
  // The tiling a tiled strategy uses on this screen: the options' grid,
  // clamped to one tile per pixel row and column.
  [[nodiscard]] tiling fixed_tiling() const {
    return tiling(options_.width, options_.height, std::min(options_.tiles.columns, options_.width),
                  std::min(options_.tiles.rows, options_.height));
  }
  [[nodiscard]] bool fixed_tight_tiles() const {
    return options_.method.tiled && !options_.tiles.automatic && options_.tight_tiles;
  }

  // Step 1: this rank's record; errors are held back until everyone knows.
  template <class In>
  frame_record local_record(image_view<const In> view, int visibility_position, std::vector<tile_rect>& my_tiles) {
    frame_record r;
    r.visibility_position = visibility_position;
    r.fingerprint = fingerprint_;
    local_error_.reset();
    try {
      if (options_error_) throw *options_error_;
      const rect screen{0, 0, options_.width, options_.height};
      if (!view.empty() && !screen.contains(view.bounds()))
        throw error(rank(), "view bounds", to_string(view.bounds()),
                    "outside the " + std::to_string(options_.width) + "x" + std::to_string(options_.height) + " screen");
      if (options_.validate) validate_pixels(view, rank());
      if (fixed_tight_tiles()) {
        my_tiles = active_bounds_per_tile<Blend>(view, fixed_tiling());
        for (const tile_rect& tr : my_tiles) r.active = unite(r.active, tr.bounds);
      } else {
        r.active = active_bounds<Blend>(view);
      }
    } catch (const error& e) {
      local_error_ = error(e.rank() >= 0 ? e.rank() : rank(), e.field(), e.value(), e.problem());
    } catch (const std::bad_alloc&) {
      local_error_ = error(rank(), "bounds", "", "out of memory");
    }
    r.failed = local_error_ ? 1 : 0;
    r.tile_rects = int(my_tiles.size());
    return r;
  }

  // Step 2: the same verdict on every rank.
  void agree_on_records(const std::vector<frame_record>& records) {
    for (const frame_record& r : records)
      if (r.fingerprint != records[0].fingerprint) throw_options_mismatch(comm_->get(), records, options_);
    for (int q = 0; q < int(records.size()); ++q)
      if (records[std::size_t(q)].failed) throw_everywhere(comm_->get(), q, local_error_);
  }

  // Step 3: the layout and the schedule, identical on every rank.
  template <class In>
  void plan_frame(image_view<const In> view, const std::vector<frame_record>& records, std::vector<tile_rect>& my_tiles) {
    layout l = layout_from_records(records, options_.width, options_.height);
    plan_options po{1, 1, options_.k};
    if (options_.method.tiled) {
      tiling t;
      if (!options_.tiles.automatic) {
        t = fixed_tiling();
        if (options_.tight_tiles) share_tight_rects(comm_->get(), l, records, my_tiles, t);
      } else {
        // Estimating every candidate tiling means planning each: on the first
        // frame and every auto_interval frames after, not every frame.
        if (estimates_.empty() || ++frames_since_estimate_ >= options_.auto_interval) {
          estimates_ = estimate_tilings(options_.method, l, measure_cost_model(), bytes_per_pixel(options_.wire), 32,
                                        options_.k);
          frames_since_estimate_ = 0;
        }
        const tiles_estimate best = best_tiles(estimates_);
        t = tiling(l.width, l.height, best.columns, best.rows);
        if (options_.tight_tiles) {
          my_tiles = active_bounds_per_tile<Blend>(view, t);
          std::vector<frame_record> counts = records;
          std::vector<int> all(records.size());
          const int count = int(my_tiles.size());
          detail::check(MPI_Allgather(&count, 1, MPI_INT, all.data(), 1, MPI_INT, comm_->get()), "MPI_Allgather");
          for (std::size_t q = 0; q < counts.size(); ++q) counts[q].tile_rects = all[q];
          share_tight_rects(comm_->get(), l, counts, my_tiles, t);
        }
      }
      po.tile_columns = t.columns();
      po.tile_rows = t.rows();
    }
    // Planning, reshaping and checking fail (or not) alike on every rank: they
    // see the same layout.
    schedule s = make_plan(options_.method, l, po);
    if (options_.result.gather && options_.deliver_to_root && options_.wire == format::rgba32f)
      s = deliver_to(l, std::move(s), options_.result.root);
    if (options_.validate) validate(l, s);
    check_message_sizes(l, s, bytes_per_pixel(options_.wire), bytes_per_pixel(options_.final_format));
    layout_ = std::move(l);
    schedule_ = std::move(s);
  }

  // Step 4: this rank's buffer, then the exchange. A gathering root works in
  // a whole-screen buffer that becomes the final image, so its own tiles are
  // never copied. Float partials: only the pixels this rank receives into or
  // owns are copied into the buffer; what it only sends goes out straight
  // from the partial (plan_fill). Other formats: the whole buffer.
  template <class In>
  traffic run_exchange(image_view<const In> view) {
    const int me = rank();
    const bool root_gathers = options_.result.gather && me == options_.result.root;
    const rect buffer_rect = root_gathers ? layout_.screen() : buffer_hulls(layout_, schedule_)[std::size_t(me)];
    // Allocation may fail on one rank only: agreed before anyone waits on it.
    agree_on(comm_->get(), me, "working buffer", [&] { buffer_.reshape(buffer_rect); });
    std::optional<partial_source<rgba32f>> source;
    if constexpr (std::is_same_v<In, rgba32f>) {
      fill_ = plan_fill(layout_, schedule_, me);
      fill_working_buffer<rgba32f, In, Blend>(buffer_, layout_, buffer_rect, me, view, std::span<const rect>(fill_.regions));
      const rect my_rect = intersect(layout_.rects[std::size_t(me)], view.bounds());
      source = partial_source<rgba32f>{view.subview(my_rect), &fill_};
    } else {
      fill_working_buffer<rgba32f, In, Blend>(buffer_, layout_, buffer_rect, me, view);
    }
    return visit_format(options_.wire, [&]<class W>() {
      return exchange<W, rgba32f, Blend>(comm_->get(), layout_, schedule_, buffer_, exchange_options{options_.encoding},
                                         &workspace_, source ? &*source : nullptr);
    });
  }

  // Step 5: the result, in the final format, with the background.
  void finish(frame& f) {
    visit_format(options_.final_format, [&]<class Final>() {
      if (options_.result.gather) {
        f.owned.clear();
        gather<Final, Blend>(comm_->get(), layout_, schedule_, buffer_, options_.result.root, options_.encoding,
                             options_.background, f.final_image, gather_);
      } else {
        f.final_image = any_image();
        keep_owned<Final, Blend>(schedule_, rank(), buffer_, options_.background, f.owned, gather_);
      }
    });
  }

  // Step 6.
  frame_stats frame_statistics(const traffic& t, double plan_s, double exchange_s, double gather_s, double total_s) {
    frame_stats st;
    st.method = std::string(options_.method.name);
    st.wire = std::string(to_string(options_.wire));
    st.final_format = std::string(to_string(options_.final_format));
    st.ranks = size();
    st.stages = schedule_.stage_count();
    st.tile_columns = schedule_.tile_columns;
    st.tile_rows = schedule_.tile_rows;
    st.local = t;
    st.plan_seconds = plan_s;
    st.exchange_seconds = exchange_s;
    st.gather_seconds = gather_s;
    st.total_seconds = total_s;
    reduce_frame_stats(comm_->get(), st);
    return st;
  }

  std::unique_ptr<detail::owned_comm> comm_;
  options options_;
  std::optional<error> options_error_;
  std::uint32_t fingerprint_ = 0;
  std::optional<error> local_error_;
  layout layout_;
  schedule schedule_;
  std::vector<tiles_estimate> estimates_;
  int frames_since_estimate_ = 0;
  std::optional<cost_model> model_;
  image<rgba32f> buffer_;  // the working buffer, reused from frame to frame
  exchange_workspace workspace_;
  gather_workspace gather_;
  fill_plan fill_;  // this frame's, kept for its allocations
};

// The compositor with ordered premultiplied over.
using compositor = basic_compositor<over_blend>;

}  // namespace dsh::mpi
