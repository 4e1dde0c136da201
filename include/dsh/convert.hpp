// dsh/convert.hpp — converting spans of pixels between formats (round to
// nearest, through float), block by block so the loops vectorize, and the
// pixels after the last block one at a time with the same bits.
#pragma once

#include <cassert>
#include <cstring>
#include <span>
#include <type_traits>

#include "dsh/detail/blocks.hpp"
#include "dsh/compositing_pixel.hpp"
#include "dsh/pixel.hpp"

namespace dsh {

// dst[i] = convert<To>(src[i]) (round to nearest); spans must not overlap.
// A colour + depth format converts to itself (a copy) and to its
// 24-bit-depth twin (dsh::depth_cast, a pixel at a time).
template <compositing_pixel To, compositing_pixel From>
  requires convertible_pixels_v<To, From>
void convert(std::span<const From> src, std::span<To> dst) noexcept {
  assert(src.size() == dst.size());
  if constexpr (std::is_same_v<To, From>) {
    if (!src.empty()) std::memcpy(dst.data(), src.data(), src.size_bytes());  // an empty span's data() may be null
  } else if constexpr (std::is_same_v<To, rgb8z24> && std::is_same_v<From, rgb8z32f>) {
    quantize_depths(src.data(), dst.data(), src.size());
  } else if constexpr (std::is_same_v<To, rgb8z32f> && std::is_same_v<From, rgb8z24>) {
    read_back_depths(src.data(), dst.data(), src.size());
  } else if constexpr (depth_convertible_v<To, From>) {
    for (std::size_t i = 0; i < src.size(); ++i) dst[i] = depth_cast<To>(src[i]);
  } else {
    detail::for_each_block(src.data(), dst.data(), src.size(), [](const From* s, To* d) {
      alignas(64) rgba32f tmp[detail::block_pixels];
      if constexpr (std::is_same_v<From, rgba32f>) {
        detail::encode_block(s, d);
      } else if constexpr (std::is_same_v<To, rgba32f>) {
        detail::decode_block(s, d);
      } else {
        detail::decode_block(s, tmp);
        detail::encode_block(tmp, d);
      }
    }, [](const From& s, To& d) { d = detail::encode_pixel<To>(detail::decode_pixel(s)); });
  }
}

}  // namespace dsh
