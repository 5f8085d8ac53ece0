// Conversion between the wire messages (sigparam.v1) and the server's own types: the one place
// where protobuf meets the service layer.
#pragma once

#include "job_service.h"
#include "sigparam/v1/sigparam.pb.h"
#include "sigparam/wire/bake_options.h"

namespace sigparam::server {

SubmitOptions fromProto(v1::BakeOptions const& o);
SubmitParams fromProto(v1::SubmitJobRequest const& r);
using wire::toProto;  // BakeOptions -> v1::BakeOptions, shared with the client SDK
void toProto(JobRecord const& j, v1::Job* out);
v1::JobState toProto(JobState s);

}  // namespace sigparam::server
