// Exceptions for bad input (the second of the three error tiers: programming
// errors throw std::logic_error; numerical outcomes are statuses, never
// exceptions).
#ifndef MAGCAL_ERROR_H_
#define MAGCAL_ERROR_H_

#include <cstddef>
#include <stdexcept>
#include <string>

namespace magcal {

// Input that cannot be used: names the file, the 1-based line and column
// (0 when not applicable) and what was expected. what() is the full message,
// "FILE:LINE:COLUMN: MESSAGE".
class InputError : public std::invalid_argument {
 public:
  InputError(std::string file, std::size_t line, std::size_t column,
             std::string message);

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  std::size_t column() const { return column_; }
  // The message without the location.
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  std::size_t line_;
  std::size_t column_;
  std::string message_;
};

}  // namespace magcal

#endif  // MAGCAL_ERROR_H_
