#include "rpc_service.h"

#include <spdlog/spdlog.h>

#include <mutex>
#include <optional>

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

// The subject of the client certificate gRPC verified (mTLS), "" without one.
std::string certSubject(grpc::CallbackServerContext* ctx) {
  auto auth = ctx->auth_context();
  if (!auth || !auth->IsPeerAuthenticated()) return "";
  for (char const* property : {GRPC_X509_SUBJECT_PROPERTY_NAME, GRPC_X509_CN_PROPERTY_NAME}) {
    auto v = auth->FindPropertyValues(property);
    if (!v.empty()) return std::string(v.front().data(), v.front().size());
  }
  return "";
}

// Finishes a unary RPC with a sigparam status, counting errors.
void finishUnary(grpc::ServerUnaryReactor* r, Metrics& m, Status const& st) {
  grpc::Status g = toGrpcStatus(st);
  if (!g.ok()) m.rpcRefused(grpcCodeName(g.error_code()));
  r->Finish(g);
}

}  // namespace

Result<Caller> RpcService::authenticate(grpc::CallbackServerContext* ctx) {
  std::optional<std::string> header;
  auto const& md = ctx->client_metadata();
  auto it = md.find("authorization");
  if (it != md.end()) header = std::string(it->second.data(), it->second.size());
  return auth_.authenticate(header, peerIp(ctx->peer()), certSubject(ctx));
}

template <class Work>
grpc::ServerUnaryReactor* RpcService::unary(grpc::CallbackServerContext* ctx, Work work) {
  auto* r = ctx->DefaultReactor();
  auto caller = authenticate(ctx);
  if (!caller) {
    finishUnary(r, jobs_.metrics(), caller.status());
    return r;
  }
  pool_.post([this, r, c = std::move(*caller), work = std::move(work)]() mutable {
    finishUnary(r, jobs_.metrics(), work(c));
  });
  return r;
}

// ------------------------------------------------------------------------------------ UploadBlob

namespace {

class UploadReactor final : public grpc::ServerReadReactor<v1::UploadBlobRequest> {
 public:
  UploadReactor(Uploads& uploads, IoPool& pool, Metrics& metrics, v1::UploadBlobResponse* resp,
                Result<Caller> caller)
      : pool_(pool), metrics_(metrics), resp_(resp) {
    if (!caller) {
      end(caller.status());
      return;
    }
    stream_.emplace(uploads, std::move(*caller));
    StartRead(&req_);
  }

  void OnReadDone(bool ok) override {
    pool_.post([this, ok] { step(ok); });
  }
  void OnDone() override { delete this; }

 private:
  void step(bool ok) {
    if (!ok) {  // client half-closed: the upload is complete
      if (!stream_->begun()) return end(invalidArgument("header: the stream carried no header"));
      auto done = stream_->finish();
      if (!done) return end(done.status());
      fill(*done);
      return end(Status::ok());
    }
    if (!stream_->begun()) {
      if (!req_.has_header()) return end(invalidArgument("header: the first message must carry the header"));
      UploadHeaderParams h{req_.header().size(), req_.header().sha256(), req_.header().offset()};
      auto present = stream_->begin(h);
      if (!present) return end(present.status());
      if (*present) {  // already held: answer at once, ignore the rest of the stream
        fill(**present);
        return end(Status::ok());
      }
    } else {
      if (req_.has_header()) return end(invalidArgument("header: sent twice"));
      if (Status st = stream_->append(req_.chunk()); !st) return end(st);
    }
    StartRead(&req_);
  }

  // The upload is closed before the status goes out: a client that resumes as soon as it sees an
  // error must find the bytes this stream kept (and no claim of this stream on the blob).
  void end(Status const& st) {
    if (stream_) stream_->release();
    grpc::Status g = toGrpcStatus(st);
    if (!g.ok()) metrics_.rpcRefused(grpcCodeName(g.error_code()));
    Finish(g);
  }
  void fill(UploadDone const& d) {
    resp_->set_blob_id(d.blob_id);
    resp_->set_size(d.size);
    resp_->set_already_present(d.already_present);
  }
  IoPool& pool_;
  Metrics& metrics_;
  std::optional<Uploads::Stream> stream_;
  v1::UploadBlobResponse* resp_;
  v1::UploadBlobRequest req_;
};

// ------------------------------------------------------------------------------------ WatchJob

// Writes the latest snapshot after every change (coalescing changes that arrive while a write is in
// flight) and a heartbeat when nothing changed; finishes after writing a terminal state.
class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchJobResponse> {
 public:
  WatchReactor(JobService& jobs, WatchHub& hub, IoPool& pool, std::string id, Result<Caller> caller)
      : hub_(hub), pool_(pool) {
    if (!caller) {
      started_ = finished_ = true;
      Finish(toGrpcStatus(caller.status()));
      return;
    }
    pool.post([this, &jobs, id = std::move(id), c = std::move(*caller)] {
      auto first = jobs.get(id, c);
      std::optional<grpc::Status> fin;
      {
        std::lock_guard lock(mu_);
        started_ = true;
        if (!first) {
          fin = finishLocked(toGrpcStatus(first.status()));
        } else if (cancelled_) {
          fin = finishLocked(grpc::Status::CANCELLED);
        } else if (hub_.closing()) {
          fin = finishLocked(closingStatus());
        } else {
          latest_ = *first;
          change_pending_ = true;
          token_ = hub_.subscribe(*first, [this](JobRecord const& j, bool hb) { onEvent(j, hb); });
          subscribed_ = true;
          writeNextLocked();
        }
      }
      if (fin) Finish(*fin);
    });
  }

