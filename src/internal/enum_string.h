// XFromString for the library's enums, from their ToString spellings.
#ifndef MAGCAL_INTERNAL_ENUM_STRING_H_
#define MAGCAL_INTERNAL_ENUM_STRING_H_

#include <initializer_list>
#include <string>

namespace magcal::internal {

// Sets *out to the value among `values` whose ToString is `text`.
template <typename E>
bool EnumFromString(const std::string& text, std::initializer_list<E> values,
                    E* out) {
  for (E v : values) {
    if (text == ToString(v)) {
      *out = v;
      return true;
    }
  }
  return false;
}

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_ENUM_STRING_H_
