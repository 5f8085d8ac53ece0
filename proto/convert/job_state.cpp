#include "sigparam/wire/job_state.h"

#include <string_view>

namespace sigparam::wire {

char const* jobStateName(v1::JobState s) {
  constexpr std::string_view kPrefix = "JOB_STATE_";
  if (!v1::JobState_IsValid(s)) return "UNKNOWN";
  std::string const& full = v1::JobState_Name(s);  // static storage of the generated descriptor
  return full.c_str() + kPrefix.size();
}

}  // namespace sigparam::wire
