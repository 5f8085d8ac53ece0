#include "rpc_service.h"

#include <spdlog/spdlog.h>

#include <mutex>

#include "convert.h"

namespace sigparam::server {

grpc::StatusCode toGrpcCode(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return grpc::StatusCode::OK;
    case StatusCode::kInvalidArgument: return grpc::StatusCode::INVALID_ARGUMENT;
    case StatusCode::kNotFound: return grpc::StatusCode::NOT_FOUND;
    case StatusCode::kResourceExhausted: return grpc::StatusCode::RESOURCE_EXHAUSTED;
    case StatusCode::kFailedPrecondition: return grpc::StatusCode::FAILED_PRECONDITION;
    case StatusCode::kCancelled: return grpc::StatusCode::CANCELLED;
    case StatusCode::kDeadlineExceeded: return grpc::StatusCode::DEADLINE_EXCEEDED;
    case StatusCode::kUnavailable: return grpc::StatusCode::UNAVAILABLE;
    case StatusCode::kInternal: return grpc::StatusCode::INTERNAL;
    case StatusCode::kUnauthenticated: return grpc::StatusCode::UNAUTHENTICATED;
    case StatusCode::kPermissionDenied: return grpc::StatusCode::PERMISSION_DENIED;
  }
  return grpc::StatusCode::UNKNOWN;
}

char const* grpcCodeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::OK: return "OK";
    case grpc::StatusCode::CANCELLED: return "CANCELLED";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND: return "NOT_FOUND";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::StatusCode::UNAUTHENTICATED: return "UNAUTHENTICATED";
    case grpc::StatusCode::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::StatusCode::INTERNAL: return "INTERNAL";
    default: return "OTHER";
  }
}

grpc::Status toGrpcStatus(Status const& st) {
  if (st.isOk()) return grpc::Status::OK;
  return grpc::Status(toGrpcCode(st.code()), st.message());
}

namespace {

std::string peerIp(std::string const& peer) {
  // "ipv4:127.0.0.1:1234", "ipv6:[::1]:1234", "unix:/path"
  auto colon = peer.find(':');
  std::string rest = colon == std::string::npos ? peer : peer.substr(colon + 1);
  if (!rest.empty() && rest.front() == '[') {
    auto close = rest.find(']');
    return close == std::string::npos ? rest : rest.substr(1, close - 1);
  }
  auto last = rest.rfind(':');
  return last == std::string::npos ? rest : rest.substr(0, last);
}

}  // namespace

grpc::Status RpcService::authenticate(grpc::CallbackServerContext* ctx, std::string* client_id) {
  std::optional<std::string> header;
  auto const& md = ctx->client_metadata();
  auto it = md.find("authorization");
  if (it != md.end()) header = std::string(it->second.data(), it->second.size());
  auto id = auth_.authenticate(header, peerIp(ctx->peer()));
  if (!id) {
    grpc::Status st = toGrpcStatus(id.status());
    jobs_.metrics().rpcRefused(grpcCodeName(st.error_code()));
    return st;
  }
  *client_id = *id;
  return grpc::Status::OK;
}

grpc::ServerUnaryReactor* RpcService::finishUnary(grpc::CallbackServerContext* ctx, grpc::Status const& st) {
  if (!st.ok()) jobs_.metrics().rpcRefused(grpcCodeName(st.error_code()));
  auto* r = ctx->DefaultReactor();
  r->Finish(st);
  return r;
}

// ------------------------------------------------------------------------------------ UploadBlob

namespace {

class UploadReactor final : public grpc::ServerReadReactor<v1::UploadBlobRequest> {
 public:
  UploadReactor(JobService& jobs, v1::UploadBlobResponse* resp, grpc::Status auth)
      : stream_(jobs), resp_(resp) {
    if (!auth.ok()) {
      Finish(auth);
      return;
    }
    StartRead(&req_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // client half-closed: the upload is complete
      if (!stream_.begun()) return end(toGrpcStatus(invalidArgument("header: the stream carried no header")));
      auto done = stream_.finish();
      if (!done) return end(toGrpcStatus(done.status()));
      fill(*done);
      return end(grpc::Status::OK);
    }
    if (!stream_.begun()) {
      if (!req_.has_header())
        return end(toGrpcStatus(invalidArgument("header: the first message must carry the header")));
      UploadHeaderParams h{req_.header().size(), req_.header().sha256(), req_.header().offset()};
      auto present = stream_.begin(h);
      if (!present) return end(toGrpcStatus(present.status()));
      if (*present) {  // already stored: answer at once, ignore the rest of the stream
        fill(**present);
        return end(grpc::Status::OK);
      }
    } else {
      if (req_.has_header())
        return end(toGrpcStatus(invalidArgument("header: sent twice")));
      Status st = stream_.append(req_.chunk(), false);
      if (!st) return end(toGrpcStatus(st));
    }
    StartRead(&req_);
  }

