// The ULog reader's formats: the 'F' messages parsed into fields, and
// their sizes and field offsets resolved through the formats they nest.
#include <algorithm>
#include <string>

#include "io/ulog/reader.h"

namespace magcal::internal::ulog {

std::size_t BaseTypeSize(const std::string& t) {
  if (t == "int8_t" || t == "uint8_t" || t == "bool" || t == "char") return 1;
  if (t == "int16_t" || t == "uint16_t") return 2;
  if (t == "int32_t" || t == "uint32_t" || t == "float") return 4;
  if (t == "int64_t" || t == "uint64_t" || t == "double") return 8;
  return 0;
}

void ULogReader::Definition(std::size_t at, std::size_t body,
                            std::size_t size) {
  const std::string text(bytes_, body, size);
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos || colon == 0) {
    Fail(at, "expected a format \"name:type field;...\" in message 'F'");
  }
  Format f;
  f.defined_at = at;
  std::size_t start = colon + 1;
  while (start < text.size()) {
    std::size_t stop = text.find(';', start);
    if (stop == std::string::npos) stop = text.size();
    const std::string item = text.substr(start, stop - start);
    start = stop + 1;
    if (item.empty()) continue;
    const std::size_t space = item.find(' ');
    if (space == std::string::npos || space == 0 || space + 1 == item.size()) {
      Fail(at, "expected \"type name\" in format field \"" + item + "\"");
    }
    Field field;
    field.type = item.substr(0, space);
    field.name = item.substr(space + 1);
    const std::size_t bracket = field.type.find('[');
    if (bracket != std::string::npos) {
      // type[n], n a positive count that fits in a message.
      const std::string digits =
          field.type.substr(bracket + 1, field.type.size() - bracket - 2);
      if (field.type.back() != ']' || digits.empty() || digits.size() > 5 ||
          !std::all_of(digits.begin(), digits.end(),
                       [](char c) { return c >= '0' && c <= '9'; })) {
        Fail(at,
             "expected an array \"type[n]\" in format field \"" + item + "\"");
      }
      field.count = std::stoul(digits);
      if (field.count == 0 || field.count > 0xFFFF) {
        Fail(at, "array length out of range in format field \"" + item + "\"");
      }
      field.type.resize(bracket);
    }
    if (field.type.empty())
      Fail(at, "empty type in format field \"" + item + "\"");
    f.fields.push_back(std::move(field));
  }
  formats_[text.substr(0, colon)] = std::move(f);
}

void ULogReader::Resolve(Format* f, const std::string& name, std::size_t at,
                         int depth) {
  if (f->resolved) return;
  if (f->resolving || depth > kMaxNesting) {
    Fail(at, "format \"" + name + "\" nests itself or nests deeper than " +
                 std::to_string(kMaxNesting) + " levels");
  }
  f->resolving = true;
  std::size_t offset = 0;
  std::size_t min_size = 0;
  for (Field& field : f->fields) {
    std::size_t element = BaseTypeSize(field.type);
    if (element == 0) {
      auto it = formats_.find(field.type);
      if (it == formats_.end()) {
        Fail(at, "format \"" + name + "\" names the type \"" + field.type +
                     "\", which no format message defines");
      }
      Resolve(&it->second, field.type, at, depth + 1);
      element = it->second.size;
    }
    field.offset = offset;
    // A message holds at most 65535 bytes: a larger format is corrupt.
    if (element > 0xFFFF / field.count ||
        offset + element * field.count > 0xFFFF) {
      Fail(at, "format \"" + name + "\" is larger than a message can be");
    }
    offset += element * field.count;
    if (field.name.rfind("_padding", 0) != 0) min_size = offset;
  }
  f->size = offset;
  f->min_size = min_size;
  f->resolving = false;
  f->resolved = true;
}

}  // namespace magcal::internal::ulog
