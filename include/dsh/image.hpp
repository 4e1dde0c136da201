// dsh/image.hpp — an owning image and a non-owning view, both placed on the screen.
//
// A view is (pointer, rect on the screen, row stride): a rank can hand over
// just its bounding rectangle of a larger frame buffer. Coordinates passed to
// at() and row() are SCREEN coordinates, not offsets into the buffer.
#pragma once

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cstdint>
#include <cstddef>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
#include <utility>

#include "dsh/error.hpp"
#include "dsh/convert.hpp"
#include "dsh/compositing_pixel.hpp"
#include "dsh/pixel.hpp"
#include "dsh/rect.hpp"

namespace dsh {

namespace detail {
// A new allocation's id (image::storage()).
inline std::uint64_t next_storage_id() noexcept {
  static std::atomic<std::uint64_t> last{0};
  return last.fetch_add(1, std::memory_order_relaxed) + 1;
}
}  // namespace detail

// P may be const-qualified (image_view<const rgba32f> is a read-only view).
template <class P>
  requires compositing_pixel<std::remove_const_t<P>>
class image_view {
 public:
  using pixel_type = std::remove_const_t<P>;

  image_view() = default;

  // data points at pixel (bounds.x0, bounds.y0); stride is the distance in
  // pixels from the start of screen row y to that of row y + 1, at least the
  // view width in magnitude. A negative stride reads a buffer stored bottom
  // row first (OpenGL's origin) without a copy: data then points into the
  // buffer's row for screen row bounds.y0 (see flipped_view).
  image_view(P* data, rect bounds, std::ptrdiff_t stride) : data_(data), bounds_(bounds), stride_(stride) {
    if (bounds.x1 < bounds.x0 || bounds.y1 < bounds.y0)
      throw error(-1, "view bounds", to_string(bounds), "inverted rect");
    bounds_ = bounds.empty() ? rect{} : bounds;
    if ((stride < 0 ? -stride : stride) < bounds_.width())
      throw error(-1, "view stride", std::to_string(stride),
                  "row stride is smaller in magnitude than the view width " + std::to_string(bounds_.width()));
    if (data == nullptr && !bounds_.empty()) throw error(-1, "view data", "null", "non-empty view without pixels");
  }
  image_view(P* data, rect bounds) : image_view(data, bounds, bounds.empty() ? 0 : bounds.x1 - bounds.x0) {}

  // A read-only view converts from a writable one.
  template <class Q>
    requires(std::is_const_v<P> && std::is_same_v<std::remove_const_t<P>, Q>)
  image_view(const image_view<Q>& other) noexcept  // NOLINT(google-explicit-constructor)
      : data_(other.data()), bounds_(other.bounds()), stride_(other.stride()) {}

  [[nodiscard]] P* data() const noexcept { return data_; }
  [[nodiscard]] const rect& bounds() const noexcept { return bounds_; }
  [[nodiscard]] std::ptrdiff_t stride() const noexcept { return stride_; }
  [[nodiscard]] bool empty() const noexcept { return bounds_.empty(); }

  // Pixel at screen position (x, y), which must be inside bounds().
  [[nodiscard]] P& at(int x, int y) const noexcept {
    assert(bounds_.contains(x, y));
    return data_[std::ptrdiff_t(y - bounds_.y0) * stride_ + (x - bounds_.x0)];
  }

  // Screen row y (bounds().y0 <= y < bounds().y1), all bounds().width() pixels.
  [[nodiscard]] std::span<P> row(int y) const noexcept {
    assert(y >= bounds_.y0 && y < bounds_.y1);
    return {data_ + std::ptrdiff_t(y - bounds_.y0) * stride_, std::size_t(bounds_.width())};
  }

  // Pixels [x0, x1) of screen row y.
  [[nodiscard]] std::span<P> row(int y, int x0, int x1) const noexcept {
    assert(y >= bounds_.y0 && y < bounds_.y1 && x0 >= bounds_.x0 && x1 <= bounds_.x1 && x0 <= x1);
    return {data_ + std::ptrdiff_t(y - bounds_.y0) * stride_ + (x0 - bounds_.x0), std::size_t(x1 - x0)};
  }

