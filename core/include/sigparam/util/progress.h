// Progress reporting and cancellation shared by every pipeline stage.
#pragma once

#include <chrono>
#include <functional>
#include <string>
#include <utility>

namespace sigparam {

struct Progress {
  std::string stage;     // e.g. "load", "signal", "tensors", "param", "pack", "tune", "bake", "eval"
  double fraction = 0;   // 0..1 within the stage
  int iteration = 0;     // optimizer iteration, 0 when not iterating
  double energy = 0;     // current energy when optimizing, 0 otherwise
  std::string message;   // free text for humans, may be empty
  // 0..1 across the whole job (a bake: every stage, weighted by its estimated cost; never
  // decreases), filled in by the pipeline; 0 where only a stage reports.
  double overall = 0;
};

// Returns false to cancel the running stage; the stage then returns StatusCode::kCancelled.
using ProgressCallback = std::function<bool(Progress const&)>;

// Calls cb if set; returns false if the callback asked to cancel.
inline bool report(ProgressCallback const& cb, Progress const& p) { return !cb || cb(p); }

// Reports a long loop's progress through cb at most every 50 ms (the first call always), so that it
// is cheap to call every iteration: the stage stays responsive to a cancel and never falls silent.
// The part's fraction f in [0, 1] is reported as lo + (hi - lo)·f of the stage. Once cb has returned
// false every later call returns false without calling it again (cancelled() tells).
class ProgressTicker {
 public:
  ProgressTicker(ProgressCallback const& cb, std::string stage, double lo = 0, double hi = 1)
      : cb_(cb), stage_(std::move(stage)), lo_(lo), hi_(hi) {}
  bool operator()(double f, std::string const& message = {}) {
    if (cancelled_) return false;
    if (!cb_) return true;
    auto const now = std::chrono::steady_clock::now();
    if (called_ && now - last_ < std::chrono::milliseconds(50)) return true;
    called_ = true;
    last_ = now;
    double const g = f < 0 ? 0 : (f > 1 ? 1 : f);
    if (!cb_({stage_, lo_ + (hi_ - lo_) * g, 0, 0, message})) cancelled_ = true;
    return !cancelled_;
  }
  // The same callback for a sub-range [lo, hi] of this ticker's range.
  ProgressTicker part(double lo, double hi) const {
    return ProgressTicker(cb_, stage_, lo_ + (hi_ - lo_) * lo, lo_ + (hi_ - lo_) * hi);
  }
  bool cancelled() const { return cancelled_; }

 private:
  ProgressCallback const& cb_;
  std::string stage_;
  double lo_, hi_;
  bool called_ = false, cancelled_ = false;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace sigparam
