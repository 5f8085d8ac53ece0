// The upload path: UploadBlob streams and QueryUpload for one caller, over the BlobStore (whose
// blobs and partial uploads belong to identities: another identity's blob is unknown here, and
// uploading the same bytes takes that identity the whole upload).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "blob_store.h"
#include "job_service.h"

namespace sigparam::server {

struct UploadHeaderParams {
  uint64_t size = 0;
  std::string sha256;
  uint64_t offset = 0;
};

struct UploadDone {
  std::string blob_id;
  uint64_t size = 0;
  bool already_present = false;
};

class Uploads {
 public:
  Uploads(ServiceConfig const& cfg, BlobStore& blobs, ServiceState& state) : cfg_(cfg), blobs_(blobs), state_(state) {}

  // One UploadBlob stream, driven by the RPC layer: begin, append*, finish.
  class Stream {
   public:
    Stream(Uploads& up, Caller caller) : up_(up), caller_(std::move(caller)) {}
    // The value is set when the caller holds the blob already (the stream is then done).
    Result<std::optional<UploadDone>> begin(UploadHeaderParams const& h);
    Status append(std::string const& chunk);
    Result<UploadDone> finish();
    bool begun() const { return begun_; }
    // Closes the upload (what arrived stays for a resume) and releases its claim on the blob, so a
    // resume sent right after this stream's status finds it. Idempotent.
    void release() { upload_.reset(); }

   private:
    Uploads& up_;
    Caller caller_;
    bool begun_ = false;
    bool short_chunk_seen_ = false;
    UploadHeaderParams header_;
    std::unique_ptr<BlobUpload> upload_;
  };

  struct State {
    uint64_t received_bytes = 0;
    bool complete = false;
  };
  // What the caller holds of sha256: 0 bytes and not complete for a blob only others hold.
  Result<State> query(std::string const& sha256, Caller const& caller);

  static constexpr uint64_t kMinChunk = 64 * 1024;
  static constexpr uint64_t kMaxChunk = 1024 * 1024;

 private:
  ServiceConfig const& cfg_;
  BlobStore& blobs_;
  ServiceState& state_;
};

}  // namespace sigparam::server
