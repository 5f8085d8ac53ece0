// The SDK over the generated gRPC stubs. All proto <-> SDK type conversion is in this file.
#include "sigparam/client/client.h"

#include <grpcpp/grpcpp.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "sigparam/mesh/gltf_pack.h"
#include "sigparam/v1/sigparam.grpc.pb.h"
#include "sigparam/wire/bake_options.h"
#include "sigparam/wire/job_state.h"
#include "sigparam/wire/progress.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::client {

char const* jobStateName(JobState s) { return wire::jobStateName(static_cast<v1::JobState>(s)); }

namespace {

thread_local Error t_last_error;

char const* grpcCodeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::OK: return "OK";
    case grpc::StatusCode::CANCELLED: return "CANCELLED";
    case grpc::StatusCode::UNKNOWN: return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND: return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED: return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL: return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS: return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED: return "UNAUTHENTICATED";
    default: return "UNKNOWN";
  }
}

// The one mapping of gRPC codes to sigparam codes. The codes sigparam lacks (UNKNOWN, ABORTED,
// DATA_LOSS, ...) become kInternal with their gRPC name as a message prefix (and in
// Client::lastError()).
Status fromGrpc(grpc::Status const& s) {
  if (s.ok()) return Status::ok();
  t_last_error = {grpcCodeName(s.error_code()), s.error_message()};
  switch (s.error_code()) {
    case grpc::StatusCode::INVALID_ARGUMENT: return {StatusCode::kInvalidArgument, s.error_message()};
    case grpc::StatusCode::NOT_FOUND: return {StatusCode::kNotFound, s.error_message()};
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return {StatusCode::kResourceExhausted, s.error_message()};
    case grpc::StatusCode::FAILED_PRECONDITION: return {StatusCode::kFailedPrecondition, s.error_message()};
    case grpc::StatusCode::CANCELLED: return {StatusCode::kCancelled, s.error_message()};
    case grpc::StatusCode::DEADLINE_EXCEEDED: return {StatusCode::kDeadlineExceeded, s.error_message()};
    case grpc::StatusCode::UNAVAILABLE: return {StatusCode::kUnavailable, s.error_message()};
    case grpc::StatusCode::INTERNAL: return {StatusCode::kInternal, s.error_message()};
    case grpc::StatusCode::UNAUTHENTICATED: return {StatusCode::kUnauthenticated, s.error_message()};
    case grpc::StatusCode::PERMISSION_DENIED: return {StatusCode::kPermissionDenied, s.error_message()};
    default:
      return {StatusCode::kInternal, std::string(grpcCodeName(s.error_code())) + ": " + s.error_message()};
  }
}

StatusCode codeFromName(std::string const& n) {
  for (StatusCode c : {StatusCode::kInvalidArgument, StatusCode::kNotFound, StatusCode::kResourceExhausted,
                       StatusCode::kFailedPrecondition, StatusCode::kCancelled, StatusCode::kDeadlineExceeded,
                       StatusCode::kUnavailable, StatusCode::kInternal, StatusCode::kUnauthenticated,
                       StatusCode::kPermissionDenied})
    if (n == statusCodeName(c)) return c;
  return StatusCode::kInternal;
}

