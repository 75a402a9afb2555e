// The ULog reader's message loop: the file header, each message's header
// checked against the file's end and the appended data, the message types
// dispatched, the flag bits and the parameters; and ReadULog.
#include <cstdint>
#include <string>
#include <string_view>

#include "io/ulog/reader.h"

namespace magcal {
namespace internal::ulog {

void ULogReader::CountData() {
  // Message headers only; a count that a damaged file makes wrong costs
  // memory or a reallocation, never a sample (the parse checks each one).
  const std::size_t n = bytes_.size();
  std::size_t pos = kHeaderBytes;
  while (n - pos >= kMessageHeaderBytes + 2) {
    const std::size_t size = LoadUnsigned(data_ + pos, 2);
    if (data_[pos + 2] == 'D' && size >= 2) {
      ++data_counts_[static_cast<std::uint16_t>(
          LoadUnsigned(data_ + pos + kMessageHeaderBytes, 2))];
    }
    pos += kMessageHeaderBytes + size;
    if (pos > n) break;
  }
}

void ULogReader::CheckHeader() const {
  const std::size_t n = bytes_.size();
  if (n < kHeaderBytes ||
      DetectLogFormat(std::string_view(bytes_.data(), n)) != LogFormat::kULog) {
    Fail(0, n < kHeaderBytes
                ? "expected the 16-byte ULog header, the file has " +
                      std::to_string(n) + " bytes"
                : "expected the ULog magic \"ULog\" 0x01 0x12 0x35");
  }
}

FlightLog ULogReader::Read() {
  CheckHeader();
  CountData();
  const std::size_t n = bytes_.size();
  std::size_t pos = kHeaderBytes;
  std::size_t next_appended = 0;  // index into appended_
  bool first = true;
  while (pos < n) {
    // Data appended at a recorded offset: a message of the main part that
    // would run into it was cut short there (the writer stopped mid-message).
    if (next_appended < appended_.size() && pos >= appended_[next_appended]) {
      ++next_appended;
    }
    if (n - pos < kMessageHeaderBytes) {
      CutShort(pos,
               "expected a 3-byte message header, " + std::to_string(n - pos) +
                   " bytes left",
               "the last " + std::to_string(n - pos) + " bytes (from byte " +
                   std::to_string(pos) + ") are a cut message header; ignored");
      break;
    }
    const std::size_t size = LoadUnsigned(data_ + pos, 2);
    const char type = static_cast<char>(data_[pos + 2]);
    const std::size_t body = pos + kMessageHeaderBytes;
    const std::size_t end = body + size;
    if (next_appended < appended_.size() && end > appended_[next_appended]) {
      log_.warnings.push_back("message at byte " + std::to_string(pos) +
                              " runs into the appended data at byte " +
                              std::to_string(appended_[next_appended]) +
                              "; skipped");
      pos = appended_[next_appended];
      continue;
    }
    if (end > n) {
      CutShort(pos,
               std::string("message '") + type + "' of " + std::to_string(size) +
                   " bytes runs past the end of the file (" +
                   std::to_string(n - body) + " bytes left)",
               std::string("the last message ('") + type + "' at byte " +
                   std::to_string(pos) + ", " + std::to_string(size) +
                   " bytes) is cut short at the end of the file; ignored");
      break;
    }
    Dispatch(type, pos, body, size, first);
    first = false;
    pos = end;
  }
  if (unknown_messages_ > 0) {
    log_.warnings.push_back(std::to_string(unknown_messages_) +
                            " messages of unknown type skipped");
  }
  return Finish(counts_);
}

void ULogReader::Dispatch(char type, std::size_t at, std::size_t body,
                          std::size_t size, bool first) {
  switch (type) {
    case 'B':
      if (!first) Fail(at, "flag bits message 'B' after the first message");
      Flags(at, body, size);
      break;
    case 'F':
      Definition(at, body, size);
      break;
    case 'P':
      Parameter(at, body, size);
      break;
    case 'A':
      Subscribe(at, body, size);
      break;
    case 'R':
      if (size < 2) Fail(at, "expected a msg_id in message 'R'");
      subscriptions_.erase(
          static_cast<std::uint16_t>(LoadUnsigned(data_ + body, 2)));
      break;
    case 'D':
      Data(at, body, size);
      break;
    case 'I':
    case 'M':
    case 'Q': {
      // Checked for a key that fits; the values are not needed.
      const std::size_t lead = type == 'I' ? 0 : 1;
      if (size < lead + 1 || data_[body + lead] > size - lead - 1) {
        Fail(at, std::string("expected a key length within message '") +
                     type + "' of " + std::to_string(size) + " bytes");
      }
      break;
    }
    case 'L':
    case 'C':
    case 'S':
    case 'O':
      break;
    default:
      ++unknown_messages_;  // skipped, as the specification allows
      break;
  }
}

void ULogReader::Flags(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 40) {
    Fail(at, "expected 40 bytes in the flag bits message 'B', found " +
                 std::to_string(size));
  }
  const unsigned char* incompat = data_ + body + 8;
  for (int i = 0; i < 8; ++i) {
    const unsigned known = i == 0 ? 1u : 0u;  // DATA_APPENDED
    if ((incompat[i] & ~known) != 0) {
      Fail(at,
           "incompatible flag bits set that this reader does not know "
           "(incompat_flags[" +
               std::to_string(i) + "] = " + std::to_string(incompat[i]) + ")");
    }
  }
  if ((incompat[0] & 1u) == 0) return;
  std::size_t last = at + kMessageHeaderBytes + size;
  for (int i = 0; i < 3; ++i) {
    const std::uint64_t o = LoadUnsigned(data_ + body + 16 + 8 * i, 8);
    if (o == 0) continue;
    if (o < last || o > bytes_.size()) {
      Fail(at, "appended data offset " + std::to_string(o) +
                   " is not after byte " + std::to_string(last) +
                   " and within the file (" + std::to_string(bytes_.size()) +
                   " bytes)");
    }
    appended_.push_back(static_cast<std::size_t>(o));
    last = static_cast<std::size_t>(o);
  }
}

void ULogReader::Parameter(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 1 || data_[body] > size - 1) {
    Fail(at, "expected a key length within parameter message 'P'");
  }
  const std::size_t key_len = data_[body];
  const std::string key(bytes_, body + 1, key_len);
  const std::size_t space = key.find(' ');
  const std::size_t value_at = body + 1 + key_len;
  const std::size_t value_size = size - 1 - key_len;
  if (space == std::string::npos) {
    Fail(at, "expected a key \"type name\" in parameter message 'P'");
  }
  const std::string type = key.substr(0, space);
  if ((type != "int32_t" && type != "float") || value_size != 4) {
    Fail(at, "expected an int32_t or float parameter of 4 bytes, found \"" +
                 type + "\" with " + std::to_string(value_size) + " bytes");
  }
  const double value =
      type == "float" ? LoadFloat(data_ + value_at)
                      : static_cast<double>(LoadSigned(data_ + value_at, 4));
  log_.parameters.push_back({key.substr(space + 1), value});
}

}  // namespace internal::ulog

FlightLog ReadULog(std::istream& in, const std::string& name) {
  return internal::ulog::ULogReader(internal::ReadAllBytes(in, name), name).Read();
}

}  // namespace magcal
