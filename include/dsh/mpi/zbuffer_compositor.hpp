// dsh/mpi/zbuffer_compositor.hpp — one collective call that composites every
// rank's colour + depth partial by depth (the z-buffer, dsh/zbuffer.hpp):
// what a renderer of opaque geometry (isosurfaces, meshes, particles) drops in.
//
//   dsh::mpi::zbuffer_compositor<dsh::rgbz32f> c(MPI_COMM_WORLD, {.method = dsh::method::dsh_rf, .tiles = {4, 4},
//                                                 .width = 512, .height = 512});
//   dsh::mpi::depth_frame<dsh::rgbz32f> f = c.composite(local_view);   // f.final_image on rank 0
//
// No visibility position: the operator is commutative, so every method plans
// an unordered schedule (plan_options::ordered = false; DSH pairs any two
// ranks of a tile) and the result does not depend on the pairing. A pixel at
// the far pixel (colour 0, z = 1) is inactive: it is not sent (active-pixel
// runs), and a partial's rect is the bounds of its other pixels. The result
// keeps depth beside colour (renderers overlay annotations with it); where
// nothing was drawn it is the far pixel, and the caller puts its background
// there (it is not composited in: a z-buffer has no behind).
//
// Per frame, as dsh::mpi::compositor does (the same headers):
//  1. the partial's pixels checked (dsh::check_depth_pixel: NaN or
//     out-of-range depth, bad colour), in the pass that finds its active bounds;
//  2. one MPI_Allgather of fixed records (record.hpp): options that differ,
//     frame numbers out of step and every rank's first bad pixel are the
//     same dsh::error on every rank before any pixel moves;
//  3. the schedule: every rank plans the whole screen (the strategy table,
//     unordered), or keeps last frame's when the layout did not change;
//  4. buffers sized and agreed on (one MPI_Allreduce);
//  5. the exchange engine (exchange.hpp) with zbuffer_blend;
//  6. gathered to the root (one MPI_Gatherv of the owners' regions, each
//     clipped to its buffer; with deliver_to_root, which is off by default,
//     most tiles end at the root inside the exchange), the far pixel written
//     only where no region is; or kept as the owner's pieces;
//  7. statistics reduced over ranks (frame_stats.hpp), which also carry any
//     failure of steps 5-6 (the same error everywhere). Their traffic counts
//     the gather's messages too (as IceT's ICET_BYTES_SENT does).
//
// Depth as 24-bit fixed point on the wire: zbuffer_compositor<dsh::rgb8z32f,
// dsh::rgb8z24> (6 bytes a pixel instead of 8). Every partial's depth is
// quantized as it is read (dsh::depth24: q = round(z (2^24 - 1))), and the
// working buffers and the wire hold rgb8z24, so the image is the z-buffer
// of the quantized partials, bit for bit, whatever the method: its depth is
// q / (2^24 - 1) of the nearest partial's (within half a step, 2^-25, of its
// z, plus the float's rounding), and its colour that of a partial whose depth
// rounds to the same q, which is the nearest's wherever no other surface
// lies within one step (1 / (2^24 - 1) = 5.96e-8) of it. The result is
// rgb8z32f (depth read back); the partial is not sent straight from the
// caller's image (plan_fill) but read once into the buffer, quantized.
//
// Several partials per rank (a rank holding several blocks; VTK-h's
// compositor takes several AddImage calls per rank): composite() and
// composite_into() also take a span of views, each checked as the one
// partial is (an error names partials[i]), composited by depth on the rank
// into one partial over the union of their bounds, and then composited as
// that one is. The z-buffer is commutative and associative bit for bit, so
// the image is the same as with every partial on a rank of its own.
//
// Not yet here (issue 25): the tight per-tile rects and automatic tiles of
// the ordered compositor.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dsh/bounds.hpp"
#include "dsh/deliver.hpp"
#include "dsh/depth_pixel.hpp"
#include "dsh/encoding.hpp"
#include "dsh/image.hpp"
#include "dsh/layout.hpp"
#include "dsh/mpi/agreement.hpp"
#include "dsh/mpi/chunked.hpp"
#include "dsh/mpi/communicator.hpp"
#include "dsh/mpi/error.hpp"
#include "dsh/mpi/exchange.hpp"
#include "dsh/mpi/frame_stats.hpp"
#include "dsh/mpi/gather.hpp"
#include "dsh/mpi/metadata.hpp"
#include "dsh/mpi/options.hpp"
#include "dsh/mpi/record.hpp"
#include "dsh/mpi/tags.hpp"
#include "dsh/participation.hpp"
#include "dsh/receive.hpp"
#include "dsh/schedule.hpp"
#include "dsh/strategy.hpp"
#include "dsh/unowned.hpp"
#include "dsh/validate.hpp"
#include "dsh/wire.hpp"
#include "dsh/working_buffer.hpp"
#include "dsh/zbuffer.hpp"

