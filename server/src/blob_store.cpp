#include "blob_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>

#include "sigparam/wire/sha256.h"

namespace sigparam::server {
namespace fs = std::filesystem;

namespace {

std::string errnoText() { return std::strerror(errno); }

Status writeAll(int fd, char const* data, size_t n) {
  while (n > 0) {
    ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return internalError("write failed: " + errnoText());
    }
    data += w;
    n -= static_cast<size_t>(w);
  }
  return Status::ok();
}

void fsyncDir(std::string const& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

Result<std::unique_ptr<BlobStore>> BlobStore::open(std::string root) {
  std::error_code ec;
  for (char const* sub : {"blobs", "uploads", "tmp"}) {
    fs::create_directories(fs::path(root) / sub, ec);
    if (ec) return internalError("cannot create " + (fs::path(root) / sub).string() + ": " + ec.message());
  }
  // Private temp files of a previous process are garbage (partial uploads are kept: they resume).
  for (auto const& e : fs::directory_iterator(fs::path(root) / "tmp", ec)) fs::remove(e.path(), ec);
  return std::unique_ptr<BlobStore>(new BlobStore(std::move(root)));
}

std::string BlobStore::blobPath(std::string const& sha) const {
  return root_ + "/blobs/" + sha.substr(0, 2) + "/" + sha;
}

bool BlobStore::has(std::string const& sha) const {
  if (!wire::isSha256Hex(sha)) return false;
  struct stat st;
  return ::stat(blobPath(sha).c_str(), &st) == 0;
}

Result<uint64_t> BlobStore::size(std::string const& sha) const {
  if (!wire::isSha256Hex(sha))
    return invalidArgument("blob id: not a lowercase hex SHA-256: '" + sha + "'");
  struct stat st;
  if (::stat(blobPath(sha).c_str(), &st) != 0) return notFound("blob " + sha + " not found");
  return static_cast<uint64_t>(st.st_size);
}

Result<std::string> BlobStore::readRange(std::string const& sha, uint64_t offset,
                                         uint64_t max_bytes) const {
  auto sz = size(sha);
  if (!sz) return sz.status();
  if (offset > *sz) return invalidArgument("offset: " + std::to_string(offset) + " is past the end (" +
                                           std::to_string(*sz) + " bytes)");
  uint64_t n = std::min<uint64_t>(max_bytes, *sz - offset);
  std::string out(n, '\0');
  int fd = ::open(blobPath(sha).c_str(), O_RDONLY);
  if (fd < 0) return internalError("cannot open blob " + sha + ": " + errnoText());
  uint64_t done = 0;
  while (done < n) {
    ssize_t r = ::pread(fd, out.data() + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      ::close(fd);
      return internalError("read error on blob " + sha);
    }
    done += static_cast<uint64_t>(r);
  }
  ::close(fd);
  return out;
}

Result<std::string> BlobStore::read(std::string const& sha) const {
  return readRange(sha, 0, UINT64_MAX);
}

Status BlobStore::publish(std::string const& tmp_path, std::string const& sha) {
  std::string dir = root_ + "/blobs/" + sha.substr(0, 2);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return internalError("cannot create " + dir + ": " + ec.message());
  if (::rename(tmp_path.c_str(), blobPath(sha).c_str()) != 0)
    return internalError("rename failed: " + errnoText());
  fsyncDir(dir);
  return Status::ok();
}

Result<std::string> BlobStore::put(std::string const& bytes) {
  std::string sha = wire::sha256Hex(bytes);
  if (has(sha)) return sha;
  std::string tmp;
  {
    std::lock_guard lock(mu_);
    tmp = root_ + "/tmp/put-" + std::to_string(::getpid()) + "-" + std::to_string(tmp_counter_++);
  }
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return internalError("cannot create " + tmp + ": " + errnoText());
  Status st = writeAll(fd, bytes.data(), bytes.size());
  if (st && ::fsync(fd) != 0) st = internalError("fsync failed: " + errnoText());
  ::close(fd);
  if (st) st = publish(tmp, sha);
  if (!st) {
    ::unlink(tmp.c_str());
    return st;
  }
  return sha;
}

uint64_t BlobStore::partialSize(std::string const& sha) const {
  if (!wire::isSha256Hex(sha)) return 0;
  struct stat st;
  if (::stat((root_ + "/uploads/" + sha + ".part").c_str(), &st) != 0) return 0;
  return static_cast<uint64_t>(st.st_size);
}

Result<std::unique_ptr<BlobStore::Upload>> BlobStore::beginUpload(std::string const& sha, uint64_t size,
                                                                  uint64_t offset) {
  std::unique_ptr<Upload> up(new Upload());
  up->store_ = this;
  up->sha256_ = sha;
  up->declared_ = size;
  {
    std::lock_guard lock(mu_);
    if (!active_uploads_.count(sha)) {
      active_uploads_.insert(sha);
      up->exclusive_ = true;
      up->path_ = root_ + "/uploads/" + sha + ".part";
    } else {
      up->path_ = root_ + "/tmp/up-" + sha.substr(0, 16) + "-" + std::to_string(tmp_counter_++);
    }
  }
  uint64_t held = up->exclusive_ ? partialSize(sha) : 0;
  if (offset > held || (!up->exclusive_ && offset != 0)) {
    return Status(StatusCode::kFailedPrecondition,
                  "header.offset: " + std::to_string(offset) + " but the server holds " +
                      std::to_string(held) + " bytes of this upload (ask QueryUpload)");
  }
  if (offset > size)
    return invalidArgument("header.offset: " + std::to_string(offset) + " exceeds header.size " +
                           std::to_string(size));
  up->fd_ = ::open(up->path_.c_str(), O_WRONLY | O_CREAT, 0644);
  if (up->fd_ < 0) return internalError("cannot open " + up->path_ + ": " + errnoText());
  // Resuming at a smaller offset than held drops the tail.
  if (::ftruncate(up->fd_, static_cast<off_t>(offset)) != 0 ||
      ::lseek(up->fd_, static_cast<off_t>(offset), SEEK_SET) < 0)
    return internalError("cannot position " + up->path_ + ": " + errnoText());
  up->received_ = offset;
  return up;
}

BlobStore::Upload::~Upload() {
  if (fd_ >= 0) {
    ::fdatasync(fd_);  // keep what arrived so the client can resume
    ::close(fd_);
  }
  if (!exclusive_ && !done_) ::unlink(path_.c_str());
  if (exclusive_) {
    std::lock_guard lock(store_->mu_);
    store_->active_uploads_.erase(sha256_);
  }
}

Status BlobStore::Upload::append(std::string const& data) {
  if (done_) return Status(StatusCode::kFailedPrecondition, "upload already finished");
  if (received_ + data.size() > declared_)
    return invalidArgument("chunk: upload exceeds its declared header.size of " +
                           std::to_string(declared_) + " bytes");
  Status st = writeAll(fd_, data.data(), data.size());
  if (st) received_ += data.size();
  return st;
}

Status BlobStore::Upload::finish() {
  if (received_ != declared_)
    return invalidArgument("chunk: stream ended after " + std::to_string(received_) +
                           " bytes but header.size declared " + std::to_string(declared_));
  if (::fsync(fd_) != 0) return internalError("fsync failed: " + errnoText());
  ::close(fd_);
  fd_ = -1;
  auto h = wire::sha256HexOfFile(path_);
  if (!h) return h.status();
  if (*h != sha256_) {
    ::unlink(path_.c_str());
    done_ = true;
    return invalidArgument("header.sha256: the received bytes hash to " + *h + ", not " + sha256_);
  }
  Status st = store_->publish(path_, sha256_);
  if (st) done_ = true;
  return st;
}

}  // namespace sigparam::server
