// InputError: file, line, column and what was expected, in one message.
#include "magcal/error.h"

#include <utility>

namespace magcal {
namespace {
std::string Format(const std::string& file, std::size_t line,
                   std::size_t column, const std::string& message) {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
  }
  return s + ": " + message;
}
}  // namespace

InputError::InputError(std::string file, std::size_t line, std::size_t column,
                       std::string message)
    : std::invalid_argument(Format(file, line, column, message)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      message_(std::move(message)) {}

}  // namespace magcal
