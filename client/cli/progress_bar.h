// The CLI's progress display on stderr, shared by local and remote bakes: on a terminal one redrawn
// line (the overall bar, the stage, its own fraction and an ETA), otherwise a plain line whenever
// the stage changes and at most one every 2 s in between.
#pragma once

#include <chrono>
#include <string>

#include "sigparam/util/progress.h"

namespace sigparam::cli {

class ProgressBar {
 public:
  // prefix: put before every plain line (e.g. "job j-…: "); quiet: print nothing.
  explicit ProgressBar(bool quiet, std::string prefix = "");
  ~ProgressBar();
  ProgressBar(ProgressBar const&) = delete;
  ProgressBar& operator=(ProgressBar const&) = delete;

  // label: the stage, or a job state ("QUEUED", "SUCCEEDED") when the job does not run.
  void update(std::string const& label, Progress const& p);
  // Ends a redrawn line.
  void end();

  // "ETA 1:05", "ETA 12 s", or "" while the overall fraction or the elapsed time is too small to
  // extrapolate (under 2 % or 1 s). Exposed for tests.
  static std::string eta(double overall, double elapsed_seconds);

 private:
  using Clock = std::chrono::steady_clock;
  bool quiet_, tty_;
  std::string prefix_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_{};
  Clock::time_point last_line_{};
  std::string last_label_;
  bool drawn_ = false;
};

}  // namespace sigparam::cli