std::string randomRequestId() {
  static std::mutex mu;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard lock(mu);
  char buf[40];
  std::snprintf(buf, sizeof buf, "r-%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

using wire::fromProto;
using wire::toProto;

JobInfo fromProto(v1::Job const& j) {
  JobInfo i;
  i.id = j.id();
  i.state = static_cast<JobState>(j.state());
  i.request_id = j.request_id();
  i.mesh_blob_id = j.mesh_blob_id();
  i.mesh_name = j.mesh_name();
  i.signal_blob_id = j.signal_blob_id();
  i.signal_name = j.signal_name();
  i.options = fromProto(j.options());
  i.progress = fromProto(j.progress());
  i.attempt = j.attempt();
  i.error_code = j.error().code();
  i.error_message = j.error().message();
  i.create_time_ms = j.create_time_ms();
  i.start_time_ms = j.start_time_ms();
  i.finish_time_ms = j.finish_time_ms();
  for (auto const& a : j.artifacts()) i.artifacts.push_back({a.name(), a.size(), a.sha256()});
  i.cancel_requested = j.cancel_requested();
  i.version = j.version();
  for (auto const& a : j.attempts())
    i.attempts.push_back({a.attempt(), a.replica(), a.start_time_ms(), a.end_time_ms(), a.outcome(),
                          a.error().code(), a.error().message()});
  i.owner = j.owner();
  return i;
}

bool retryable(grpc::StatusCode c) {
  return c == grpc::StatusCode::UNAVAILABLE || c == grpc::StatusCode::CANCELLED ||
         c == grpc::StatusCode::DEADLINE_EXCEEDED || c == grpc::StatusCode::UNKNOWN ||
         c == grpc::StatusCode::INTERNAL;
}

}  // namespace

struct Client::Impl {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Sigparam::Stub> stub;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;

  void prepare(grpc::ClientContext& ctx, bool deadline = true) const {
    if (!options.token.empty()) ctx.AddMetadata("authorization", "Bearer " + options.token);
    if (deadline)
      ctx.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(options.rpc_timeout_seconds * 1000)));
  }

  void backoff(int attempt) const {
    double s = options.retry_backoff_seconds;
    for (int i = 0; i < attempt && s < 4; ++i) s *= 2;
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(s, 4.0)));
  }

  // Reads an artifact from offset 0, handing each chunk to `write` in order; a dropped stream
  // resumes at the bytes written so far (up to max_retries times in a row).
  Status readArtifact(std::string const& job_id, std::string const& name,
                      std::function<Status(std::string const& chunk)> const& write) const;
};

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::~Client() = default;

Error Client::lastError() { return t_last_error; }

Result<std::unique_ptr<Client>> Client::connect(ClientOptions const& options) {
  if (options.server.empty()) return invalidArgument("server: empty (HOST:PORT)");
  if (options.chunk_bytes < (64u << 10) || options.chunk_bytes > (1u << 20))
    return invalidArgument("chunk_bytes: must be in 64 KiB..1 MiB");
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (options.tls || !options.tls_ca_pem.empty() || !options.tls_cert_pem.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = options.tls_ca_pem;
    ssl.pem_cert_chain = options.tls_cert_pem;
    ssl.pem_private_key = options.tls_key_pem;
    creds = grpc::SslCredentials(ssl);
  } else {
    creds = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(8 << 20);
  // Reconnect quickly after a server restart.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->channel = grpc::CreateCustomChannel(options.server, creds, args);
  impl->stub = v1::Sigparam::NewStub(impl->channel);
  impl->health = grpc::health::v1::Health::NewStub(impl->channel);
  return std::unique_ptr<Client>(new Client(std::move(impl)));
}

Result<std::pair<uint64_t, bool>> Client::queryUpload(std::string const& sha256) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::QueryUploadRequest req;
  req.set_sha256(sha256);
  v1::QueryUploadResponse resp;
  auto st = impl_->stub->QueryUpload(&ctx, req, &resp);
  if (!st.ok()) return fromGrpc(st);
  return std::make_pair(resp.received_bytes(), resp.complete());
}

Result<UploadResult> Client::upload(std::string const& bytes) {
  if (bytes.empty()) return invalidArgument("upload: empty blob");
  std::string sha = wire::sha256Hex(bytes);
  grpc::Status last;
  for (int attempt = 0; attempt <= impl_->options.max_retries; ++attempt) {
    if (attempt > 0) impl_->backoff(attempt - 1);
    auto q = queryUpload(sha);
    uint64_t offset = 0;
    if (q) {
      if (q->second) return UploadResult{sha, bytes.size(), true, q->first};
      offset = std::min<uint64_t>(q->first, bytes.size());
    } else if (q.status().code() == StatusCode::kUnavailable &&
               q.status().message().find("draining") == std::string::npos) {
      continue;  // connection trouble: retry
    } else {
      return q.status();
    }
    grpc::ClientContext ctx;
    impl_->prepare(ctx);
    v1::UploadBlobResponse resp;
    auto writer = impl_->stub->UploadBlob(&ctx, &resp);
    v1::UploadBlobRequest msg;
    msg.mutable_header()->set_size(bytes.size());
    msg.mutable_header()->set_sha256(sha);
    msg.mutable_header()->set_offset(offset);
    bool ok = writer->Write(msg);
    for (uint64_t pos = offset; ok && pos < bytes.size(); pos += impl_->options.chunk_bytes) {
      msg.Clear();
      msg.set_chunk(bytes.substr(pos, impl_->options.chunk_bytes));
      ok = writer->Write(msg);
    }
    if (ok) writer->WritesDone();
    last = writer->Finish();
    if (last.ok()) return UploadResult{resp.blob_id(), resp.size(), resp.already_present(), offset};
    if (last.error_code() == grpc::StatusCode::FAILED_PRECONDITION) continue;  // offset moved: re-query
    if (!retryable(last.error_code())) return fromGrpc(last);
  }
  return fromGrpc(last);
}

