#include "progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sigparam::cli {

ProgressBar::ProgressBar(bool quiet, std::string prefix)
    : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1), prefix_(std::move(prefix)) {}

ProgressBar::~ProgressBar() { end(); }

std::string ProgressBar::eta(double overall, double elapsed) {
  if (!(overall >= 0.02) || !(elapsed >= 1) || overall >= 1) return "";
  double const left = elapsed * (1 - overall) / overall;
  long const s = std::lround(left);
  char buf[48];
  if (s >= 60) {
    std::snprintf(buf, sizeof buf, "ETA %ld:%02ld", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "ETA %ld s", s);
  }
  return buf;
}

void ProgressBar::update(std::string const& label, Progress const& p) {
  if (quiet_) return;
  auto const now = Clock::now();
  double const overall = std::clamp(p.overall, 0.0, 1.0);
  double const elapsed = std::chrono::duration<double>(now - start_).count();
  std::string const eta_text = eta(overall, elapsed);
  bool const changed = label != last_label_;
  if (tty_) {
    if (!changed && overall < 1 && now - last_draw_ < std::chrono::milliseconds(100)) return;
    int const width = 30;
    int const filled = static_cast<int>(std::lround(overall * width));
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r[%s] %5.1f%%  %-8s %3d%%  %s%s%s\033[K", bar.c_str(), 100 * overall,
                 label.c_str(), static_cast<int>(100 * std::clamp(p.fraction, 0.0, 1.0)), eta_text.c_str(),
                 p.message.empty() ? "" : "  ", p.message.c_str());
    std::fflush(stderr);
    drawn_ = true;
    last_draw_ = now;
    last_label_ = label;
    return;
  }
  if (!changed && now - last_line_ < std::chrono::seconds(2)) return;
  std::fprintf(stderr, "%s%.0f%% %s %d%%%s%s%s%s\n", prefix_.c_str(), 100 * overall, label.c_str(),
               static_cast<int>(100 * std::clamp(p.fraction, 0.0, 1.0)), eta_text.empty() ? "" : " ",
               eta_text.c_str(), p.message.empty() ? "" : " ", p.message.c_str());
  last_line_ = now;
  last_label_ = label;
}

void ProgressBar::end() {
  if (drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace sigparam::cli