  void OnWriteDone(bool ok) override {
    std::optional<grpc::Status> fin;
    {
      std::lock_guard lock(mu_);
      writing_ = false;
      if (!ok || cancelled_) fin = finishLocked(grpc::Status::CANCELLED);
      else if (terminal_sent_) fin = finishLocked(grpc::Status::OK);
      else if (closing_) fin = finishLocked(closingStatus());
      else writeNextLocked();
    }
    if (fin) Finish(*fin);
  }

  void OnCancel() override {
    std::optional<grpc::Status> fin;
    {
      std::lock_guard lock(mu_);
      cancelled_ = true;
      // Before the first read the pool's task finishes the stream.
      if (started_ && !writing_) fin = finishLocked(grpc::Status::CANCELLED);
    }
    if (fin) Finish(*fin);
  }

  void OnDone() override {
    if (subscribed_) hub_.unsubscribe(token_);
    delete this;
  }

 private:
  // The replica shuts down: the stream ends with UNAVAILABLE, which the SDK answers by watching
  // again (through any replica, or this one once it is back).
  static grpc::Status closingStatus() {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "this replica is shutting down; watch the job again");
  }

  void onEvent(JobRecord const& job, bool heartbeat) {
    std::lock_guard lock(mu_);
    if (finished_) return;
    if (hub_.closing()) {
      closing_ = true;
      // The hub's thread must not finish the stream (OnDone unsubscribes, which waits for the hub's
      // calls to end): the pool does. A write in flight finishes it in OnWriteDone.
      if (!writing_)
        if (auto fin = finishLocked(closingStatus())) pool_.post([this, st = *fin] { Finish(st); });
      return;
    }
    if (heartbeat) {
      heartbeat_pending_ = true;
    } else if (job.version > latest_.version) {
      latest_ = job;
      change_pending_ = true;
    }
    if (!writing_) writeNextLocked();
  }

  void writeNextLocked() {
    if (finished_ || (!change_pending_ && !heartbeat_pending_)) return;
    bool changed = !sent_any_ || latest_.version != last_version_;
    if (!changed && !heartbeat_pending_) {
      change_pending_ = false;
      return;
    }
    msg_.Clear();
    toProto(latest_, msg_.mutable_job());
    msg_.set_heartbeat(!changed);
    sent_any_ = true;
    last_version_ = latest_.version;
    change_pending_ = heartbeat_pending_ = false;
    terminal_sent_ = isTerminal(latest_.state);
    writing_ = true;
    StartWrite(&msg_);
  }

  // Marks the stream finished; the caller calls Finish with the value after unlocking (OnDone may
  // delete this as soon as Finish is called).
  std::optional<grpc::Status> finishLocked(grpc::Status const& st) {
    if (finished_) return std::nullopt;
    finished_ = true;
    return st;
  }

  WatchHub& hub_;
  IoPool& pool_;
  uint64_t token_ = 0;
  bool subscribed_ = false;
  std::mutex mu_;
  bool started_ = false, writing_ = false, finished_ = false, cancelled_ = false, terminal_sent_ = false;
  bool closing_ = false;
  bool change_pending_ = false, heartbeat_pending_ = false, sent_any_ = false;
  uint64_t last_version_ = 0;
  JobRecord latest_;
  v1::WatchJobResponse msg_;
};

// ------------------------------------------------------------------------------------ ReadArtifact

