// The small SQL layer the store's one implementation (sql_store.cpp) runs on: a transaction that
// executes parameterized statements, and a driver per database (sqlite_store.cpp: SQLite, one
// process; postgres_store.cpp: PostgreSQL, shared by every replica). Statements use $1, $2, ...
// placeholders in both dialects (CAST($1 AS BIGINT) where a type must be named), and both have
// the function sigparam_now_ms(): the database's clock in Unix milliseconds.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "sigparam/util/status.h"

namespace sigparam::server::sql {

// A parameter: an integer or text. (Bytes travel only through the PostgreSQL blob backend's own
// statements.)
using Value = std::variant<int64_t, std::string>;

// One row of a result: every column as text; NULL as nullopt.
struct Row {
  std::vector<std::optional<std::string>> cols;
  std::string const& str(size_t i) const;  // "" for NULL
  int64_t i64(size_t i) const;             // 0 for NULL
  bool isNull(size_t i) const { return !cols[i].has_value(); }
};
using Rows = std::vector<Row>;

// A transaction on one connection. Destroying it without commit() rolls it back. Errors: a lost
// or unreachable database is kUnavailable, anything else kInternal naming the statement.
class Tx {
 public:
  virtual ~Tx() = default;
  virtual Result<Rows> exec(std::string const& sql, std::vector<Value> const& params = {}) = 0;
  virtual Status commit() = 0;
  // Delivers (channel, payload) to the notification handler of every process on this database
  // once the transaction commits, and not at all when it does not.
  virtual void notify(std::string const& channel, std::string const& payload) = 0;
  // Serializes the transactions that take the same key until they end (PostgreSQL: an advisory
  // transaction lock; SQLite: every write transaction is already exclusive).
  virtual Status lock(std::string const& key) = 0;
};

class Driver {
 public:
  virtual ~Driver() = default;
  // "sqlite:PATH" or "postgres://HOST:PORT/DB" (no password).
  virtual std::string describe() const = 0;
  // write = the transaction will write (SQLite takes its write lock at once).
  virtual Result<std::unique_ptr<Tx>> begin(bool write) = 0;
  // " FOR UPDATE SKIP LOCKED" where the database has row locks, "" where a write transaction
  // holds the whole database (SQLite).
  virtual char const* skipLocked() const = 0;
  // " FOR UPDATE" where the database has row locks, "" otherwise.
  virtual char const* forUpdate() const = 0;
  // The notification handler: (channel, payload), or ("", "") after a reconnect that may have
  // missed some. It runs on a thread of the driver and must not block.
  using NotifyFn = std::function<void(std::string const& channel, std::string const& payload)>;
  virtual void setNotifyHandler(NotifyFn fn) = 0;
  // Starts and stops delivering notifications (PostgreSQL: the LISTEN connection's thread).
  virtual void startNotifications() = 0;
  virtual void stopNotifications() = 0;
};

// A schema migration: version N's statements (or its function), applied once in order.
struct Migration {
  int version;
  std::vector<std::string> statements;
  std::function<Status(Tx&)> step;  // after the statements; may be empty
};

// Applies the migrations the database has not seen, in one transaction under lock("migrations"),
// recording each in schema_migrations(version, applied_ms); replicas starting together apply each
// once. Returns the schema version.
Result<int> migrate(Driver& db, std::vector<Migration> const& migrations);

// $1, $2, ... for `n` values starting at `first` ("$3,$4,$5"): the placeholders of an IN list.
std::string placeholders(size_t first, size_t n);

}  // namespace sigparam::server::sql
