// Test helper: a connection to sigparam-server through the generated gRPC stubs (not the SDK), so
// that tests can send what the SDK never would (a header without its bytes, a malformed stream).
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "sigparam/v1/sigparam.grpc.pb.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::test {

namespace v1 = sigparam::v1;

struct Conn {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Sigparam::Stub> stub;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;
  std::string token;
  explicit Conn(std::string const& addr, std::string tok = "",
                std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials())
      : token(std::move(tok)) {
    channel = grpc::CreateChannel(addr, creds);
    stub = v1::Sigparam::NewStub(channel);
    health = grpc::health::v1::Health::NewStub(channel);
  }
  void prep(grpc::ClientContext& ctx) const {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  }
  // Sends header + chunks (each given explicitly); returns the status.
  grpc::Status uploadRaw(uint64_t size, std::string const& sha, uint64_t offset,
                         std::vector<std::string> const& chunks, v1::UploadBlobResponse* resp) {
    grpc::ClientContext ctx;
    prep(ctx);
    auto w = stub->UploadBlob(&ctx, resp);
    v1::UploadBlobRequest m;
    m.mutable_header()->set_size(size);
    m.mutable_header()->set_sha256(sha);
    m.mutable_header()->set_offset(offset);
    bool ok = w->Write(m);
    for (auto const& c : chunks) {
      if (!ok) break;
      m.Clear();
      m.set_chunk(c);
      ok = w->Write(m);
    }
    w->WritesDone();
    return w->Finish();
  }
  grpc::Status upload(std::string const& bytes, std::string* blob_id) {
    std::vector<std::string> chunks;
    for (size_t p = 0; p < bytes.size(); p += 1 << 20) chunks.push_back(bytes.substr(p, 1 << 20));
    v1::UploadBlobResponse r;
    auto st = uploadRaw(bytes.size(), wire::sha256Hex(bytes), 0, chunks, &r);
    if (blob_id) *blob_id = r.blob_id();
    return st;
  }
  // One unary RPC with this connection's token and deadline.
  template <class Req, class Resp, class Method>
  grpc::Status call(Method method, Req const& req, Resp* resp) {
    grpc::ClientContext ctx;
    prep(ctx);
    return ((*stub).*method)(&ctx, req, resp);
  }
  grpc::Status submit(v1::SubmitJobRequest const& req, v1::SubmitJobResponse* resp) {
    return call(&v1::Sigparam::Stub::SubmitJob, req, resp);
  }
  grpc::Status getJob(std::string const& id, v1::Job* job) {
    v1::GetJobRequest r;
    r.set_job_id(id);
    return call(&v1::Sigparam::Stub::GetJob, r, job);
  }
  grpc::Status cancel(std::string const& id, v1::Job* job) {
    v1::CancelJobRequest r;
    r.set_job_id(id);
    return call(&v1::Sigparam::Stub::CancelJob, r, job);
  }
  grpc::Status list(v1::ListJobsResponse* resp, int page_size = 1000) {
    v1::ListJobsRequest r;
    r.set_page_size(page_size);
    return call(&v1::Sigparam::Stub::ListJobs, r, resp);
  }
  grpc::Status query(std::string const& sha, v1::QueryUploadResponse* resp) {
    v1::QueryUploadRequest r;
    r.set_sha256(sha);
    return call(&v1::Sigparam::Stub::QueryUpload, r, resp);
  }
  // The stream's status after its first message (or at once); `first` gets that message.
  grpc::Status watchFirst(std::string const& id, v1::WatchJobResponse* first) {
    grpc::ClientContext ctx;
    prep(ctx);
    v1::WatchJobRequest r;
    r.set_job_id(id);
    auto rd = stub->WatchJob(&ctx, r);
    if (rd->Read(first)) {
      ctx.TryCancel();
      rd->Finish();
      return grpc::Status::OK;
    }
    return rd->Finish();
  }
  grpc::Status readArtifact(std::string const& id, std::string const& name, std::string* data) {
    grpc::ClientContext ctx;
    prep(ctx);
    v1::ReadArtifactRequest r;
    r.set_job_id(id);
    r.set_name(name);
    auto rd = stub->ReadArtifact(&ctx, r);
    v1::ArtifactChunk ch;
    while (rd->Read(&ch)) data->append(ch.data());
    return rd->Finish();
  }
  bool serving(std::string const& service = "") {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    auto st = health->Check(&ctx, req, &resp);
    return st.ok() && resp.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  }
  // Polls GetJob until a terminal state (bounded).
  v1::Job waitDone(std::string const& id, double seconds = 60) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    v1::Job j;
    while (std::chrono::steady_clock::now() < deadline) {
      j.Clear();
      if (getJob(id, &j).ok() && j.state() >= v1::JOB_STATE_SUCCEEDED) return j;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return j;
  }
};

}  // namespace sigparam::test
