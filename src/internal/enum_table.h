// ToString and XFromString of an enum from one table of (value, name) pairs,
// so that the two directions cannot disagree.
#ifndef MAGCAL_INTERNAL_ENUM_TABLE_H_
#define MAGCAL_INTERNAL_ENUM_TABLE_H_

#include <cstddef>
#include <string>

namespace magcal::internal {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

// The name of `value` in `table`; `fallback` for a value it does not list.
template <typename E, std::size_t N>
const char* NameOf(E value, const EnumName<E> (&table)[N],
                   const char* fallback) {
  for (const EnumName<E>& e : table) {
    if (e.value == value) return e.name;
  }
  return fallback;
}

// The name of `value` in `table`; "unknown" for a value it does not list.
template <typename E, std::size_t N>
const char* NameOf(E value, const EnumName<E> (&table)[N]) {
  return NameOf(value, table, "unknown");
}

// Sets *out to the value named `text` in `table`; false if none is.
template <typename E, std::size_t N>
bool ValueOf(const std::string& text, const EnumName<E> (&table)[N], E* out) {
  for (const EnumName<E>& e : table) {
    if (text == e.name) {
      *out = e.value;
      return true;
    }
  }
  return false;
}

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_ENUM_TABLE_H_
