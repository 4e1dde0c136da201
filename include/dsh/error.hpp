// dsh/error.hpp — the exceptions dsh throws for bad input.
//
// Every error about input names what was wrong: which rank (when the input is
// per rank), which field, which value. Internal invariants use assert(); bad
// input always throws one of these, never asserts or crashes.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace dsh {

// Base of every exception dsh throws. rank() is -1 when the error is not about
// one rank; field() and value() are empty when not applicable.
class error : public std::runtime_error {
 public:
  explicit error(const std::string& message) : std::runtime_error(message), problem_(message) {}

  // "rank 3: ranks[3].rect = [9,0,4,8]: x1 < x0 (inverted rect)"
  error(int rank, std::string field, std::string value, const std::string& problem)
      : std::runtime_error(compose(rank, field, value, problem)),
        rank_(rank),
        field_(std::move(field)),
        value_(std::move(value)),
        problem_(problem) {}

  [[nodiscard]] int rank() const noexcept { return rank_; }
  [[nodiscard]] const std::string& field() const noexcept { return field_; }
  [[nodiscard]] const std::string& value() const noexcept { return value_; }
  // What is wrong with the value, without the rank/field prefix.
  [[nodiscard]] const std::string& problem() const noexcept { return problem_; }

 private:
  static std::string compose(int rank, const std::string& field, const std::string& value,
                             const std::string& problem) {
    std::string m;
    if (rank >= 0) m += "rank " + std::to_string(rank) + ": ";
    if (!field.empty()) {
      m += field;
      if (!value.empty()) m += " = " + value;
      m += ": ";
    }
    m += problem;
    return m;
  }

  int rank_ = -1;
  std::string field_;
  std::string value_;
  std::string problem_;
};

// A file or string that could not be parsed (malformed JSON, wrong types).
class parse_error : public error {
 public:
  using error::error;
};

// A schedule that fails validate(): the message names the task, pixel and ranks.
class schedule_error : public error {
 public:
  using error::error;
  // A broken rule at pixel (x, y): explain_pixel (dsh/explain.hpp) gives its account.
  schedule_error(int rank, std::string field, std::string value, const std::string& problem, int x, int y)
      : error(rank, std::move(field), std::move(value), problem), x_(x), y_(y) {}

  // Whether the error is about one pixel (a rule of validate()), not the schedule's form.
  [[nodiscard]] bool has_pixel() const noexcept { return x_ >= 0; }
  [[nodiscard]] int pixel_x() const noexcept { return x_; }
  [[nodiscard]] int pixel_y() const noexcept { return y_; }

 private:
  int x_ = -1, y_ = -1;
};

namespace detail {
// Formats any streamable value for an error message.
template <class T>
std::string to_text(const T& v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}
}  // namespace detail

}  // namespace dsh
