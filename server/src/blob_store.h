// Content-addressed blob directory: <root>/blobs/<first two hex>/<sha256>. Uploads in progress live in
// <root>/uploads/<sha256>.part (kept across a broken stream and a restart, so uploads resume); a blob
// becomes visible only after its bytes are fsynced and its SHA-256 verified, by an atomic rename, so a
// crash never leaves a torn blob.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "sigparam/util/status.h"

namespace sigparam::server {

class BlobStore {
 public:
  // Creates the directories if needed.
  static Result<std::unique_ptr<BlobStore>> open(std::string root);

  bool has(std::string const& sha256) const;
  // Size of an existing blob, NOT_FOUND otherwise.
  Result<uint64_t> size(std::string const& sha256) const;
  Result<std::string> read(std::string const& sha256) const;
  // Reads up to max_bytes starting at offset (fewer at the end).
  Result<std::string> readRange(std::string const& sha256, uint64_t offset, uint64_t max_bytes) const;
  // Stores bytes (temp file, fsync, rename); returns the sha256. Idempotent.
  Result<std::string> put(std::string const& bytes);
  // Bytes of a partial upload held so far (0 if none).
  uint64_t partialSize(std::string const& sha256) const;

  // One upload stream. Exclusive per sha256 while open: a second concurrent stream of the same blob
  // writes to a private file (it cannot resume, but both succeed).
  class Upload {
   public:
    ~Upload();
    Status append(std::string const& data);
    uint64_t received() const { return received_; }
    // Verifies size and hash, fsyncs and publishes the blob.
    Status finish();

   private:
    friend class BlobStore;
    Upload() = default;
    BlobStore* store_ = nullptr;
    std::string sha256_;
    std::string path_;
    uint64_t declared_ = 0;
    uint64_t received_ = 0;
    int fd_ = -1;
    bool exclusive_ = false;  // owns <sha>.part (resumable)
    bool done_ = false;
  };
  // Starts (offset 0) or resumes (offset = partialSize) an upload of `size` bytes.
  // FAILED_PRECONDITION if offset is not what the server holds.
  Result<std::unique_ptr<Upload>> beginUpload(std::string const& sha256, uint64_t size, uint64_t offset);

  std::string const& root() const { return root_; }
  std::string blobPath(std::string const& sha256) const;

 private:
  explicit BlobStore(std::string root) : root_(std::move(root)) {}
  Status publish(std::string const& tmp_path, std::string const& sha256);
  std::string root_;
  mutable std::mutex mu_;
  std::set<std::string> active_uploads_;
  uint64_t tmp_counter_ = 0;
};

}  // namespace sigparam::server
