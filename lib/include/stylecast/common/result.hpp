#pragma once
// Result<T, E>: a value or a typed error, for operations whose failure is an expected outcome
// the caller must handle (a malformed network message), as opposed to a bug or a broken
// resource (exceptions). C++17 has no std::expected; this is the small part of it we use.
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <variant>

namespace stylecast {

/// The error half of a Result: `return Failure{error};` converts to any Result<T, E>
/// whose E can be built from it.
template <typename E>
struct Failure {
  E error;
};
template <typename E>
Failure(E) -> Failure<E>;

/// Holds either a T (success) or an E (the reason it failed). Accessing the wrong half is a
/// bug in the caller and throws std::logic_error.
template <typename T, typename E>
class [[nodiscard]] Result {
 public:
  Result(const T& value) : storage_(std::in_place_index<0>, value) {}  // NOLINT: implicit on purpose
  Result(T&& value) : storage_(std::in_place_index<0>, std::move(value)) {}  // NOLINT
  template <typename G, typename = std::enable_if_t<std::is_constructible_v<E, G&&>>>
  Result(Failure<G> failure) : storage_(std::in_place_index<1>, std::move(failure.error)) {}  // NOLINT

  bool has_value() const noexcept { return storage_.index() == 0; }
  explicit operator bool() const noexcept { return has_value(); }

  /// @pre has_value()
  T& value() & { return *checked_value(); }
  const T& value() const& { return *checked_value(); }
  T&& value() && { return std::move(*checked_value()); }

  T& operator*() & { return *checked_value(); }
  const T& operator*() const& { return *checked_value(); }
  T* operator->() { return checked_value(); }
  const T* operator->() const { return checked_value(); }

  /// @pre !has_value()
  const E& error() const& {
    if (has_value()) throw std::logic_error("Result::error() called on a value");
    return *std::get_if<1>(&storage_);
  }

  template <typename U>
  T value_or(U&& fallback) const& {
    return has_value() ? *std::get_if<0>(&storage_) : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  T* checked_value() {
    if (!has_value()) throw std::logic_error("Result::value() called on an error");
    return std::get_if<0>(&storage_);
  }
  const T* checked_value() const {
    if (!has_value()) throw std::logic_error("Result::value() called on an error");
    return std::get_if<0>(&storage_);
  }

  std::variant<T, E> storage_;
};

}  // namespace stylecast
