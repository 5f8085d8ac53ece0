// The gRPC callback service: each handler authenticates, converts the request, forwards to the
// JobService and converts the answer. No business logic lives here.
#pragma once

#include <grpcpp/grpcpp.h>

#include "auth.h"
#include "job_service.h"
#include "sigparam/v1/sigparam.grpc.pb.h"

namespace sigparam::server {

// The one mapping of sigparam::StatusCode to grpc::StatusCode.
grpc::StatusCode toGrpcCode(StatusCode code);
grpc::Status toGrpcStatus(Status const& status);
char const* grpcCodeName(grpc::StatusCode code);

class RpcService final : public sigparam::v1::Sigparam::CallbackService {
 public:
  RpcService(JobService& jobs, TokenAuth auth) : jobs_(jobs), auth_(std::move(auth)) {}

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
  // OK with the client id, or the UNAUTHENTICATED / PERMISSION_DENIED status.
  grpc::Status authenticate(grpc::CallbackServerContext* ctx, std::string* client_id);
  grpc::ServerUnaryReactor* finishUnary(grpc::CallbackServerContext* ctx, grpc::Status const& st);

  JobService& jobs_;
  TokenAuth auth_;
};

}  // namespace sigparam::server
