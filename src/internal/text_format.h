// printf-style formatting into a std::string, for the estimators' messages.
#ifndef MAGCAL_INTERNAL_TEXT_FORMAT_H_
#define MAGCAL_INTERNAL_TEXT_FORMAT_H_

#include <cstddef>
#include <cstdio>
#include <string>

namespace magcal::internal {

// The text of snprintf(format, args...), whatever its length.
template <typename... Args>
std::string Format(const char* format, Args... args) {
  const int n = std::snprintf(nullptr, 0, format, args...);
  if (n <= 0) return std::string();
  std::string text(static_cast<std::size_t>(n) + 1, '\0');
  std::snprintf(text.data(), text.size(), format, args...);
  text.resize(static_cast<std::size_t>(n));
  return text;
}

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_TEXT_FORMAT_H_
