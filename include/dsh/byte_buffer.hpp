// dsh/byte_buffer.hpp — a growable byte buffer that does not zero
// what it is about to overwrite (std::vector<std::byte>::resize would), and
// keeps its allocation when cleared, so message buffers cost nothing per frame.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <memory>
#include <span>

namespace dsh {

class byte_buffer {
 public:
  byte_buffer() = default;
  byte_buffer(const byte_buffer& o) { append(o.data(), o.size()); }
  byte_buffer& operator=(const byte_buffer& o) {
    if (this != &o) {
      clear();
      append(o.data(), o.size());
    }
    return *this;
  }
  byte_buffer(byte_buffer&&) noexcept = default;
  byte_buffer& operator=(byte_buffer&&) noexcept = default;

  [[nodiscard]] std::byte* data() noexcept { return data_.get(); }
  [[nodiscard]] const std::byte* data() const noexcept { return data_.get(); }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  void clear() noexcept { size_ = 0; }
  void reserve(std::size_t n) {
    if (n <= capacity_) return;
    const std::size_t cap = std::max(n, capacity_ * 2);
    std::unique_ptr<std::byte[]> fresh(new std::byte[cap]);  // deliberately not value-initialized
    if (size_) std::memcpy(fresh.get(), data_.get(), size_);
    data_ = std::move(fresh);
    capacity_ = cap;
  }
  // New bytes are unspecified until written.
  void resize(std::size_t n) {
    reserve(n);
    size_ = n;
  }
  // Room for n more bytes; returns where they go.
  std::byte* grow(std::size_t n) {
    resize(size_ + n);
    return data_.get() + size_ - n;
  }
  void append(const void* p, std::size_t n) {
    if (n) std::memcpy(grow(n), p, n);
  }
  operator std::span<const std::byte>() const noexcept { return {data_.get(), size_}; }  // NOLINT

 private:
  std::unique_ptr<std::byte[]> data_;
  std::size_t size_ = 0, capacity_ = 0;
};

}  // namespace dsh