  // The part of this view inside r; r must lie within bounds().
  [[nodiscard]] image_view subview(const rect& r) const {
    if (!bounds_.contains(r))
      throw error(-1, "subview", to_string(r), "outside the view bounds " + to_string(bounds_));
    if (r.empty()) return {};
    return image_view(&at(r.x0, r.y0), r, stride_);
  }

 private:
  P* data_ = nullptr;
  rect bounds_{};
  std::ptrdiff_t stride_ = 0;
};

template <class P>
using const_image_view = image_view<const P>;

// An image that owns its pixels, placed at bounds() on the screen; new pixels
// are transparent.
template <compositing_pixel P>
class image {
  static_assert(std::is_trivially_copyable_v<P> && std::is_trivially_destructible_v<P>,
                "pixels are plain values (reshape leaves them unwritten)");

 public:
  image() = default;
  explicit image(rect bounds) {
    if (bounds.x1 < bounds.x0 || bounds.y1 < bounds.y0)
      throw error(-1, "image bounds", to_string(bounds), "inverted rect");
    reshape(bounds);
    std::fill_n(data_.get(), size_, P{});
  }
  image(int width, int height) : image(rect{0, 0, width, height}) {}
  image(const image& o) : image() {
    reshape(o.bounds_);
    std::copy_n(o.data_.get(), size_, data_.get());
  }
  image& operator=(const image& o) {
    if (this != &o) {
      reshape(o.bounds_);
      std::copy_n(o.data_.get(), size_, data_.get());
    }
    return *this;
  }
  image(image&& o) noexcept { swap(o); }
  image& operator=(image&& o) noexcept {
    image(std::move(o)).swap(*this);
    return *this;
  }
  ~image() = default;

  // Moves the image to new bounds, keeping the allocation when it is large
  // enough: no new pages, no zeroing, no copy of the old pixels (a larger one
  // is allocated afresh). The pixel values are unspecified afterwards and the
  // caller must write every one of them before reading it. Working buffers
  // change shape every frame; zeroing the growth cost a simulated rank more
  // than planning did (docs/design.md, step 4).
  void reshape(rect bounds) {
    if (bounds.x1 < bounds.x0 || bounds.y1 < bounds.y0)
      throw error(-1, "image bounds", to_string(bounds), "inverted rect");
    const rect b = bounds.empty() ? rect{} : bounds;
    const std::size_t area = std::size_t(b.area());
    if (area > capacity_) {
      // Half as much again as before (at least what is needed), so that a
      // buffer whose shape drifts from frame to frame is allocated a few
      // times, not every frame: fresh pages cost a fault each on first touch.
      // Raw storage: P is an implicit-lifetime type, so allocating creates
      // its objects (C++20), without running its initializers.
      constexpr std::size_t most = std::size_t(PTRDIFF_MAX) / sizeof(P);
      if (area > most) throw std::bad_array_new_length();
      const std::size_t grown = std::min(most, std::max(area, capacity_ + capacity_ / 2));
      data_.reset();  // the old pixels are not kept: an empty image if allocating fails
      bounds_ = rect{};
      size_ = capacity_ = 0;
      data_.reset(static_cast<P*>(::operator new(grown * sizeof(P), std::align_val_t(alignof(P)))));
      capacity_ = grown;
      storage_ = detail::next_storage_id();
    }
    bounds_ = b;
    size_ = area;
  }

  [[nodiscard]] const rect& bounds() const noexcept { return bounds_; }
  [[nodiscard]] int width() const noexcept { return bounds_.width(); }
  [[nodiscard]] int height() const noexcept { return bounds_.height(); }
  [[nodiscard]] bool empty() const noexcept { return bounds_.empty(); }

  [[nodiscard]] image_view<P> view() noexcept { return {data_.get(), bounds_, bounds_.width()}; }
  [[nodiscard]] image_view<const P> view() const noexcept { return {data_.get(), bounds_, bounds_.width()}; }
  [[nodiscard]] image_view<const P> const_view() const noexcept { return view(); }