Result<SubmitResult> Client::submit(SubmitRequest const& request) {
  v1::SubmitJobRequest req;
  req.set_request_id(request.request_id.empty() ? randomRequestId() : request.request_id);
  req.set_mesh_blob_id(request.mesh_blob_id);
  req.set_mesh_name(request.mesh_name);
  req.set_signal_blob_id(request.signal_blob_id);
  if (!request.signal_blob_id.empty()) req.set_signal_name(request.signal_name);
  toProto(request.options, req.mutable_options());
  grpc::Status st;
  // SubmitJob is idempotent on request_id, so a call whose answer was lost can be repeated.
  for (int attempt = 0; attempt <= impl_->options.max_retries; ++attempt) {
    if (attempt > 0) impl_->backoff(attempt - 1);
    grpc::ClientContext ctx;
    impl_->prepare(ctx);
    v1::SubmitJobResponse resp;
    st = impl_->stub->SubmitJob(&ctx, req, &resp);
    if (st.ok()) return SubmitResult{fromProto(resp.job()), resp.deduplicated()};
    // UNAVAILABLE from a draining server is final; a connection failure has no "draining" text.
    bool transport = st.error_code() == grpc::StatusCode::UNAVAILABLE &&
                     st.error_message().find("draining") == std::string::npos;
    if (!transport) break;
  }
  return fromGrpc(st);
}

Result<JobInfo> Client::getJob(std::string const& job_id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::GetJobRequest req;
  req.set_job_id(job_id);
  v1::Job resp;
  auto st = impl_->stub->GetJob(&ctx, req, &resp);
  if (!st.ok()) return fromGrpc(st);
  return fromProto(resp);
}

Result<JobPage> Client::listJobs(int page_size, std::string const& page_token) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ListJobsRequest req;
  req.set_page_size(page_size);
  req.set_page_token(page_token);
  v1::ListJobsResponse resp;
  auto st = impl_->stub->ListJobs(&ctx, req, &resp);
  if (!st.ok()) return fromGrpc(st);
  JobPage page;
  for (auto const& j : resp.jobs()) page.jobs.push_back(fromProto(j));
  page.next_page_token = resp.next_page_token();
  return page;
}

Result<JobInfo> Client::watch(std::string const& job_id, WatchCallback const& callback) {
  JobInfo last;
  bool have = false;
  int failures = 0;
  grpc::Status st;
  while (failures <= impl_->options.max_retries) {
    grpc::ClientContext ctx;
    impl_->prepare(ctx, /*deadline=*/false);
    v1::WatchJobRequest req;
    req.set_job_id(job_id);
    auto reader = impl_->stub->WatchJob(&ctx, req);
    v1::WatchJobResponse msg;
    bool got_any = false;
    while (reader->Read(&msg)) {
      got_any = true;
      failures = 0;
      last = fromProto(msg.job());
      have = true;
      if (callback && !callback(last, msg.heartbeat())) {
        ctx.TryCancel();
        reader->Finish();
        return last;
      }
      if (isTerminal(last.state)) break;
    }
    if (have && isTerminal(last.state)) {
      ctx.TryCancel();
      reader->Finish();
      return last;
    }
    st = reader->Finish();
    if (st.ok() && got_any) continue;  // ended without a terminal state: reconnect
    if (!st.ok() && !retryable(st.error_code())) return fromGrpc(st);
    impl_->backoff(failures);
    ++failures;
  }
  return fromGrpc(st.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "watch: gave up reconnecting") : st);
}