namespace dsh::mpi {

// What a zbuffer_compositor is asked to do; every rank must pass the same
// (a fingerprint is checked every frame, naming the first option that differs).
struct zbuffer_options {
  strategy method = dsh::method::dsh_rf;  // a row of dsh::strategies, or your own strategy
  tiles_spec tiles{8, 8};                 // tiled strategies: a fixed grid (clamped to the screen)
  std::vector<int> k{};                   // radix-k factors (empty: default factorization)
  dsh::encoding encoding = dsh::encoding::active_runs;  // active-pixel runs where smaller than raw
  result::spec result = result::gather(0);
  int width = 0;  // the screen: REQUIRED (every rank's view lies inside it)
  int height = 0;
  // Check every pixel of every partial (dsh::check_depth_pixel) in the pass
  // that finds its active bounds; false skips it for a renderer trusted to
  // write valid pixels (a NaN depth then composites to something undefined).
  bool check_pixels = true;
  bool validate = false;  // validate the schedule every frame (dsh/validate.hpp's unordered rule)
  // Gathered: reshape the schedule with dsh::deliver_to, so that tiles end
  // at the root inside the exchange where the schedule allows (a tile's last
  // transfer out of the root reversed, tiles the root has no pixels in sent
  // to it): those need no gather message. The same image (the depth wire is
  // lossless). Off by default: the root then merges or copies every tile into
  // its working buffer and copies that into the image, where the gather
  // writes each owner's tile into the image once. Measured with
  // dsh-bench-zbuffer (head CT, 512^2, grid blocks, dsh-rf:4x4/deliver
  // against /nodeliver in one run): DSH-RF and DSH-SF took 1.8-2.0x as long
  // delivered, at real n = 2 1.2x; binary swap, radix-k and the tree within
  // +-12 % either way (SimGrid modern cluster n = 8 and 64; docs/benchmarks.md).
  bool deliver_to_root = false;
  bool duplicate_communicator = true;  // as options::duplicate_communicator
  std::size_t max_message_bytes = default_max_message_bytes;  // exchange messages above it go in chunks
};

// Every option the ranks must agree on, as (name, canonical text).
[[nodiscard]] inline option_fields agreed_options(const zbuffer_options& o) {
  std::string k;
  for (int v : o.k) k += (k.empty() ? "" : ",") + std::to_string(v);
  return {{"method", std::string(o.method.name)},
          {"tiles", o.tiles.automatic ? std::string("auto")
                                      : std::to_string(o.tiles.columns) + "x" + std::to_string(o.tiles.rows)},
          {"k", k.empty() ? std::string("default") : k},
          {"encoding", std::string(to_string(o.encoding))},
          {"result", o.result.gather ? "gather(" + std::to_string(o.result.root) + ")" : std::string("distributed")},
          {"width", std::to_string(o.width)},
          {"height", std::to_string(o.height)},
          {"check_pixels", o.check_pixels ? "true" : "false"},
          {"validate", o.validate ? "true" : "false"},
          {"deliver_to_root", o.deliver_to_root ? "true" : "false"},
          {"max_message_bytes", std::to_string(o.max_message_bytes)}};
}

// The options' own problems (nullopt: none), the same on every rank.
[[nodiscard]] inline std::optional<error> check_options(const zbuffer_options& o, int ranks) {
  auto bad = [](const std::string& field, const std::string& value, const std::string& why) {
    return std::optional<error>(error(-1, "options." + field, value, why));
  };
  if (o.width < 1 || o.height < 1)
    return bad("width x height", std::to_string(o.width) + "x" + std::to_string(o.height), "the screen must not be empty");
  if (o.result.gather && (o.result.root < 0 || o.result.root >= ranks))
    return bad("result.root", std::to_string(o.result.root), "not a rank of the " + std::to_string(ranks) + "-rank communicator");
  if (o.method.tiled && o.tiles.automatic)
    return bad("tiles", "auto", "the z-buffer compositor takes a fixed tile grid");
  if (o.method.tiled && (o.tiles.columns < 1 || o.tiles.rows < 1))
    return bad("tiles", std::to_string(o.tiles.columns) + "x" + std::to_string(o.tiles.rows), "needs at least 1x1 tiles");
  try {
    detail::check_chunk_limit(o.max_message_bytes);
  } catch (const error& e) {
    return bad(e.field(), e.value(), e.problem());
  }
  return std::nullopt;
}

// One frame's result. Gathered: final_image covers the screen on the root
// (empty elsewhere). Distributed: `owned` holds this rank's pieces, which
// together with the other ranks' cover the screen once (far pixels where
// nothing was drawn). Depth is in every pixel (z), beside the colour.
template <depth_pixel_format P>
struct depth_frame {
  image<P> final_image;
  std::vector<image<P>> owned;
  frame_stats stats;
};

// P: the partials' and the result's format; Wire: the working buffers' and
// the messages' (P itself, or rgb8z24 for P = rgb8z32f).
template <depth_pixel_format P, depth_pixel_format Wire = P>
  requires(std::is_same_v<P, Wire> || (depth_convertible_v<Wire, P> && depth_convertible_v<P, Wire>))
class zbuffer_compositor {
 public:
  // Collective over comm (duplicated unless options.duplicate_communicator
  // is false). Problems with the options are reported by the first
  // composite(), the same on every rank.
  explicit zbuffer_compositor(MPI_Comm comm, zbuffer_options o = {})
      : comm_(std::make_unique<detail::owned_comm>(comm, o.duplicate_communicator)),
        options_(std::move(o)),
        options_error_(check_options(options_, comm_->size())),
        fingerprint_(fields_fingerprint(fields())) {}

