#include "uploads.h"

#include <spdlog/spdlog.h>

#include "sigparam/wire/sha256.h"

namespace sigparam::server {

Result<std::optional<UploadDone>> Uploads::Stream::begin(UploadHeaderParams const& h) {
  if (up_.state_.draining)
    return Status(StatusCode::kUnavailable, "the server is draining; retry on another replica");
  if (!wire::isSha256Hex(h.sha256))
    return invalidArgument("header.sha256: must be 64 lowercase hex characters, got '" + h.sha256.substr(0, 80) + "'");
  if (h.size == 0) return invalidArgument("header.size: must be > 0");
  if (h.size > up_.cfg_.max_blob_bytes)
    return resourceExhausted("header.size: " + std::to_string(h.size) + " bytes exceeds the limit of " +
                             std::to_string(up_.cfg_.max_blob_bytes) + " (--max-blob-bytes)");
  header_ = h;
  begun_ = true;
  auto held = up_.blobs_.size(h.sha256, caller_);
  if (!held) return held.status();
  if (*held) {
    if (**held != h.size)
      return invalidArgument("header.size: blob " + h.sha256 + " exists with " + std::to_string(**held) + " bytes");
    return std::optional<UploadDone>(UploadDone{h.sha256, **held, true});
  }
  auto up = up_.blobs_.beginUpload(caller_.id, h.sha256, h.size, h.offset);
  if (!up) return up.status();
  upload_ = std::move(*up);
  return std::optional<UploadDone>();
}

Status Uploads::Stream::append(std::string const& chunk) {
  if (!upload_) return invalidArgument("chunk: the first message must be the header");
  if (chunk.empty()) return invalidArgument("chunk: empty chunk");
  if (chunk.size() > kMaxChunk)
    return invalidArgument("chunk: " + std::to_string(chunk.size()) + " bytes is over the 1 MiB maximum");
  // Only the final chunk may be shorter than 64 KiB.
  if (short_chunk_seen_) return invalidArgument("chunk: a chunk shorter than 64 KiB was followed by another chunk");
  if (chunk.size() < kMinChunk && upload_->received() + chunk.size() != header_.size) short_chunk_seen_ = true;
  return upload_->append(chunk);
}

Result<UploadDone> Uploads::Stream::finish() {
  if (!upload_) return invalidArgument("header: missing (the stream carried no header)");
  if (Status st = upload_->finish(); !st) return st;
  spdlog::info("blob {} stored for {} ({} bytes)", header_.sha256, caller_.id, header_.size);
  return UploadDone{header_.sha256, header_.size, false};
}

Result<Uploads::State> Uploads::query(std::string const& sha256, Caller const& caller) {
  if (!wire::isSha256Hex(sha256)) return invalidArgument("sha256: must be 64 lowercase hex characters");
  auto held = blobs_.size(sha256, caller);
  if (!held) return held.status();
  if (*held) return State{**held, true};
  auto part = blobs_.partialSize(caller.id, sha256);
  if (!part) return part.status();
  return State{*part, false};
}

}  // namespace sigparam::server
