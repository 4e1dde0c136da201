// dsh/any_image.hpp — an image in one of the built-in formats, chosen at run
// time (the MPI compositor's final image: rgba32f, rgba16f or rgba8).
#pragma once

#include <string>
#include <utility>
#include <variant>

#include "dsh/error.hpp"
#include "dsh/image.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

class any_image {
 public:
  any_image() = default;
  template <pixel_format P>
    requires is_builtin_format_v<P>
  any_image(image<P> img) : image_(std::move(img)) {}  // NOLINT(google-explicit-constructor)

  [[nodiscard]] dsh::format format() const noexcept { return dsh::format(image_.index()); }
  [[nodiscard]] rect bounds() const noexcept {
    return std::visit([](const auto& i) { return i.bounds(); }, image_);
  }
  [[nodiscard]] bool empty() const noexcept { return bounds().empty(); }

  // An empty image standing for pixels another rank holds: the MPI
  // compositor's final_image on a rank that is not the gathering root
  // (held_by(root)), or on every rank of a distributed result
  // (held_in_pieces()). as<P>() on it says where the pixels are.
  static constexpr int held_in_pieces_rank = -2;
  [[nodiscard]] static any_image held_by(int rank) noexcept {
    any_image a;
    a.held_by_ = rank;
    return a;
  }
  [[nodiscard]] static any_image held_in_pieces() noexcept { return held_by(held_in_pieces_rank); }
  // The rank holding the pixels instead (held_by), held_in_pieces_rank, or
  // -1: this image holds its own pixels (possibly none).
  [[nodiscard]] int held_by() const noexcept { return held_by_; }
  // Whether it stands for pixels held elsewhere (held_by or held_in_pieces).
  [[nodiscard]] bool elsewhere() const noexcept { return held_by_ != -1; }

  // The image as format P; throws dsh::error if it holds another format, or
  // stands for pixels held elsewhere (held_by).
  template <pixel_format P>
  [[nodiscard]] const image<P>& as() const {
    if (held_by_ == held_in_pieces_rank)
      throw error(-1, "image", "none",
                  "this rank holds no whole image: the result is distributed (options.result), each rank's "
                  "pixels are in its frame's owned pieces");
    if (held_by_ >= 0)
      throw error(-1, "image", "none",
                  "this rank holds no image: the result is gathered on rank " + std::to_string(held_by_) +
                      " (options.result)");
    if (const image<P>* i = std::get_if<image<P>>(&image_)) return *i;
    throw error(-1, "image format", std::string(to_string(format())),
                "the image is not " + std::string(pixel_traits<P>::name));
  }
  template <pixel_format P>
  [[nodiscard]] image<P>& as() {
    return const_cast<image<P>&>(std::as_const(*this).as<P>());
  }

  // The image as format P, made (or reused) if it holds another format; the
  // pixels are then unspecified.
  template <pixel_format P>
  image<P>& emplace() {
    held_by_ = -1;
    if (!std::holds_alternative<image<P>>(image_)) image_.template emplace<image<P>>();
    return std::get<image<P>>(image_);
  }

  // Calls fn(image<P>&) with the image held.
  template <class Fn>
  decltype(auto) visit(Fn&& fn) const {
    return std::visit(std::forward<Fn>(fn), image_);
  }

  friend bool operator==(const any_image&, const any_image&) = default;

 private:
  // Index order = dsh::format's (rgba32f, rgba16f, rgba8).
  std::variant<image<rgba32f>, image<rgba16f>, image<rgba8>> image_;
  int held_by_ = -1;
};

}  // namespace dsh