  [[nodiscard]] int rank() const noexcept { return comm_->rank(); }
  [[nodiscard]] int size() const noexcept { return comm_->size(); }
  [[nodiscard]] const zbuffer_options& settings() const noexcept { return options_; }
  // The last frame's layout (each rank's active bounds; positions = ranks)
  // and its unordered schedule of the whole screen.
  [[nodiscard]] const layout& last_layout() const noexcept { return layout_; }
  [[nodiscard]] const schedule& last_schedule() const noexcept { return schedule_; }

  // Collective: every rank calls it with its partial (inside the screen; any
  // rect, an empty view for none). frame_number (optional; e.g. the time
  // step) must then be the same on every rank, as for dsh::mpi::compositor.
  // Every rank of the communicator must call it (a rank that never calls
  // leaves the others waiting in MPI; there is no timeout).
  depth_frame<P> composite(image_view<const P> local, std::optional<std::int64_t> frame_number = {}) {
    depth_frame<P> f;
    composite_into(local, f, frame_number);
    return f;
  }
  depth_frame<P> composite(const image<P>& local, std::optional<std::int64_t> frame_number = {}) {
    return composite(local.const_view(), frame_number);
  }
  // Several partials on this rank (any number, 0 included; see the header
  // comment). Collective as the one-partial call.
  depth_frame<P> composite(std::span<const image_view<const P>> partials, std::optional<std::int64_t> frame_number = {}) {
    depth_frame<P> f;
    composite_into(partials, f, frame_number);
    return f;
  }

  // As composite(), reusing f's images and this compositor's buffers. The
  // root takes f.final_image back as its canvas and writes the far pixel
  // only where last frame's image may not hold it: a caller that draws into
  // f.final_image between frames must empty it (f.final_image = {}) first.
  void composite_into(image_view<const P> local, depth_frame<P>& f, std::optional<std::int64_t> frame_number = {}) {
    merge_error_.reset();
    merged_checked_ = false;
    try {
      run_frame(local, f, frame_number.value_or(frame_record::no_frame_number));
    } catch (...) {
      plan_valid_ = false;  // every rank gets here alike (the errors are collective)
      throw;
    }
  }
  void composite_into(std::span<const image_view<const P>> partials, depth_frame<P>& f,
                      std::optional<std::int64_t> frame_number = {}) {
    const image_view<const P> local = merge_partials(partials);
    try {
      run_frame(local, f, frame_number.value_or(frame_record::no_frame_number));
    } catch (...) {
      plan_valid_ = false;
      throw;
    }
  }

 private:
  using zb = zbuffer_blend;
  static constexpr bool quantized = !std::is_same_v<P, Wire>;

