// The names of the job states, shared by the server and the client SDK: the sigparam.v1.JobState
// value's name without its JOB_STATE_ prefix ("QUEUED", "RUNNING", "SUCCEEDED", "FAILED",
// "CANCELLED", "UNSPECIFIED").
#pragma once

#include "sigparam/v1/sigparam.pb.h"

namespace sigparam::wire {

// The state's name; "UNKNOWN" for a value sigparam.v1.JobState does not have.
char const* jobStateName(v1::JobState s);

}  // namespace sigparam::wire