class ArtifactReactor final : public grpc::ServerWriteReactor<v1::ArtifactChunk> {
 public:
  ArtifactReactor(JobService& jobs, IoPool& pool, v1::ReadArtifactRequest const& req, Result<Caller> caller)
      : jobs_(jobs), pool_(pool) {
    if (!caller) {
      end(caller.status());
      return;
    }
    pool_.post([this, job = req.job_id(), name = req.name(), offset = req.offset(), chunk = req.chunk_size(),
                c = std::move(*caller)] {
      if (Status st = init(job, name, offset, chunk, c); !st) return end(st);
      next();
    });
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status::CANCELLED);
    pool_.post([this] { next(); });
  }
  void OnDone() override { delete this; }

 private:
  Status init(std::string const& job, std::string const& name, uint64_t offset, uint32_t chunk, Caller const& c) {
    auto ref = jobs_.artifact(job, name, c);
    if (!ref) return ref.status();
    blob_ = ref->blob_id;
    size_ = ref->size;
    offset_ = offset;
    if (offset_ > size_)
      return invalidArgument("offset: " + std::to_string(offset_) + " is past the end (" + std::to_string(size_) +
                             " bytes)");
    chunk_ = chunk == 0 ? 256 * 1024 : chunk;
    if (chunk_ > Uploads::kMaxChunk) return invalidArgument("chunk_size: at most 1 MiB");
    return Status::ok();
  }

  void next() {
    if (offset_ >= size_ && sent_any_) return Finish(grpc::Status::OK);
    auto data = jobs_.readBlobRange(blob_, offset_, chunk_);
    if (!data) return end(data.status());
    msg_.Clear();
    msg_.set_offset(offset_);
    msg_.set_total_size(size_);
    offset_ += data->size();
    msg_.set_data(std::move(*data));
    sent_any_ = true;
    StartWrite(&msg_);
  }
  void end(Status const& st) {
    grpc::Status g = toGrpcStatus(st);
    jobs_.metrics().rpcRefused(grpcCodeName(g.error_code()));
    Finish(g);
  }
  JobService& jobs_;
  IoPool& pool_;
  std::string blob_;
  uint64_t size_ = 0, offset_ = 0, chunk_ = 0;
  bool sent_any_ = false;
  v1::ArtifactChunk msg_;
};

}  // namespace

grpc::ServerReadReactor<v1::UploadBlobRequest>* RpcService::UploadBlob(grpc::CallbackServerContext* ctx,
                                                                       v1::UploadBlobResponse* resp) {
  return new UploadReactor(uploads_, pool_, jobs_.metrics(), resp, authenticate(ctx));
}

grpc::ServerWriteReactor<v1::WatchJobResponse>* RpcService::WatchJob(grpc::CallbackServerContext* ctx,
                                                                     v1::WatchJobRequest const* req) {
  return new WatchReactor(jobs_, hub_, pool_, req->job_id(), authenticate(ctx));
}

grpc::ServerWriteReactor<v1::ArtifactChunk>* RpcService::ReadArtifact(grpc::CallbackServerContext* ctx,
                                                                      v1::ReadArtifactRequest const* req) {
  return new ArtifactReactor(jobs_, pool_, *req, authenticate(ctx));
}

// ------------------------------------------------------------------------------------ unary RPCs

grpc::ServerUnaryReactor* RpcService::QueryUpload(grpc::CallbackServerContext* ctx,
                                                  v1::QueryUploadRequest const* req, v1::QueryUploadResponse* resp) {
  return unary(ctx, [this, sha = req->sha256(), resp](Caller const& c) {
    auto r = uploads_.query(sha, c);
    if (!r) return r.status();
    resp->set_received_bytes(r->received_bytes);
    resp->set_complete(r->complete);
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* RpcService::SubmitJob(grpc::CallbackServerContext* ctx, v1::SubmitJobRequest const* req,
                                                v1::SubmitJobResponse* resp) {
  return unary(ctx, [this, p = fromProto(*req), resp](Caller const& c) {
    auto r = jobs_.submit(p, c);
    if (!r) {
      spdlog::info("SubmitJob from {} refused: {}", c.id, r.status().toString());
      return r.status();
    }
    toProto(r->job, resp->mutable_job());
    resp->set_deduplicated(r->deduplicated);
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* RpcService::GetJob(grpc::CallbackServerContext* ctx, v1::GetJobRequest const* req,
                                             v1::Job* resp) {
  return unary(ctx, [this, id = req->job_id(), resp](Caller const& c) {
    auto r = jobs_.get(id, c);
    if (!r) return r.status();
    toProto(*r, resp);
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* RpcService::ListJobs(grpc::CallbackServerContext* ctx, v1::ListJobsRequest const* req,
                                               v1::ListJobsResponse* resp) {
  return unary(ctx, [this, size = req->page_size(), token = req->page_token(), resp](Caller const& c) {
    auto r = jobs_.list(c, size, token);
    if (!r) return r.status();
    for (auto const& j : r->jobs) toProto(j, resp->add_jobs());
    resp->set_next_page_token(r->next_page_token);
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* RpcService::CancelJob(grpc::CallbackServerContext* ctx, v1::CancelJobRequest const* req,
                                                v1::Job* resp) {
  return unary(ctx, [this, id = req->job_id(), resp](Caller const& c) {
    auto r = jobs_.cancel(id, c);
    if (!r) return r.status();
    toProto(*r, resp);
    return Status::ok();
  });
}

}  // namespace sigparam::server