  [[nodiscard]] P& at(int x, int y) noexcept { return view().at(x, y); }
  [[nodiscard]] const P& at(int x, int y) const noexcept { return view().at(x, y); }

  // Which allocation holds the pixels: unique in the process, new whenever
  // reshape allocates (0: none), carried by moves and swaps. The MPI
  // compositor's root recognises last frame's final image by it.
  [[nodiscard]] std::uint64_t storage() const noexcept { return storage_; }

  [[nodiscard]] std::span<P> pixels() noexcept { return {data_.get(), size_}; }
  [[nodiscard]] std::span<const P> pixels() const noexcept { return {data_.get(), size_}; }

  friend bool operator==(const image& a, const image& b) {
    return a.bounds_ == b.bounds_ && std::equal(a.data_.get(), a.data_.get() + a.size_, b.data_.get());
  }

  void swap(image& o) noexcept {
    std::swap(bounds_, o.bounds_);
    std::swap(data_, o.data_);
    std::swap(size_, o.size_);
    std::swap(capacity_, o.capacity_);
    std::swap(storage_, o.storage_);
  }
  friend void swap(image& a, image& b) noexcept { a.swap(b); }

 private:
  struct release {
    void operator()(P* p) const noexcept { ::operator delete(p, std::align_val_t(alignof(P))); }
  };
  rect bounds_{};
  std::unique_ptr<P, release> data_;
  std::size_t size_ = 0;      // bounds_.area()
  std::size_t capacity_ = 0;  // pixels allocated
  std::uint64_t storage_ = 0;  // storage()
};

// The screen rect r of a width x height buffer stored bottom row first
// (OpenGL's glReadPixels: buffer row 0 is screen row height - 1), whose rows
// are `pitch` pixels apart (>= width), as a view on the screen (y pointing
// down) without a copy. r must lie inside the buffer.
template <class P>
[[nodiscard]] image_view<P> flipped_view(P* buffer, int width, int height, std::ptrdiff_t pitch, const rect& r) {
  if (pitch < width)
    throw error(-1, "view stride", std::to_string(pitch), "row pitch is smaller than the width " + std::to_string(width));
  if (r.empty()) return image_view<P>(buffer, rect{}, 0);
  if (!rect{0, 0, width, height}.contains(r))
    throw error(-1, "view bounds", to_string(r),
                "outside the " + std::to_string(width) + "x" + std::to_string(height) + " buffer");
  return image_view<P>(buffer + std::ptrdiff_t(height - 1 - r.y0) * pitch + r.x0, r, -pitch);
}

// Writes `area` of dst once per pixel: inner(y, x0, x1) writes the part of
// row y inside `inside` (row span [x0, x1)), `value` fills the rest. Returns
// the rect inside (clipped to area).
template <class P, class Inner>
rect write_area(image_view<P> dst, const rect& area, const rect& inside, const P& value, Inner&& inner) {
  const rect in = intersect(area, inside);
  for (int y = area.y0; y < area.y1; ++y) {
    const std::span<P> row = dst.row(y, area.x0, area.x1);
    if (in.empty() || y < in.y0 || y >= in.y1) {
      std::fill(row.begin(), row.end(), value);
      continue;
    }
    std::fill(row.begin(), row.begin() + (in.x0 - area.x0), value);
    inner(y, in.x0, in.x1);
    std::fill(row.begin() + (in.x1 - area.x0), row.end(), value);
  }
  return in;
}

// Copies src into dst where they overlap (converting the format); returns the
// rect copied.
template <class PD, class PS>
rect copy_pixels(image_view<PS> src, image_view<PD> dst) {
  static_assert(!std::is_const_v<PD>, "destination view must be writable");
  const rect r = intersect(src.bounds(), dst.bounds());
  for (int y = r.y0; y < r.y1; ++y) {
    convert<PD, std::remove_const_t<PS>>(std::span<const std::remove_const_t<PS>>(src.row(y, r.x0, r.x1)),
                                          dst.row(y, r.x0, r.x1));
  }
  return r;
}

}  // namespace dsh
