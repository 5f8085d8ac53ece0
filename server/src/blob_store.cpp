// The directory backend of the blob store (blob_store.h): the single node's blob bytes.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>

#include "blob_store.h"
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

class DirectoryBytes final : public BlobBytes {
 public:
  explicit DirectoryBytes(std::string root) : root_(std::move(root)) {}

  std::string describe() const override { return root_; }

  Result<std::string> read(std::string const& sha, uint64_t offset, uint64_t max_bytes) override {
    struct stat st;
    if (::stat(blobPath(sha).c_str(), &st) != 0) return notFound("blob " + sha + " not found");
    uint64_t size = static_cast<uint64_t>(st.st_size);
    if (offset > size)
      return invalidArgument("offset: " + std::to_string(offset) + " is past the end (" +
                             std::to_string(size) + " bytes)");
    uint64_t n = std::min<uint64_t>(max_bytes, size - offset);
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

  Status remove(sql::Tx&, std::string const& sha) override {
    if (::unlink(blobPath(sha).c_str()) != 0 && errno != ENOENT)
      return internalError("cannot delete blob " + sha + ": " + errnoText());
    return Status::ok();
  }

  class FileStaging final : public Staging {
   public:
    FileStaging(DirectoryBytes& dir, std::string key, std::string sha)
        : dir_(dir), key_(std::move(key)), sha_(std::move(sha)) {}
    ~FileStaging() override {
      if (fd_ >= 0) {
        ::fdatasync(fd_);  // keep what arrived so the client can resume
        ::close(fd_);
      }
      if (!exclusive_ && !done_) ::unlink(path_.c_str());
      if (exclusive_) {
        std::lock_guard lock(dir_.mu_);
        dir_.active_.erase(key_ + "/" + sha_);
      }
    }
    Status append(std::string const& data) override {
      if (done_) return Status(StatusCode::kFailedPrecondition, "upload already finished");
      Status st = writeAll(fd_, data.data(), data.size());
      if (st) received_ += data.size();
      return st;
    }
    uint64_t received() const override { return received_; }
    Status verify() override {
      if (::fsync(fd_) != 0) return internalError("fsync failed: " + errnoText());
      ::close(fd_);
      fd_ = -1;
      auto h = wire::sha256HexOfFile(path_);
      if (!h) return h.status();
      if (*h != sha_) {
        ::unlink(path_.c_str());
        done_ = true;
        return invalidArgument("header.sha256: the received bytes hash to " + *h + ", not " + sha_);
      }
      return Status::ok();
    }
    Status publish(sql::Tx&) override {
      done_ = true;
      if (dir_.exists(sha_)) {  // the same bytes, published before
        ::unlink(path_.c_str());
        return Status::ok();
      }
      return dir_.publish(path_, sha_);
    }

   private:
    friend class DirectoryBytes;
    DirectoryBytes& dir_;
    std::string key_, sha_, path_;
    uint64_t received_ = 0;
    int fd_ = -1;
    bool exclusive_ = false;  // owns <key>/<sha>.part (resumable)
    bool done_ = false;
  };

  Result<uint64_t> staged(std::string const& key, std::string const& sha) override {
    struct stat st;
    if (::stat(partPath(key, sha).c_str(), &st) != 0) return uint64_t{0};
    return static_cast<uint64_t>(st.st_size);
  }

  // Exclusive per (owner key, sha256) while open: a second concurrent stream of the same upload
  // writes to a private file (it cannot resume, but both succeed).
  Result<std::unique_ptr<Staging>> stage(std::string const& key, std::string const& sha,
                                         uint64_t offset) override {
    auto up = std::make_unique<FileStaging>(*this, key, sha);
    {
      std::lock_guard lock(mu_);
      up->exclusive_ = active_.insert(key + "/" + sha).second;
    }
    if (up->exclusive_) {
      std::error_code ec;
      fs::create_directories(root_ + "/uploads/" + key, ec);
      if (ec) return internalError("cannot create " + root_ + "/uploads/" + key + ": " + ec.message());
      up->path_ = partPath(key, sha);
    } else {
      up->path_ = tmpPath("up-" + sha.substr(0, 16));
    }
    auto held = up->exclusive_ ? staged(key, sha) : Result<uint64_t>(uint64_t{0});
    if (!held) return held.status();
    if (offset > *held || (!up->exclusive_ && offset != 0))
      return Status(StatusCode::kFailedPrecondition,
                    "header.offset: " + std::to_string(offset) + " but the server holds " +
                        std::to_string(*held) + " bytes of this upload (ask QueryUpload)");
    up->fd_ = ::open(up->path_.c_str(), O_WRONLY | O_CREAT, 0644);
    if (up->fd_ < 0) return internalError("cannot open " + up->path_ + ": " + errnoText());
    // Resuming at a smaller offset than held drops the tail.
    if (::ftruncate(up->fd_, static_cast<off_t>(offset)) != 0 ||
        ::lseek(up->fd_, static_cast<off_t>(offset), SEEK_SET) < 0)
      return internalError("cannot position " + up->path_ + ": " + errnoText());
    up->received_ = offset;
    return std::unique_ptr<Staging>(std::move(up));
  }

  Result<std::unique_ptr<Staging>> stageBytes(std::string const& sha, std::string const& bytes) override {
    auto up = std::make_unique<FileStaging>(*this, "", sha);
    up->path_ = tmpPath("put");
    up->fd_ = ::open(up->path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (up->fd_ < 0) return internalError("cannot create " + up->path_ + ": " + errnoText());
    if (Status st = up->append(bytes); !st) return st;
    return std::unique_ptr<Staging>(std::move(up));
  }

  Result<std::pair<int, uint64_t>> removeStale(double retention_seconds) override {
    auto cutoff = fs::file_time_type::clock::now() -
                  std::chrono::duration_cast<fs::file_time_type::duration>(
                      std::chrono::duration<double>(retention_seconds));
    int n = 0;
    uint64_t bytes = 0;
    std::error_code ec;
    for (auto const& owner : fs::directory_iterator(root_ + "/uploads", ec)) {
      for (auto const& part : fs::directory_iterator(owner.path(), ec)) {
        std::string name = part.path().filename().string();
        {
          std::lock_guard lock(mu_);  // an open stream keeps its file
          if (active_.count(owner.path().filename().string() + "/" + name.substr(0, 64))) continue;
        }
        if (part.last_write_time(ec) > cutoff || ec) continue;
        uint64_t size = part.file_size(ec);
        if (fs::remove(part.path(), ec)) {
          ++n;
          bytes += ec ? 0 : size;
        }
      }
    }
    return std::make_pair(n, bytes);
  }

  Status init() {
    std::error_code ec;
    for (char const* sub : {"blobs", "uploads", "tmp"}) {
      fs::create_directories(fs::path(root_) / sub, ec);
      if (ec) return internalError("cannot create " + (fs::path(root_) / sub).string() + ": " + ec.message());
    }
    // Private temp files of a previous process are garbage (partial uploads are kept: they resume).
    for (auto const& e : fs::directory_iterator(fs::path(root_) / "tmp", ec)) fs::remove(e.path(), ec);
    return Status::ok();
  }

 private:
  std::string blobPath(std::string const& sha) const { return root_ + "/blobs/" + sha.substr(0, 2) + "/" + sha; }
  std::string partPath(std::string const& key, std::string const& sha) const {
    return root_ + "/uploads/" + key + "/" + sha + ".part";
  }
  std::string tmpPath(std::string const& what) {
    std::lock_guard lock(mu_);
    return root_ + "/tmp/" + what + "-" + std::to_string(::getpid()) + "-" + std::to_string(tmp_counter_++);
  }
  bool exists(std::string const& sha) const {
    struct stat st;
    return ::stat(blobPath(sha).c_str(), &st) == 0;
  }
  Status publish(std::string const& tmp_path, std::string const& sha) {
    std::string dir = root_ + "/blobs/" + sha.substr(0, 2);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return internalError("cannot create " + dir + ": " + ec.message());
    if (::rename(tmp_path.c_str(), blobPath(sha).c_str()) != 0) return internalError("rename failed: " + errnoText());
    fsyncDir(dir);
    return Status::ok();
  }

  std::string root_;
  std::mutex mu_;  // guards active_, tmp_counter_
  std::set<std::string> active_;
  uint64_t tmp_counter_ = 0;
};

}  // namespace

Result<std::unique_ptr<BlobBytes>> openDirectoryBytes(std::string const& root) {
  auto d = std::make_unique<DirectoryBytes>(root);
  if (Status st = d->init(); !st) return st;
  return std::unique_ptr<BlobBytes>(std::move(d));
}

}  // namespace sigparam::server
