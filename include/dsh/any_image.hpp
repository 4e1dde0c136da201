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

  // The image as format P; throws dsh::error if it holds another format.
  template <pixel_format P>
  [[nodiscard]] const image<P>& as() const {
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
};

}  // namespace dsh
