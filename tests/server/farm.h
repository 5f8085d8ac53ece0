// Test helper: a farm of real sigparam-server replicas on loopback ports. With PostgreSQL they share
// one database of a PostgreSQL server the farm starts itself (postgres_process.h); with SQLite
// there is one replica (an embedded store serves one process). Header-only; no gRPC types.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/postgres_process.h"
#include "server/server_process.h"

namespace sigparam::test {

enum class StoreKind { kSqlite, kPostgres };

inline char const* storeName(StoreKind k) { return k == StoreKind::kSqlite ? "Sqlite" : "Postgres"; }

class Farm {
 public:
  // `replicas` servers (1 with SQLite), each with the extra arguments; replica i is "r<i>".
  Farm(StoreKind kind, int replicas, std::vector<std::string> extra = {}, std::string pg_settings = "")
      : kind_(kind), extra_(std::move(extra)) {
    if (kind == StoreKind::kPostgres) pg_ = std::make_unique<PostgresProcess>(pg_settings);
    int n = kind == StoreKind::kSqlite ? 1 : replicas;
    for (int i = 0; i < n; ++i) servers_.push_back(std::make_unique<ServerProcess>(dataDir(i), args(i)));
  }

  int size() const { return static_cast<int>(servers_.size()); }
  ServerProcess& replica(int i) { return *servers_[i]; }
  std::string address(int i) const { return servers_[i]->address(); }
  PostgresProcess* postgres() { return pg_.get(); }
  StoreKind kind() const { return kind_; }
  // Every replica's log, each headed by its name.
  std::string logs() const {
    std::string out;
    for (size_t i = 0; i < servers_.size(); ++i) out += "=== r" + std::to_string(i) + "\n" + servers_[i]->log();
    return out;
  }

 private:
  std::string dataDir(int i) const { return dir_.path + "/r" + std::to_string(i); }
  std::vector<std::string> args(int i) const {
    std::vector<std::string> a = {"--replica-id", "r" + std::to_string(i)};
    if (pg_) a.insert(a.end(), {"--store", pg_->url()});
    a.insert(a.end(), extra_.begin(), extra_.end());
    return a;
  }

  StoreKind kind_;
  std::vector<std::string> extra_;
  TempDir dir_;
  std::unique_ptr<PostgresProcess> pg_;
  std::vector<std::unique_ptr<ServerProcess>> servers_;
};

}  // namespace sigparam::test
