#pragma once
// Errors for bad user input (files, arguments, wire data). Always thrown, never asserted:
// a robot's node must survive anything a user or a network sends it.
#include <cstddef>
#include <stdexcept>
#include <string>

namespace stylecast {

/// Bad input from a named place. what() reads "source:line: message" (or "source: message"
/// when the line is unknown, 0), so a user can jump straight to the problem.
class InputError : public std::runtime_error {
 public:
  InputError(std::string source, std::size_t line, const std::string& message);
  InputError(std::string source, const std::string& message) : InputError(std::move(source), 0, message) {}

  const std::string& source() const noexcept { return source_; }
  std::size_t line() const noexcept { return line_; }
  /// The message without the "source:line: " prefix.
  const std::string& message() const noexcept { return message_; }

 private:
  std::string source_;
  std::size_t line_;
  std::string message_;
};

}  // namespace stylecast