  // Several partials into one (merged_), each checked first (bounds inside
  // the screen, every pixel when checking): a problem is held in
  // merge_error_ and reported by the frame's records, the same on every
  // rank. One partial is used as it is (checked in the bounds pass).
  image_view<const P> merge_partials(std::span<const image_view<const P>> parts) {
    merge_error_.reset();
    merged_checked_ = false;
    if (parts.size() == 1) return parts[0];
    try {
      const rect screen{0, 0, options_.width, options_.height};
      const bool check = options_.check_pixels || options_.validate;
      rect all{};
      for (std::size_t i = 0; i < parts.size(); ++i) {
        const image_view<const P>& v = parts[i];
        const std::string name = "partials[" + std::to_string(i) + "]";
        if (v.empty()) continue;
        if (!screen.contains(v.bounds()))
          throw error(rank(), name + ".bounds", to_string(v.bounds()),
                      "outside the " + std::to_string(options_.width) + "x" + std::to_string(options_.height) + " screen");
        if (check)
          for (int y = v.bounds().y0; y < v.bounds().y1; ++y) {
            const auto row = v.row(y, v.bounds().x0, v.bounds().x1);
            const int bad = first_invalid_depth_pixel(row.data(), int(row.size()));
            if (bad < int(row.size())) {
              try {
                check_depth_pixel(row[std::size_t(bad)], v.bounds().x0 + bad, y, rank());
              } catch (const error& e) {
                throw error(rank(), name + "." + e.field(), e.value(), e.problem());
              }
            }
          }
        all = unite(all, v.bounds());
      }
      merged_.reshape(all);
      std::fill(merged_.pixels().begin(), merged_.pixels().end(), far_pixel<P>());
      for (const image_view<const P>& v : parts)
        for (int y = v.bounds().y0; y < v.bounds().y1; ++y)
          zb::into_back<P, P>(v.row(y, v.bounds().x0, v.bounds().x1), merged_.view().row(y, v.bounds().x0, v.bounds().x1));
      merged_checked_ = check;
      return merged_.const_view();
    } catch (const error& e) {
      merge_error_ = e;
    } catch (const std::bad_alloc&) {
      merge_error_ = error(rank(), "partials", std::to_string(parts.size()) + " partials", "out of memory merging them");
    }
    return {};
  }

  // The options every rank must agree on, with the formats (a rank built
  // with another Wire or P would misread every message).
  [[nodiscard]] option_fields fields() const {
    option_fields f = agreed_options(options_);
    f.push_back({"format", std::string(depth_traits<P>::name)});
    f.push_back({"wire", std::string(depth_traits<Wire>::name)});
    return f;
  }

  // Step 1: this rank's record; a problem is held in local_error_.
  frame_record local_record(image_view<const P> view, std::int64_t frame_number) {
    frame_record r;
    r.visibility_position = rank();  // the z-buffer ignores it; positions must only be a permutation
    r.fingerprint = fingerprint_;
    r.frame_number = frame_number;
    local_error_.reset();
    try {
      if (options_error_) throw *options_error_;
      if (merge_error_) throw *merge_error_;
      const rect screen{0, 0, options_.width, options_.height};
      if (!view.empty() && !screen.contains(view.bounds()))
        throw error(rank(), "view bounds", to_string(view.bounds()),
                    "outside the " + std::to_string(options_.width) + "x" + std::to_string(options_.height) + " screen");
      const bool check = (options_.check_pixels || options_.validate) && !merged_checked_;  // merged: checked already
      const int me = rank();
      // Every pixel checked a vector at a time (first_invalid_depth_pixel),
      // the first bad one named; the bounds then scan in from both ends.
      r.active = dsh::detail::active_bounds_with<zb>(view, [&](auto row, int y) {
        if (!check) return;
        const int bad = first_invalid_depth_pixel(row.data(), int(row.size()));
        if (bad < int(row.size())) check_depth_pixel(row[std::size_t(bad)], view.bounds().x0 + bad, y, me);
      });
    } catch (const error& e) {
      if (options_error_) local_error_ = e;  // every rank's (the same options everywhere): no rank named
      else local_error_ = error(e.rank() >= 0 ? e.rank() : rank(), e.field(), e.value(), e.problem());
    } catch (const std::bad_alloc&) {
      local_error_ = error(rank(), "bounds", "", "out of memory");
    }
    r.failed = local_error_ ? 1 : 0;
    return r;
  }

