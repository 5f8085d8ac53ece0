// Progress reporting and cancellation shared by every pipeline stage.
#pragma once

#include <functional>
#include <string>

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

}  // namespace sigparam
