// SqlStore: the one implementation of JobStore and BlobStore, over a database driver (sql.h) and a
// blob-bytes backend (blob_store.h). Two stores are built from it:
//   openSqliteStore(data_dir)  jobs.sqlite (WAL, synchronous=FULL) + the blob directory: one node
//   openPostgresStore(opts)    PostgreSQL for records and blob bytes: every replica of a farm
// Both apply their versioned schema migrations at open (PostgreSQL: under an advisory lock, so
// replicas starting together apply each once).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "blob_store.h"
#include "job_store.h"
#include "sql.h"

namespace sigparam::server {

class SqlStore final : public JobStore, public BlobStore {
 public:
  // migrations: the dialect's schema, version by version.
  SqlStore(std::unique_ptr<sql::Driver> db, std::unique_ptr<BlobBytes> bytes,
           std::vector<sql::Migration> migrations);
  ~SqlStore() override;

  // Applies the migrations the database lacks; a no-op once it succeeded. Until then every other
  // call is UNAVAILABLE.
  Status open();
  int schemaVersion() const { return schema_version_; }
  // Ends every lease at once (a single-node store at start: the previous process's runs).
  Status expireAllLeases();

  // JobStore
  std::string describe() const override;
  Status ping() override;
  void addListener(StoreListener* listener) override;
  void startNotifications() override;
  void stopNotifications() override;
  Result<InsertResult> insert(JobRecord rec, SubmitLimits const& limits) override;
  Result<std::optional<JobRecord>> get(std::string const& id, Caller const& caller) override;
  Result<JobPage> list(Caller const& caller, int page_size, int64_t before_seq) override;
  Result<JobRecord> cancel(std::string const& id, Caller const& caller) override;
  Result<Claimed> claim(std::string const& replica, double lease_seconds) override;
  Result<std::vector<LeaseCheck>> renew(std::string const& replica, std::vector<Lease> const& leases,
                                        double lease_seconds) override;
  Status saveProgress(std::string const& replica, Lease const& lease, Progress const& p,
                      double lease_seconds) override;
  Status finish(std::string const& replica, Lease const& lease, Finish const& f) override;
  Status release(std::string const& replica, Lease const& lease, std::string const& reason,
                 RetryPolicy const& policy) override;
  Result<Reaped> reap(RetryPolicy const& policy) override;
  Result<int> collectJobs(double retention_seconds) override;
  Result<QueueStats> queueStats() override;

  // BlobStore
  Result<std::optional<uint64_t>> size(std::string const& sha256, Caller const& caller) override;
  Result<std::string> read(std::string const& sha256, uint64_t offset, uint64_t max_bytes) override;
  Result<std::string> put(std::string const& owner, std::string const& bytes) override;
  Result<uint64_t> partialSize(std::string const& owner, std::string const& sha256) override;
  Result<std::unique_ptr<BlobUpload>> beginUpload(std::string const& owner, std::string const& sha256,
                                                  uint64_t size, uint64_t offset) override;
  Result<BlobsCollected> collectBlobs(double retention_seconds) override;

  // The file-name-safe key of an owner's staged uploads: 16 hex of its SHA-256.
  static std::string ownerKey(std::string const& owner);

 private:
  class Upload;
  Status ready() const;
  // A transaction, once the store is open.
  Result<std::unique_ptr<sql::Tx>> begin(bool write);
  // Publishes verified staged bytes as sha256 (size bytes) held by owner.
  Status publish(BlobBytes::Staging& staging, std::string const& owner, std::string const& sha256,
                 uint64_t size);
  void dispatch(std::string const& channel, std::string const& payload);

  std::unique_ptr<sql::Driver> db_;
  std::unique_ptr<BlobBytes> bytes_;
  std::vector<sql::Migration> migrations_;
  std::mutex open_mu_;
  std::atomic<int> schema_version_{0};
  std::mutex listeners_mu_;
  std::vector<StoreListener*> listeners_;
};

// The single-node store in data_dir: jobs.sqlite and the blob directory (blobs/, uploads/, tmp/).
Result<std::shared_ptr<SqlStore>> openSqliteStore(std::string const& data_dir);

struct PostgresOptions {
  std::string url;                 // --store postgres://USER[:PASSWORD]@HOST[:PORT]/DB[?...]
  int pool_size = 8;               // --store-pool-size [--workers + --io-threads + 3]: connections (plus one for LISTEN)
  double connect_timeout_seconds = 3;  // a connection attempt gives up after this (UNAVAILABLE)
};

// The farm's store. Connects lazily: it opens without the database, and open() (the migrations)
// succeeds once the database answers.
Result<std::shared_ptr<SqlStore>> makePostgresStore(PostgresOptions const& options);

}  // namespace sigparam::server