  void OnDone() override { delete this; }

 private:
  // The upload is closed before the status goes out: a client that resumes as soon as it sees an
  // error must find the bytes this stream kept (and no claim of this stream on the blob).
  void end(grpc::Status const& st) {
    stream_.release();
    Finish(st);
  }
  void fill(UploadDone const& d) {
    resp_->set_blob_id(d.blob_id);
    resp_->set_size(d.size);
    resp_->set_already_present(d.already_present);
  }
  JobService::UploadStream stream_;
  v1::UploadBlobResponse* resp_;
  v1::UploadBlobRequest req_;
};

}  // namespace

grpc::ServerReadReactor<v1::UploadBlobRequest>* RpcService::UploadBlob(grpc::CallbackServerContext* ctx,
                                                                       v1::UploadBlobResponse* resp) {
  std::string client;
  return new UploadReactor(jobs_, resp, authenticate(ctx, &client));
}

// ------------------------------------------------------------------------------------ unary RPCs

grpc::ServerUnaryReactor* RpcService::QueryUpload(grpc::CallbackServerContext* ctx,
                                                  v1::QueryUploadRequest const* req,
                                                  v1::QueryUploadResponse* resp) {
  std::string client;
  if (auto a = authenticate(ctx, &client); !a.ok()) return finishUnary(ctx, a);
  auto r = jobs_.queryUpload(req->sha256());
  if (!r) return finishUnary(ctx, toGrpcStatus(r.status()));
  resp->set_received_bytes(r->received_bytes);
  resp->set_complete(r->complete);
  return finishUnary(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* RpcService::SubmitJob(grpc::CallbackServerContext* ctx,
                                                v1::SubmitJobRequest const* req,
                                                v1::SubmitJobResponse* resp) {
  std::string client;
  if (auto a = authenticate(ctx, &client); !a.ok()) return finishUnary(ctx, a);
  auto r = jobs_.submit(fromProto(*req), client);
  if (!r) {
    spdlog::info("SubmitJob from {} refused: {}", client, r.status().toString());
    return finishUnary(ctx, toGrpcStatus(r.status()));
  }
  toProto(r->job, resp->mutable_job());
  resp->set_deduplicated(r->deduplicated);
  return finishUnary(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* RpcService::GetJob(grpc::CallbackServerContext* ctx, v1::GetJobRequest const* req,
                                             v1::Job* resp) {
  std::string client;
  if (auto a = authenticate(ctx, &client); !a.ok()) return finishUnary(ctx, a);
  auto r = jobs_.get(req->job_id());
  if (!r) return finishUnary(ctx, toGrpcStatus(r.status()));
  toProto(*r, resp);
  return finishUnary(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* RpcService::ListJobs(grpc::CallbackServerContext* ctx,
                                               v1::ListJobsRequest const* req, v1::ListJobsResponse* resp) {
  std::string client;
  if (auto a = authenticate(ctx, &client); !a.ok()) return finishUnary(ctx, a);
  auto r = jobs_.list(req->page_size(), req->page_token());
  if (!r) return finishUnary(ctx, toGrpcStatus(r.status()));
  for (auto const& j : r->jobs) toProto(j, resp->add_jobs());
  resp->set_next_page_token(r->next_page_token);
  return finishUnary(ctx, grpc::Status::OK);
}

grpc::ServerUnaryReactor* RpcService::CancelJob(grpc::CallbackServerContext* ctx,
                                                v1::CancelJobRequest const* req, v1::Job* resp) {
  std::string client;
  if (auto a = authenticate(ctx, &client); !a.ok()) return finishUnary(ctx, a);
  auto r = jobs_.cancel(req->job_id());
  if (!r) return finishUnary(ctx, toGrpcStatus(r.status()));
  toProto(*r, resp);
  return finishUnary(ctx, grpc::Status::OK);
}

// ------------------------------------------------------------------------------------ WatchJob

namespace {

// Writes the latest snapshot after every change (coalescing changes that arrive while a write is in
// flight) and a heartbeat when nothing changed; finishes after writing a terminal state.
class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchJobResponse> {
 public:
  WatchReactor(JobService& jobs, std::string id, grpc::Status auth) : jobs_(jobs), id_(std::move(id)) {
    if (!auth.ok()) {
      Finish(auth);
      return;
    }
    auto first = jobs_.get(id_);
    if (!first) {
      Finish(toGrpcStatus(first.status()));
      return;
    }
    token_ = jobs_.subscribe(id_, [this](bool hb) { onEvent(hb); });
    subscribed_ = true;
    onEvent(false);  // the snapshot
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mu_);
    writing_ = false;
    if (!ok || cancelled_) return finishLocked(grpc::Status::CANCELLED);
    if (terminal_sent_) return finishLocked(grpc::Status::OK);
    writeNextLocked();
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    cancelled_ = true;
    if (!writing_) finishLocked(grpc::Status::CANCELLED);
  }

  void OnDone() override {
    if (subscribed_) jobs_.unsubscribe(token_);
    delete this;
  }

 private:
  void onEvent(bool heartbeat) {
    std::lock_guard lock(mu_);
    if (finished_) return;
    (heartbeat ? heartbeat_pending_ : change_pending_) = true;
    if (!writing_) writeNextLocked();
  }

  void writeNextLocked() {
    if (finished_ || (!change_pending_ && !heartbeat_pending_)) return;
    auto snap = jobs_.get(id_);
    if (!snap) return finishLocked(toGrpcStatus(snap.status()));
    bool changed = !sent_any_ || snap->version != last_version_ || snap->version == 0;
    if (!changed && !heartbeat_pending_) {
      change_pending_ = false;
      return;
    }
    msg_.Clear();
    toProto(*snap, msg_.mutable_job());
    msg_.set_heartbeat(!changed);
    sent_any_ = true;
    last_version_ = snap->version;
    change_pending_ = heartbeat_pending_ = false;
    terminal_sent_ = isTerminal(snap->record.state);
    writing_ = true;
    StartWrite(&msg_);
  }

  void finishLocked(grpc::Status const& st) {
    if (finished_) return;
    finished_ = true;
    Finish(st);
  }

  JobService& jobs_;
  std::string id_;
  uint64_t token_ = 0;
  bool subscribed_ = false;
  std::mutex mu_;
  bool writing_ = false, finished_ = false, cancelled_ = false, terminal_sent_ = false;
  bool change_pending_ = false, heartbeat_pending_ = false, sent_any_ = false;
  uint64_t last_version_ = 0;
  v1::WatchJobResponse msg_;
};

// ------------------------------------------------------------------------------------ ReadArtifact

class ArtifactReactor final : public grpc::ServerWriteReactor<v1::ArtifactChunk> {
 public:
  ArtifactReactor(JobService& jobs, v1::ReadArtifactRequest const& req, grpc::Status auth) : jobs_(jobs) {
    grpc::Status st = init(req, auth);
    if (!st.ok()) {
      Finish(st);
      return;
    }
    next();
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status::CANCELLED);
    next();
  }
  void OnDone() override { delete this; }

 private:
  grpc::Status init(v1::ReadArtifactRequest const& req, grpc::Status const& auth) {
    if (!auth.ok()) return auth;
    auto ref = jobs_.artifact(req.job_id(), req.name());
    if (!ref) return toGrpcStatus(ref.status());
    blob_ = ref->blob_id;
    size_ = ref->size;
    offset_ = req.offset();
    if (offset_ > size_)
      return toGrpcStatus(invalidArgument("offset: " + std::to_string(offset_) + " is past the end (" +
                                          std::to_string(size_) + " bytes)"));
    chunk_ = req.chunk_size() == 0 ? 256 * 1024 : req.chunk_size();
    if (chunk_ > JobService::kMaxChunk) return toGrpcStatus(invalidArgument("chunk_size: at most 1 MiB"));
    return grpc::Status::OK;
  }

  void next() {
    if (offset_ >= size_ && sent_any_) return Finish(grpc::Status::OK);
    auto data = jobs_.readBlobRange(blob_, offset_, chunk_);
    if (!data) return Finish(toGrpcStatus(data.status()));
    msg_.Clear();
    msg_.set_offset(offset_);
    msg_.set_total_size(size_);
    offset_ += data->size();
    msg_.set_data(std::move(*data));
    sent_any_ = true;
    StartWrite(&msg_);
  }
  JobService& jobs_;
  std::string blob_;
  uint64_t size_ = 0, offset_ = 0, chunk_ = 0;
  bool sent_any_ = false;
  v1::ArtifactChunk msg_;
};

}  // namespace

grpc::ServerWriteReactor<v1::WatchJobResponse>* RpcService::WatchJob(grpc::CallbackServerContext* ctx,
                                                                     v1::WatchJobRequest const* req) {
  std::string client;
  return new WatchReactor(jobs_, req->job_id(), authenticate(ctx, &client));
}

grpc::ServerWriteReactor<v1::ArtifactChunk>* RpcService::ReadArtifact(grpc::CallbackServerContext* ctx,
                                                                      v1::ReadArtifactRequest const* req) {
  std::string client;
  return new ArtifactReactor(jobs_, *req, authenticate(ctx, &client));
}

}  // namespace sigparam::server
