// BlobStore: content-addressed bytes (uploads and artifacts) with ownership per identity. A blob is
// visible to the identities that uploaded it (or whose job produced it) and to admins only: for
// any other identity it does not exist, so a hash another tenant holds is never reported present
// and never readable, and uploading the same bytes costs that identity the whole upload (the bytes
// are then stored once). Uploads in progress are per identity too and resume at the offset
// QueryUpload reports; a blob becomes visible only after its SHA-256 was verified and its bytes are
// durable.
//
// The bytes live in a BlobBytes backend: a directory (blob_store.cpp: <root>/blobs/<aa>/<sha256>,
// the single-node layout beside jobs.sqlite) or PostgreSQL (postgres_store.cpp: 1 MiB chunks in
// the farm's database, so every replica reads every blob).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "job_store.h"
#include "sql.h"
#include "sigparam/util/status.h"

namespace sigparam::server {

// One upload stream: append chunks, then finish (verifies size and SHA-256, publishes the blob
// for its owner). Destroying it without finish keeps what arrived for a resume.
class BlobUpload {
 public:
  virtual ~BlobUpload() = default;
  virtual Status append(std::string const& data) = 0;
  virtual uint64_t received() const = 0;
  virtual Status finish() = 0;
};

struct BlobsCollected {
  int blobs = 0;       // blobs whose bytes were deleted
  int uploads = 0;     // partial uploads deleted
  uint64_t bytes = 0;  // bytes freed
};

class BlobStore {
 public:
  virtual ~BlobStore() = default;
  // The blob's size when `caller` holds it (an admin: when it exists), else nullopt.
  virtual Result<std::optional<uint64_t>> size(std::string const& sha256, Caller const& caller) = 0;
  // Up to max_bytes from offset (fewer at the end). The caller has checked visibility.
  virtual Result<std::string> read(std::string const& sha256, uint64_t offset, uint64_t max_bytes) = 0;
  // Stores bytes for `owner` (an artifact); returns the sha256. Idempotent.
  virtual Result<std::string> put(std::string const& owner, std::string const& bytes) = 0;
  // Bytes of owner's partial upload of sha256 held so far (0 if none).
  virtual Result<uint64_t> partialSize(std::string const& owner, std::string const& sha256) = 0;
  // Starts (offset 0) or resumes (offset = partialSize) owner's upload of `size` bytes.
  // FAILED_PRECONDITION if offset is not what the store holds.
  virtual Result<std::unique_ptr<BlobUpload>> beginUpload(std::string const& owner, std::string const& sha256,
                                                          uint64_t size, uint64_t offset) = 0;
  // Deletes what nobody needs any more: an identity's hold on a blob that none of its jobs uses and
  // that it last used more than retention_seconds ago, a blob nobody holds or uses, and partial
  // uploads idle for that long.
  virtual Result<BlobsCollected> collectBlobs(double retention_seconds) = 0;
};

// Where a BlobStore keeps the bytes; the ownership and the index of blobs are the store's (in its
// database). Uploads are staged by (owner key, sha256), the owner key being a file-name-safe digest
// of the owner; publishing and removing run inside the store's write transaction, so that a blob's
// row and its bytes appear and disappear together.
class BlobBytes {
 public:
  virtual ~BlobBytes() = default;
  virtual std::string describe() const = 0;
  virtual Result<std::string> read(std::string const& sha256, uint64_t offset, uint64_t max_bytes) = 0;

  class Staging {
   public:
    virtual ~Staging() = default;
    virtual Status append(std::string const& data) = 0;
    virtual uint64_t received() const = 0;
    // Checks the SHA-256 of what arrived; INVALID_ARGUMENT (and the staged bytes dropped) on a
    // mismatch.
    virtual Status verify() = 0;
    // Makes the verified bytes those of sha256, or drops them when those exist already.
    virtual Status publish(sql::Tx& tx) = 0;
  };
  // Bytes of the resumable upload (owner_key, sha256) held so far; 0 if none.
  virtual Result<uint64_t> staged(std::string const& owner_key, std::string const& sha256) = 0;
  // Opens that upload at offset (dropping what lies beyond it). FAILED_PRECONDITION when offset is
  // more than what is staged, or another stream of the same upload moved it.
  virtual Result<std::unique_ptr<Staging>> stage(std::string const& owner_key, std::string const& sha256,
                                                 uint64_t offset) = 0;
  // Private staging of complete bytes (an artifact); not resumable.
  virtual Result<std::unique_ptr<Staging>> stageBytes(std::string const& sha256, std::string const& bytes) = 0;
  virtual Status remove(sql::Tx& tx, std::string const& sha256) = 0;
  // Deletes resumable uploads untouched for retention_seconds; returns (uploads, bytes).
  virtual Result<std::pair<int, uint64_t>> removeStale(double retention_seconds) = 0;
};

// The directory backend: <root>/blobs/<first two hex>/<sha256>, uploads in progress in
// <root>/uploads/<owner key>/<sha256>.part (fsynced, kept across a broken stream and a restart),
// private temporary files in <root>/tmp (emptied at open). A blob appears only by an atomic rename
// of fsynced, verified bytes, so a crash never leaves a torn blob.
Result<std::unique_ptr<BlobBytes>> openDirectoryBytes(std::string const& root);

}  // namespace sigparam::server
