#include "convert.h"

#include "sigparam/wire/job_state.h"
#include "sigparam/wire/progress.h"

namespace sigparam::server {

char const* jobStateName(JobState s) { return wire::jobStateName(toProto(s)); }

SubmitOptions fromProto(v1::BakeOptions const& o) {
  SubmitOptions s;
  s.bake = wire::fromProto(o);
  if (o.has_max_faces()) s.max_faces = o.max_faces();
  if (o.has_max_size()) s.max_size = o.max_size();
  return s;
}

SubmitParams fromProto(v1::SubmitJobRequest const& r) {
  SubmitParams p;
  p.request_id = r.request_id();
  p.mesh_blob_id = r.mesh_blob_id();
  p.mesh_name = r.mesh_name();
  p.signal_blob_id = r.signal_blob_id();
  p.signal_name = r.signal_name();
  p.options = fromProto(r.options());
  return p;
}

v1::JobState toProto(JobState s) {
  switch (s) {
    case JobState::kQueued: return v1::JOB_STATE_QUEUED;
    case JobState::kRunning: return v1::JOB_STATE_RUNNING;
    case JobState::kSucceeded: return v1::JOB_STATE_SUCCEEDED;
    case JobState::kFailed: return v1::JOB_STATE_FAILED;
    case JobState::kCancelled: return v1::JOB_STATE_CANCELLED;
  }
  return v1::JOB_STATE_UNSPECIFIED;
}

void toProto(JobRecord const& r, v1::Job* out) {
  out->set_id(r.id);
  out->set_state(toProto(r.state));
  out->set_request_id(r.request_id);
  out->set_mesh_blob_id(r.mesh_blob_id);
  out->set_mesh_name(r.mesh_name);
  out->set_signal_blob_id(r.signal_blob_id);
  out->set_signal_name(r.signal_name);
  toProto(r.options, out->mutable_options());
  wire::toProto(r.progress, out->mutable_progress());
  out->set_attempt(r.attempt);
  if (!r.error_code.empty()) {
    out->mutable_error()->set_code(r.error_code);
    out->mutable_error()->set_message(r.error_message);
  }
  out->set_create_time_ms(r.created_ms);
  out->set_start_time_ms(r.started_ms);
  out->set_finish_time_ms(r.finished_ms);
  for (auto const& a : r.artifacts) {
    auto* x = out->add_artifacts();
    x->set_name(a.name);
    x->set_size(a.size);
    x->set_sha256(a.blob_id);
  }
  out->set_cancel_requested(r.cancel_requested);
  out->set_version(r.version);
  out->set_owner(r.owner);
  for (auto const& a : r.attempts) {
    auto* x = out->add_attempts();
    x->set_attempt(a.attempt);
    x->set_replica(a.replica);
    x->set_start_time_ms(a.started_ms);
    x->set_end_time_ms(a.ended_ms);
    x->set_outcome(a.outcome);
    if (!a.error_code.empty() || !a.error_message.empty()) {
      x->mutable_error()->set_code(a.error_code);
      x->mutable_error()->set_message(a.error_message);
    }
  }
}

}  // namespace sigparam::server