  // Step 2: the same verdict on every rank.
  void agree_on_records() {
    for (const frame_record& r : records_)
      if (r.fingerprint != records_[0].fingerprint) throw_fields_mismatch(comm_->get(), records_, fields());
    if (std::optional<error> skew = frame_number_skew(records_)) throw *skew;
    std::vector<int> failed;
    for (int q = 0; q < int(records_.size()); ++q)
      if (records_[std::size_t(q)].failed) failed.push_back(q);
    if (!failed.empty()) throw_every_failure(comm_->get(), failed, local_error_);
  }

  // Step 3: the unordered plan of the whole screen (or last frame's).
  void plan(held_failure& failure) {
    layout_from_records(records_, options_.width, options_.height, incoming_, seen_);
    reused_ = plan_valid_ && incoming_.rects == layout_.rects && incoming_.order == layout_.order &&
              incoming_.width == layout_.width && incoming_.height == layout_.height;
    if (reused_) return;
    plan_valid_ = false;
    attempt(failure, rank(), "planning", [&] {
      plan_options po;
      if (options_.method.tiled) {
        po.tile_columns = std::min(options_.tiles.columns, options_.width);
        po.tile_rows = std::min(options_.tiles.rows, options_.height);
      }
      po.k = options_.k;
      po.ordered = false;
      schedule s = [&] {
        try {
          return make_plan(options_.method, incoming_, po);
        } catch (const error& e) {
          throw as_options_error(e);
        }
      }();
      if (options_.result.gather && options_.deliver_to_root) s = deliver_to(incoming_, std::move(s), options_.result.root);
      if (options_.method.tiled) sort_tasks_by_tile(s);
      if (options_.validate) validate(incoming_, s);
      std::swap(layout_, incoming_);
      schedule_ = std::move(s);
      hull_ = dsh::detail::buffer_hulls(layout_, schedule_)[std::size_t(rank())];
      if constexpr (!quantized) fill_ = plan_fill(layout_, schedule_, rank());  // 24-bit depth fills the whole hull
      owned_.clear();
      for (const owner_region& o : schedule_.owners)
        if (o.owner == rank()) owned_.push_back(o.region);
      if (!options_.result.gather) unowned_regions_into(unowned_, layout_, schedule_, rank(), unowned_ws_);
      reserve_exchange<Wire>(exchange_, layout_, schedule_, rank());
      if (options_.result.gather && rank() == options_.result.root) reserve_gather_at_root();
      plan_valid_ = true;
    }, -1);
  }

  // The root's buffer for every gather message (the largest each owner's
  // regions can take, raw), so that the gather allocates nothing.
  void reserve_gather_at_root() {
    std::vector<std::int64_t>& pixels = gather_.owner_pixels;
    std::vector<std::int64_t>& regions = gather_.owner_regions;
    pixels.assign(std::size_t(size()), 0);
    regions.assign(std::size_t(size()), 0);
    for (const owner_region& o : schedule_.owners) {
      pixels[std::size_t(o.owner)] += o.region.area();
      ++regions[std::size_t(o.owner)];
    }
    std::size_t total = 0;
    for (int q = 0; q < size(); ++q)
      if (q != options_.result.root && regions[std::size_t(q)] > 0)
        total += dsh::mpi::detail::gather_units(std::size_t(raw_message_bytes(regions[std::size_t(q)], pixels[std::size_t(q)], sizeof(Wire))) +
                                                region_trailer_bytes(std::size_t(regions[std::size_t(q)]))) *
                 dsh::mpi::detail::gather_unit;
    gather_.all.reserve(total);
  }