Result<JobInfo> Client::cancel(std::string const& job_id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::CancelJobRequest req;
  req.set_job_id(job_id);
  v1::Job resp;
  auto st = impl_->stub->CancelJob(&ctx, req, &resp);
  if (!st.ok()) return fromGrpc(st);
  return fromProto(resp);
}

Status Client::Impl::readArtifact(
    std::string const& job_id, std::string const& name,
    std::function<Status(std::string const& chunk)> const& write) const {
  uint64_t written = 0;
  uint64_t total = UINT64_MAX;
  int failures = 0;
  grpc::Status st;
  while (failures <= options.max_retries) {
    grpc::ClientContext ctx;
    prepare(ctx);
    v1::ReadArtifactRequest req;
    req.set_job_id(job_id);
    req.set_name(name);
    req.set_offset(written);
    req.set_chunk_size(1 << 20);
    auto reader = stub->ReadArtifact(&ctx, req);
    v1::ArtifactChunk chunk;
    while (reader->Read(&chunk)) {
      Status took = chunk.offset() == written
                        ? write(chunk.data())
                        : internalError("fetch: chunk at offset " + std::to_string(chunk.offset()) +
                                        ", expected " + std::to_string(written));
      if (!took) {
        ctx.TryCancel();
        reader->Finish();
        return took;
      }
      total = chunk.total_size();
      written += chunk.data().size();
      failures = 0;
    }
    st = reader->Finish();
    if (st.ok() && written == total) return Status::ok();
    if (!st.ok() && !retryable(st.error_code())) return fromGrpc(st);
    backoff(failures);
    ++failures;
  }
  return fromGrpc(st.ok() ? grpc::Status(grpc::StatusCode::DATA_LOSS, "fetch: incomplete") : st);
}

Result<std::string> Client::fetch(std::string const& job_id, std::string const& name) {
  std::string out;
  Status st = impl_->readArtifact(job_id, name, [&](std::string const& chunk) {
    out += chunk;
    return Status::ok();
  });
  if (!st) return st;
  return out;
}

Status Client::fetchToFile(std::string const& job_id, std::string const& name,
                           std::string const& path) {
  std::string tmp = path + ".part";
  std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
  if (!f) return internalError("cannot write " + tmp);
  Status st = impl_->readArtifact(job_id, name, [&](std::string const& chunk) {
    f.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    return f ? Status::ok() : internalError("write error on " + tmp);
  });
  f.close();
  if (st && !f) st = internalError("write error on " + tmp);
  if (!st) {
    std::remove(tmp.c_str());
    return st;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return internalError("cannot rename " + tmp + " to " + path);
  return Status::ok();
}

Result<bool> Client::healthServing(std::string const& service) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  auto st = impl_->health->Check(&ctx, req, &resp);
  if (!st.ok()) return fromGrpc(st);
  return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

namespace {

// Upload, submit and watch of a bake: the SUCCEEDED job, or the error of the step that failed
// (noted in `failure`).
// The bytes of an input as a server takes them: with a folder (BakeInputs::mesh_dir, signal_dir),
// a glTF packed with the files it names into one self-contained GLB; OFF / OBJ / PLY as they are.
Result<std::string> selfContained(std::string const& bytes, std::string const& name, std::string const& dir) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (dir.empty() || ext == ".off" || ext == ".obj" || ext == ".ply") return bytes;
  return packGltf(bytes, dir, name);
}

}  // namespace

Result<std::string> packMeshFile(std::string const& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFound(path + ": cannot read");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return notFound(path + ": read failed");
  std::filesystem::path const dir = std::filesystem::path(path).parent_path();
  return selfContained(bytes, std::filesystem::path(path).filename().string(), dir.empty() ? "." : dir.string());
}

