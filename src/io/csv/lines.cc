// The CSV reader's line reader: blocks of the stream's buffer, lines cut
// at their line ends (bounded in length), UTF-16 refused, and the content
// lines past blank ones, comments and a UTF-8 byte-order mark.
#include <cstring>
#include <exception>
#include <string>

#include "io/csv/reader.h"

namespace magcal::internal::csv {

bool Reader::FillBlock() {
  pos_ = 0;
  end_ = 0;
  if (input_ended_) return false;
  std::streamsize got = 0;
  try {
    got = in_.rdbuf() == nullptr
              ? 0
              : in_.rdbuf()->sgetn(block_.data(),
                                   static_cast<std::streamsize>(block_.size()));
  } catch (const std::exception& e) {
    throw InputError(name_, line_number_, 0,
                     std::string("read error: ") + e.what());
  }
  if (got <= 0) {
    input_ended_ = true;
    return false;
  }
  end_ = static_cast<std::size_t>(got);
  return true;
}

bool Reader::ReadLine() {
  // Blocks of the stream's buffer, searched for the line end: memory stays
  // bounded on a file without line ends (binary data), and no per-line
  // stream machinery runs (istream::getline's sentry and state). A line
  // inside the block is not copied.
  line_buf_.clear();
  bool any = false;      // a byte of this line was read
  bool crossed = false;  // the line began in an earlier block (line_buf_)
  while (true) {
    if (pos_ == end_ && !FillBlock()) {
      if (!any) return false;  // the end of the input
      ended_with_newline_ = false;
      line_ = line_buf_;
      break;
    }
    any = true;
    const char* begin = block_.data() + pos_;
    const std::size_t available = end_ - pos_;
    const void* newline = std::memchr(begin, '\n', available);
    if (newline != nullptr) {
      const auto length =
          static_cast<std::size_t>(static_cast<const char*>(newline) - begin);
      if (crossed) {
        line_buf_.append(begin, length);
        line_ = line_buf_;
      } else {
        line_ = std::string_view(begin, length);
      }
      pos_ += length + 1;
      ended_with_newline_ = true;
      break;
    }
    // The block ends before the line: the same line goes on.
    line_buf_.append(begin, available);
    crossed = true;
    pos_ = end_;
    if (line_buf_.size() > kMaxLineBytes) {
      line_ = line_buf_;
      break;
    }
  }
  if (line_.size() > kMaxLineBytes) {
    throw InputError(name_, line_number_ + 1, 0,
                     "line longer than " + std::to_string(kMaxLineBytes) +
                         " bytes: expected CSV text");
  }
  ++line_number_;
  saw_any_byte_ = true;
  if (line_number_ == 1 && line_.size() >= 2) {
    const auto b0 = static_cast<unsigned char>(line_[0]);
    const auto b1 = static_cast<unsigned char>(line_[1]);
    if ((b0 == 0xFF && b1 == 0xFE) || (b0 == 0xFE && b1 == 0xFF)) {
      throw InputError(name_, 1, 0,
                       "UTF-16 text (a UTF-16 byte-order mark): expected "
                       "ASCII or UTF-8 CSV");
    }
  }
  return true;
}

bool Reader::NextContentLine() {
  while (ReadLine()) {
    if (line_number_ == 1 && line_.size() >= 3 &&
        static_cast<unsigned char>(line_[0]) == 0xEF &&
        static_cast<unsigned char>(line_[1]) == 0xBB &&
        static_cast<unsigned char>(line_[2]) == 0xBF) {
      line_.remove_prefix(3);  // UTF-8 byte-order mark
    }
    const std::string_view t = Trim(line_);
    if (t.empty() || t.front() == '#') continue;
    if (t.find('\0') != std::string_view::npos) {
      throw InputError(name_, line_number_, 0,
                       "binary data (a NUL byte): expected CSV text");
    }
    return true;
  }
  return false;
}

}  // namespace magcal::internal::csv