  // Step 6, gathered: every owner's regions (clipped to its buffer, the
  // pixels it may hold) to the root in one MPI_Gatherv; the root's image
  // starts at the far pixel. Returns the bytes this rank copied; the
  // messages go into t.
  std::int64_t gather_result(depth_frame<P>& f, held_failure& failure, traffic& t) {
    const int me = rank(), n = size(), root = options_.result.root;
    std::int64_t copied = 0;
    // Only the drawn pixels of each owner's regions move (nobody drew
    // outside every rank's rect: the far pixel there).
    const rect drawn = dsh::mpi::detail::drawn_bounds(layout_);
    std::vector<rect>& sent = gather_.sent;
    dsh::mpi::detail::clip_regions_into(sent, owned_, intersect(buffer_.bounds(), drawn));
    if (me != root) {
      f.final_image = image<P>();
      attempt(failure, me, "gather", [&] {
        if (sent.empty()) {
          gather_.message.clear();
          return;
        }
        build_message<Wire, Wire, zb>(gather_.message, buffer_.const_view(), sent, options_.encoding, scratch_);
        dsh::mpi::detail::append_region_trailer(gather_.message, sent);
      });
      // A failed rank sends nothing; the frame statistics then carry its
      // failure to every rank (step 7), so the root need not tell.
      if (failure.any()) gather_.message.clear();
      const std::size_t bytes = gather_.message.size();
      if (bytes > 0) {
        std::int64_t pixels = 0;
        for (const rect& r : sent) pixels += r.area();
        t.note_sent(pixels, std::int64_t(bytes));
      }
      const double w0 = MPI_Wtime();
      dsh::mpi::detail::gather_messages(comm_->get(), me, n, root, gather_.message, bytes, gather_.all, gather_.sizes,
                                        gather_.at, gather_.counts, gather_.displs);
      gather_.waited = MPI_Wtime() - w0;
      return 0;
    }
    bool ready = false;
    std::vector<rect>& covered = gather_.covered;  // the pixels written from a buffer; the far pixel elsewhere
    covered.assign(sent.begin(), sent.end());
    attempt(failure, me, "gather", [&] {
      image<P>& img = f.final_image;
      img.reshape(layout_.screen());  // a frame passed back keeps its allocation
      for (const rect& r : sent) copied += copy_pixels(buffer_.const_view().subview(r), img.view()).area() * std::int64_t(sizeof(P));
      ready = true;
    });
    gather_.message.clear();
    const double w0 = MPI_Wtime();
    dsh::mpi::detail::gather_messages(comm_->get(), me, n, root, gather_.message, 0, gather_.all, gather_.sizes, gather_.at,
                                      gather_.counts, gather_.displs);
    gather_.waited = MPI_Wtime() - w0;  // the root waits here for the slowest owner
    if (!ready || failure.any()) {
      gather_.canvas = 0;
      return copied;
    }
    for (int q = 0; q < n; ++q) {
      const std::size_t bytes = std::size_t(gather_.sizes[std::size_t(q)]);
      if (q == root || bytes == 0) continue;
      attempt(failure, me, "gather", [&] {
        std::span<const std::byte> msg(gather_.all.data() + gather_.at[std::size_t(q)], bytes);
        dsh::mpi::detail::read_region_trailer(gather_.named, msg, layout_.screen(), q);
        parse_message_into<Wire>(gather_.pieces, msg, gather_.named, q);
        std::int64_t pixels = 0;
        for (const rect& r : gather_.named) pixels += r.area();
        t.note_received(pixels, std::int64_t(bytes));
        for (const piece_view& p : gather_.pieces) {
          copy_piece<P, Wire, zb>(f.final_image.view(), p);
          copied += p.region.area() * std::int64_t(sizeof(P));
        }
        covered.insert(covered.end(), gather_.named.begin(), gather_.named.end());
      });
    }
    // The far pixel wherever no region was written (the owners' regions are
    // disjoint, and so are their clipped parts): everywhere in a new image;
    // in last frame's image handed back (composite_into), only inside last
    // frame's drawn bounds, since outside them it holds the far pixel
    // already (nothing is written outside the drawn bounds).
    if (!failure.any()) {
      image<P>& img = f.final_image;
      const rect whole = layout_.screen();
      const bool kept = gather_.canvas != 0 && gather_.canvas == img.storage() && gather_.canvas_screen == whole;
      const rect to_fill = kept ? intersect(whole, gather_.canvas_drawn) : whole;
      if (!to_fill.empty())
        dsh::mpi::detail::fill_uncovered<P>(img.view().subview(to_fill), covered, far_pixel<P>(), gather_.row_start,
                                            gather_.row_next, gather_.row_spans);
      gather_.canvas = img.storage();
      gather_.canvas_screen = whole;
      gather_.canvas_drawn = drawn;
    } else {
      gather_.canvas = 0;
    }
    return copied;
  }

