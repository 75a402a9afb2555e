// Progress on standard error for work that can take more than a second or
// two (simulate, apply, the bootstrap, reading large files, report): one
// line rewritten in place ("\r"), shown only when standard error is a
// terminal and --quiet was not given, first after `delay_s`, then at most
// five times a second, and cleared when the work is done.
#ifndef MAGCAL_CLI_PROGRESS_H_
#define MAGCAL_CLI_PROGRESS_H_

#include <chrono>
#include <cstdint>
#include <mutex>
#include <ostream>
#include <string>

namespace magcal::cli {

// Whether progress should show: standard error is a terminal and not quiet.
bool ProgressWanted(bool quiet);

class Progress {
 public:
  // Shows nothing unless `enabled` (ProgressWanted).
  Progress(std::string label, bool enabled, std::ostream& out,
           double delay_s = 1.0);
  Progress(std::string label, bool enabled);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // `done` of `total` (total <= 0: a count without a percentage, e.g.
  // rows of a file of unknown length); `what` names the stage ("bootstrap").
  // Safe to call from several threads.
  void Update(double done, double total, const std::string& what = "");
  // Clears the line (also done by the destructor).
  void Finish();

 private:
  std::string label_;
  bool enabled_;
  std::ostream& out_;
  double delay_s_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_;
  bool shown_ = false;
  std::size_t width_ = 0;
  std::mutex mutex_;
};

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_PROGRESS_H_
