// Conversion between the wire messages (sigparam.v1) and the server's own types: the one place
// where protobuf meets the service layer.
#pragma once

#include "job_service.h"
#include "sigparam/v1/sigparam.pb.h"

namespace sigparam::server {

SubmitOptions fromProto(v1::BakeOptions const& o);
SubmitParams fromProto(v1::SubmitJobRequest const& r);
void toProto(BakeOptions const& o, v1::BakeOptions* out);
void toProto(JobSnapshot const& j, v1::Job* out);
v1::JobState toProto(JobState s);

}  // namespace sigparam::server