  // Step 6, distributed: this rank's owner regions and the unowned pixels it
  // takes (far), as pieces.
  std::int64_t keep_result(depth_frame<P>& f) {
    std::int64_t copied = 0;
    f.final_image = image<P>();
    f.owned.resize(owned_.size() + unowned_.size());
    for (std::size_t i = 0; i < f.owned.size(); ++i) {
      const rect& r = i < owned_.size() ? owned_[i] : unowned_[i - owned_.size()];
      image<P>& piece = f.owned[i];
      piece.reshape(r);
      std::fill(piece.pixels().begin(), piece.pixels().end(), far_pixel<P>());
      if (i < owned_.size()) copied += copy_pixels(buffer_.const_view(), piece.view()).area() * std::int64_t(sizeof(P));
    }
    return copied;
  }

  void run_frame(image_view<const P> view, depth_frame<P>& f, std::int64_t frame_number) {
    const double t0 = MPI_Wtime();
    const frame_record mine = local_record(view, frame_number);
    const double m0 = MPI_Wtime();
    exchange_records(comm_->get(), mine, record_ints_, records_);
    const double metadata = MPI_Wtime() - m0;
    double waited = metadata;
    agree_on_records();
    held_failure failure;
    const double p0 = MPI_Wtime();
    plan(failure);
    const double planning = MPI_Wtime() - p0;
    std::int64_t copied = 0;
    // Only what this rank receives into or owns is copied into its buffer;
    // what it only sends goes out straight from the partial (plan_fill).
    attempt(failure, rank(), "buffers", [&] {
      if constexpr (quantized)  // all of the partial into the buffer, quantized: what is sent comes from there
        copied = fill_working_buffer<Wire, P, zb>(buffer_, layout_, hull_, rank(), view);
      else
        copied = fill_working_buffer<P, P, zb>(buffer_, layout_, hull_, rank(), view, std::span<const rect>(fill_.regions));
    });
    const double a0 = MPI_Wtime();
    agree(comm_->get(), failure.own);
    waited += MPI_Wtime() - a0;
    const double t1 = MPI_Wtime();
    const exchange_options eo{options_.encoding, exchange_tag_base, options_.max_message_bytes};
    traffic t;
    if constexpr (quantized) {
      t = exchange<Wire, Wire, zb>(comm_->get(), layout_, schedule_, buffer_, eo, exchange_, nullptr, failure);
    } else {
      const partial_source<P> source{view.subview(intersect(layout_.rects[std::size_t(rank())], view.bounds())), &fill_};
      t = exchange<P, P, zb>(comm_->get(), layout_, schedule_, buffer_, eo, exchange_, &source, failure);
    }
    t.note_copied(copied);
    waited += exchange_.waited;
    const double t2 = MPI_Wtime();
    if (options_.result.gather) {
      gather_.waited = 0;
      t.note_copied(gather_result(f, failure, t));
      waited += gather_.waited;
    } else {
      attempt(failure, rank(), "result", [&] { t.note_copied(keep_result(f)); });
    }
    const double t3 = MPI_Wtime();
    f.stats = local_frame_stats(options_.method.name, depth_traits<Wire>::name, depth_traits<P>::name, size(), schedule_, t,
                                t1 - t0, t2 - t1, t3 - t2, t3 - t0);
    f.stats.compute_seconds = std::max(0.0, (t3 - t0) - waited);
    f.stats.root = options_.result.gather ? options_.result.root : -1;
    f.stats.metadata_seconds = metadata;
    f.stats.planning_seconds = planning;
    f.stats.local_metadata_bytes = std::int64_t(frame_record::ints * sizeof(int)) * size();
    f.stats.local_plan_reused = reused_;
    reduce_frame_stats(comm_->get(), f.stats, failure, stats_op_.get());
  }

  std::unique_ptr<detail::owned_comm> comm_;
  zbuffer_options options_;
  std::optional<error> options_error_;
  std::uint32_t fingerprint_ = 0;
  std::optional<error> local_error_;
  std::vector<int> record_ints_, seen_;
  std::vector<frame_record> records_;
  layout layout_, incoming_;
  schedule schedule_;
  bool plan_valid_ = false, reused_ = false;
  rect hull_{};
  fill_plan fill_;
  std::vector<rect> owned_, unowned_;
  unowned_workspace unowned_ws_;
  image<Wire> buffer_;
  image<P> merged_;  // several partials composited on the rank (merge_partials)
  std::optional<error> merge_error_;
  bool merged_checked_ = false;
  exchange_workspace exchange_;
  gather_workspace gather_;
  std::vector<Wire> scratch_;
  stats_reduction_op stats_op_;
};

}  // namespace dsh::mpi
