// Progress lines on standard error (cli/progress.h).
#include "cli/progress.h"

#include <cstdio>
#include <iostream>

#include <unistd.h>

namespace magcal::cli {

bool ProgressWanted(bool quiet) { return !quiet && isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label, bool enabled, std::ostream& out, double delay_s)
    : label_(std::move(label)),
      enabled_(enabled),
      out_(out),
      delay_s_(delay_s),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

Progress::Progress(std::string label, bool enabled)
    : Progress(std::move(label), enabled, std::cerr) {}

Progress::~Progress() { Finish(); }

void Progress::Update(double done, double total, const std::string& what) {
  if (!enabled_) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (elapsed < delay_s_) return;
  if (shown_ && std::chrono::duration<double>(now - last_).count() < 0.2) return;
  last_ = now;
  char buf[160];
  if (total > 0) {
    std::snprintf(buf, sizeof buf, "%s%s%s: %.0f%% (%.0f of %.0f), %.0f s",
                  label_.c_str(), what.empty() ? "" : " ", what.c_str(),
                  100.0 * done / total, done, total, elapsed);
  } else {
    std::snprintf(buf, sizeof buf, "%s%s%s: %.0f, %.0f s", label_.c_str(),
                  what.empty() ? "" : " ", what.c_str(), done, elapsed);
  }
  std::string line = buf;
  const std::size_t width = line.size();
  if (width < width_) line.append(width_ - width, ' ');
  width_ = width;
  out_ << "\r" << line << std::flush;
  shown_ = true;
}

void Progress::Finish() {
  if (!enabled_) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!shown_) return;
  out_ << "\r" << std::string(width_, ' ') << "\r" << std::flush;
  shown_ = false;
}

}  // namespace magcal::cli
