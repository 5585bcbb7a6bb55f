#include "stylecast/common/error.hpp"

namespace stylecast {
namespace {
std::string compose(const std::string& source, std::size_t line, const std::string& message) {
  std::string out = source;
  if (line > 0) out += ":" + std::to_string(line);
  if (!out.empty()) out += ": ";
  return out + message;
}
}  // namespace

InputError::InputError(std::string source, std::size_t line, const std::string& message)
    : std::runtime_error(compose(source, line, message)),
      source_(std::move(source)),
      line_(line),
      message_(message) {}

}  // namespace stylecast