namespace {

Result<JobInfo> runBake(Client& c, BakeInputs const& inputs, BakeOptions const& options,
                        BakeEvents const& events, BakeFailure& failure) {
  failure.step = BakeStep::kUploadMesh;
  auto mesh_bytes = selfContained(inputs.mesh_bytes, inputs.mesh_name, inputs.mesh_dir);
  if (!mesh_bytes) return mesh_bytes.status();
  auto mesh = c.upload(*mesh_bytes);
  if (!mesh) return mesh.status();
  SubmitRequest req;
  req.mesh_blob_id = mesh->blob_id;
  req.mesh_name = inputs.mesh_name.empty() ? "mesh.glb" : inputs.mesh_name;
  if (!inputs.signal_bytes.empty()) {
    failure.step = BakeStep::kUploadSignal;
    auto signal_bytes = selfContained(inputs.signal_bytes, inputs.signal_name, inputs.signal_dir);
    if (!signal_bytes) return signal_bytes.status();
    auto sig = c.upload(*signal_bytes);
    if (!sig) return sig.status();
    req.signal_blob_id = sig->blob_id;
    req.signal_name = inputs.signal_name.empty() ? "signal.glb" : inputs.signal_name;
  }
  req.options = options;
  failure.step = BakeStep::kSubmit;
  auto sub = c.submit(req);
  if (!sub) return sub.status();
  std::string const id = sub->job.id;
  failure.job = sub->job;
  if (events.submitted) events.submitted(id);
  failure.step = BakeStep::kWatch;
  bool cancel_sent = false;
  auto fin = c.watch(id, [&](JobInfo const& j, bool heartbeat) {
    failure.job = j;
    if (events.job && !events.job(j, heartbeat) && !cancel_sent) {
      cancel_sent = true;
      (void)c.cancel(id);  // the watch sees the outcome (CANCELLED, or the job ended first)
    }
    return true;
  });
  if (!fin) return fin.status();
  failure.job = *fin;
  failure.step = BakeStep::kJob;
  if (fin->state == JobState::kCancelled) return cancelled("job " + id + " cancelled: " + fin->error_message);
  if (fin->state != JobState::kSucceeded)
    return Status(codeFromName(fin->error_code), "job " + id + " " + jobStateName(fin->state) + ": " +
                                                     fin->error_message);
  return fin;
}

// An artifact name the server listed is used as a file name: it must be one.
Status checkArtifactName(std::string const& name) {
  if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
      name.find('\\') != std::string::npos)
    return internalError("the server listed an artifact named '" + name + "', not a file name");
  return Status::ok();
}

}  // namespace

Result<BakeOutputs> Client::bake(BakeInputs const& inputs, BakeOptions const& options,
                                 ProgressCallback const& progress, std::string* job_id) {
  BakeEvents events;
  if (job_id) events.submitted = [job_id](std::string const& id) { *job_id = id; };
  bool stopped = false;  // the progress callback asked to cancel: it is not called again
  if (progress)
    events.job = [&](JobInfo const& j, bool) {
      if (!stopped && j.state == JobState::kRunning && !progress(j.progress)) stopped = true;
      return !stopped;
    };
  BakeFailure failure;
  auto fin = runBake(*this, inputs, options, events, failure);
  if (!fin) return fin.status();
  BakeOutputs out;
  for (ArtifactInfo const& a : fin->artifacts) {
    auto bytes = fetch(fin->id, a.name);
    if (!bytes) return bytes.status();
    out.add(a.name, std::move(*bytes));
  }
  return out;
}

Result<JobInfo> Client::bakeToDirectory(BakeInputs const& inputs, BakeOptions const& options,
                                        std::string const& out_dir, BakeEvents const& events,
                                        BakeFailure* failure) {
  BakeFailure local;
  BakeFailure& f = failure ? *failure : local;
  auto fin = runBake(*this, inputs, options, events, f);
  if (!fin) return fin.status();
  f.step = BakeStep::kFetch;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return internalError("cannot create " + out_dir + ": " + ec.message());
  for (ArtifactInfo const& a : fin->artifacts) {
    f.artifact = a.name;
    if (Status st = checkArtifactName(a.name); !st) return st;
    if (Status st =
            fetchToFile(fin->id, a.name, (std::filesystem::path(out_dir) / a.name).string());
        !st)
      return st;
  }
  f.artifact.clear();
  return fin;
}

}  // namespace sigparam::client
