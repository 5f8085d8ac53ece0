#include "sql.h"

#include <cstdlib>

namespace sigparam::server::sql {

std::string const& Row::str(size_t i) const {
  static std::string const kEmpty;
  return cols[i] ? *cols[i] : kEmpty;
}

int64_t Row::i64(size_t i) const { return cols[i] ? std::strtoll(cols[i]->c_str(), nullptr, 10) : 0; }

std::string placeholders(size_t first, size_t n) {
  std::string out;
  for (size_t k = 0; k < n; ++k) out += (k ? ",$" : "$") + std::to_string(first + k);
  return out;
}

Result<int> migrate(Driver& db, std::vector<Migration> const& migrations) {
  auto tx = db.begin(true);
  if (!tx) return tx.status();
  if (Status st = (*tx)->lock("migrations"); !st) return st;
  auto made = (*tx)->exec(
      "CREATE TABLE IF NOT EXISTS schema_migrations(version INTEGER PRIMARY KEY, applied_ms BIGINT NOT NULL)");
  if (!made) return made.status();
  auto cur = (*tx)->exec("SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
  if (!cur) return cur.status();
  int version = static_cast<int>(cur->at(0).i64(0));
  for (Migration const& m : migrations) {
    if (m.version <= version) continue;
    for (std::string const& statement : m.statements)
      if (auto r = (*tx)->exec(statement); !r)
        return Status(r.status().code(), "schema migration " + std::to_string(m.version) + ": " +
                                             r.status().message());
    if (m.step)
      if (Status st = m.step(**tx); !st)
        return Status(st.code(), "schema migration " + std::to_string(m.version) + ": " + st.message());
    if (auto r = (*tx)->exec("INSERT INTO schema_migrations(version, applied_ms) VALUES ($1, sigparam_now_ms())",
                             {int64_t{m.version}});
        !r)
      return r.status();
    version = m.version;
  }
  if (Status st = (*tx)->commit(); !st) return st;
  return version;
}

}  // namespace sigparam::server::sql
