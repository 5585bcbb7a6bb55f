#pragma once
// Errors for bad user input (files, arguments, wire data). Always thrown, never asserted:
// a robot's node must survive anything a user or a network sends it.
//
// The error vocabulary of stylecast, one rule everywhere:
//  - InputError: bad input from a named place (a file and line, an option, a model directory,
//    a message's type). What a user can fix; tools map it to exit code 1.
//  - transport::TransportError (transport/socket.hpp): ZeroMQ could not do what was asked (an
//    endpoint that does not bind, a context that ended).
//  - std::system_error: the operating system refused (pipes, sockets, poll, temporary dirs).
//  - Result<T, E> (common/result.hpp): failures that are expected on the hot path and cost no
//    exception, such as a message the codec rejects (DecodeFailure).
//  - std::invalid_argument / std::logic_error: a bug of the caller (a precondition broken).
// No plain std::runtime_error is thrown. Enumerators are kCamelCase, also where they name a
// format's tokens (bvh::Channel::kXrotation, EulerOrder::kZXY).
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
