// The gRPC callback service: each handler authenticates (cheap, on the gRPC thread), then posts
// the conversion and the call into the service to the IoPool and finishes from there, so that no
// gRPC thread waits for a store, a disk or a database. No business logic lives here.
#pragma once

#include <grpcpp/grpcpp.h>

#include "auth.h"
#include "io_pool.h"
#include "job_service.h"
#include "sigparam/v1/sigparam.grpc.pb.h"
#include "uploads.h"
#include "watch_hub.h"

namespace sigparam::server {

// The one mapping of sigparam::StatusCode to grpc::StatusCode.
grpc::StatusCode toGrpcCode(StatusCode code);
grpc::Status toGrpcStatus(Status const& status);
char const* grpcCodeName(grpc::StatusCode code);

class RpcService final : public sigparam::v1::Sigparam::CallbackService {
 public:
  RpcService(JobService& jobs, Uploads& uploads, WatchHub& hub, IoPool& pool, Auth auth)
      : jobs_(jobs), uploads_(uploads), hub_(hub), pool_(pool), auth_(std::move(auth)) {}

  grpc::ServerReadReactor<v1::UploadBlobRequest>* UploadBlob(grpc::CallbackServerContext* ctx,
                                                             v1::UploadBlobResponse* resp) override;
  grpc::ServerUnaryReactor* QueryUpload(grpc::CallbackServerContext* ctx, v1::QueryUploadRequest const* req,
                                        v1::QueryUploadResponse* resp) override;
  grpc::ServerUnaryReactor* SubmitJob(grpc::CallbackServerContext* ctx, v1::SubmitJobRequest const* req,
                                      v1::SubmitJobResponse* resp) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* ctx, v1::GetJobRequest const* req,
                                   v1::Job* resp) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* ctx, v1::ListJobsRequest const* req,
                                     v1::ListJobsResponse* resp) override;
  grpc::ServerWriteReactor<v1::WatchJobResponse>* WatchJob(grpc::CallbackServerContext* ctx,
                                                           v1::WatchJobRequest const* req) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* ctx, v1::CancelJobRequest const* req,
                                      v1::Job* resp) override;
  grpc::ServerWriteReactor<v1::ArtifactChunk>* ReadArtifact(grpc::CallbackServerContext* ctx,
                                                            v1::ReadArtifactRequest const* req) override;

 private:
  // The caller, or the UNAUTHENTICATED / PERMISSION_DENIED status.
  Result<Caller> authenticate(grpc::CallbackServerContext* ctx);
  // Authenticates, then runs work(caller) on the pool and finishes the RPC with its status.
  template <class Work>
  grpc::ServerUnaryReactor* unary(grpc::CallbackServerContext* ctx, Work work);

  JobService& jobs_;
  Uploads& uploads_;
  WatchHub& hub_;
  IoPool& pool_;
  Auth auth_;
};

}  // namespace sigparam::server
