// The SQLite store (server/src/sqlite_store.cpp) on real database files: rows in the form earlier
// servers wrote (options and progress as hand-listed JSON, 64-bit integers as JSON numbers) still
// load with every field, and a data directory an earlier server left (its one `jobs` table, its blob
// files) is migrated in place. What both stores share is tests/server/store_test.cpp.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "proto/bake_options_testing.h"
#include "server/server_process.h"
#include "sigparam/wire/sha256.h"
#include "sql_store.h"

namespace sigparam::server {
namespace {

using test::expectSameOptions;
using test::TempDir;
using test::unusualOptions;

Caller const kAdmin{"admin", true};

// Runs SQL on the database file, outside the store.
void execSql(std::string const& path, std::string const& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << msg;
}

// The one text value `sql` selects.
std::string selectText(std::string const& path, std::string const& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK);
  std::string out;
  if (sqlite3_step(st) == SQLITE_ROW) out = reinterpret_cast<char const*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

std::shared_ptr<SqlStore> open(std::string const& dir) {
  auto s = openSqliteStore(dir);
  EXPECT_TRUE(s.isOk()) << s.status().toString();
  return s ? *s : nullptr;
}

constexpr char kLegacyColumns[] =
    "id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob, signal_name, options, progress, "
    "attempt, cancel_requested, error_code, error_message, created_ms, started_ms, finished_ms, artifacts";

// A data directory in a fresh temporary directory.
class SqliteStoreTest : public testing::Test {
 protected:
  TempDir dir;
  std::string db = dir.path + "/jobs.sqlite";

  // Writes a row by SQL (`values`: of every column of earlier servers) into a database the store
  // created, opens a new store on it and keeps it in `store`.
  void insertRawRowAndReopen(std::string const& values) {
    ASSERT_NE(open(dir.path), nullptr);  // creates the schema
    execSql(db, std::string("INSERT INTO jobs(") + kLegacyColumns + ") VALUES(" + values + ")");
    store = open(dir.path);
    ASSERT_NE(store, nullptr);
  }
  std::shared_ptr<SqlStore> store;
};

TEST_F(SqliteStoreTest, LoadsARowInTheFormEarlierServersWrote) {
  // The options, progress and artifacts exactly as the hand-written JSON of earlier servers
  // (nlohmann::json: keys sorted, integers as numbers).
  insertRawRowAndReopen(
      "'j-old', 'token:abc', 'req-1', 4, 'aa', 'low.glb', 'bb', 'high.glb', "
      R"('{"bits":16,"charts":"components","gutter":4,"max_faces":123456789012,"max_size":4096,)"
      R"("metric":"constant","seed":18446744073709551557,"signal_kind":"attribute:_ROUGHNESS",)"
      R"("size":256,"stretch_fraction":0.05,"target_sae":0.004,"threads":3,)"
      R"("tune_stretch_fraction":true}', )"
      R"('{"energy":1.5,"fraction":0.25,"iteration":7,"message":"half way","stage":"param"}', )"
      "2, 1, 'DEADLINE_EXCEEDED', 'too long', 1000, 2000, 3000, "
      R"('[{"blob_id":"cc","name":"result.glb","size":123}]')");
  auto got = store->get("j-old", {"token:abc", false});
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_TRUE(got->has_value());
  JobRecord const& r = **got;
  EXPECT_GT(r.seq, 0);
  EXPECT_EQ(r.id, "j-old");
  EXPECT_EQ(r.owner, "token:abc");
  EXPECT_EQ(r.request_id, "req-1");
  EXPECT_EQ(r.state, JobState::kFailed);
  EXPECT_EQ(r.mesh_blob_id, "aa");
  EXPECT_EQ(r.mesh_name, "low.glb");
  EXPECT_EQ(r.signal_blob_id, "bb");
  EXPECT_EQ(r.signal_name, "high.glb");
  // The row predates normal_space, external_textures and every later option: they keep their defaults.
  BakeOptions expected = unusualOptions();
  BakeOptions const defaults;
  expected.normal_space = defaults.normal_space;
  expected.external_textures = defaults.external_textures;
  expected.texels = defaults.texels;
  expected.preview = defaults.preview;
  expected.material_slot = defaults.material_slot;
  expected.max_distance = defaults.max_distance;
  expected.uv = defaults.uv;
  expected.maps = defaults.maps;
  expected.supersample = defaults.supersample;
  expected.rounding = defaults.rounding;
  expected.atlas_per = defaults.atlas_per;
  expected.chart_count = defaults.chart_count;
  expected.gutter_rule = defaults.gutter_rule;
  expectSameOptions(r.options, expected);
  EXPECT_EQ(r.progress.stage, "param");
  EXPECT_EQ(r.progress.fraction, 0.25);
  EXPECT_EQ(r.progress.iteration, 7);
  EXPECT_EQ(r.progress.energy, 1.5);
  EXPECT_EQ(r.progress.message, "half way");
  EXPECT_EQ(r.attempt, 2);
  EXPECT_TRUE(r.cancel_requested);
  EXPECT_EQ(r.error_code, "DEADLINE_EXCEEDED");
  EXPECT_EQ(r.error_message, "too long");
  EXPECT_EQ(r.created_ms, 1000);
  EXPECT_EQ(r.started_ms, 2000);
  EXPECT_EQ(r.finished_ms, 3000);
  EXPECT_EQ(r.version, 1u);
  ASSERT_EQ(r.artifacts.size(), 1u);
  EXPECT_EQ(r.artifacts[0].name, "result.glb");
  EXPECT_EQ(r.artifacts[0].blob_id, "cc");
  EXPECT_EQ(r.artifacts[0].size, 123u);
}

TEST_F(SqliteStoreTest, AFieldARowLacksKeepsItsDefaultAndAnUnknownOneIsIgnored) {
  // A row from before tune_stretch_fraction existed, with a field this server does not know.
  insertRawRowAndReopen(
      "'j-older', 'ip:127.0.0.1', '', 1, 'aa', 'low.glb', '', '', "
      R"('{"metric":"stretch","size":128,"from_the_future":[1,2]}', '{}', )"
      "0, 0, '', '', 1, 0, 0, '[]'");
  auto got = store->get("j-older", kAdmin);
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_TRUE(got->has_value());
  BakeOptions expected;
  expected.metric = "stretch";
  expected.size = 128;
  expectSameOptions((*got)->options, expected);
  EXPECT_EQ((*got)->progress.stage, "");
  EXPECT_EQ((*got)->progress.fraction, 0);
  auto claimed = store->claim("r1", 30);  // it is in the queue
  ASSERT_TRUE(claimed.isOk()) << claimed.status().toString();
  ASSERT_TRUE(claimed->job.has_value());
  EXPECT_EQ(claimed->job->id, "j-older");
}

TEST_F(SqliteStoreTest, OptionsAreStoredAsTheWireMessagesJson) {
  store = open(dir.path);
  JobRecord rec;
  rec.id = "j-new";
  rec.owner = "token:def";
  rec.mesh_blob_id = "aa";
  rec.mesh_name = "low.obj";
  rec.options = unusualOptions();
  ASSERT_TRUE(store->insert(rec, {10, 0}).isOk());
  // The proto field names of sigparam.v1.BakeOptions (protobuf writes 64-bit integers as strings).
  std::string stored = selectText(db, "SELECT options FROM jobs WHERE id='j-new'");
  EXPECT_NE(stored.find("\"tune_stretch_fraction\":true"), std::string::npos) << stored;
  EXPECT_NE(stored.find("\"seed\":\"18446744073709551557\""), std::string::npos) << stored;
  store = open(dir.path);  // reopened: what is on disk
  auto page = store->list(kAdmin, 10, 0);
  ASSERT_TRUE(page.isOk());
  ASSERT_EQ(page->jobs.size(), 1u);
  expectSameOptions(page->jobs[0].options, rec.options);
}

TEST_F(SqliteStoreTest, ARowWhoseOptionsDoNotParseIsAnInternalErrorNamingTheJob) {
  insertRawRowAndReopen(
      "'j-bad', 'c', '', 1, 'aa', 'low.glb', '', '', "
      R"('{"size":"large"}', '{}', )"
      "0, 0, '', '', 1, 0, 0, '[]'");
  auto got = store->get("j-bad", kAdmin);
  ASSERT_FALSE(got.isOk());
  EXPECT_EQ(got.status().code(), StatusCode::kInternal);
  EXPECT_NE(got.status().message().find("j-bad"), std::string::npos) << got.status().message();
  auto claimed = store->claim("r1", 30);
  ASSERT_FALSE(claimed.isOk());
  EXPECT_NE(claimed.status().message().find("j-bad"), std::string::npos) << claimed.status().message();
  EXPECT_EQ(selectText(db, "SELECT state FROM jobs WHERE id='j-bad'"), "1") << "the failed claim rolled back";
}

// A data directory exactly as an earlier server left it: jobs.sqlite with its one table (no schema
// version) and blob files. It opens migrated: each job's blobs belong to its client, the queue
// runs, and a blob file no job uses is collected after the retention.
TEST_F(SqliteStoreTest, ADataDirectoryOfAnEarlierServerIsMigratedInPlace) {
  execSql(db,
          "CREATE TABLE jobs(seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, client_id TEXT NOT "
          "NULL, request_id TEXT NOT NULL, state INTEGER NOT NULL, mesh_blob TEXT NOT NULL, mesh_name TEXT NOT NULL, "
          "signal_blob TEXT NOT NULL, signal_name TEXT NOT NULL, options TEXT NOT NULL, progress TEXT NOT NULL, "
          "attempt INTEGER NOT NULL, cancel_requested INTEGER NOT NULL, error_code TEXT NOT NULL, error_message "
          "TEXT NOT NULL, created_ms INTEGER NOT NULL, started_ms INTEGER NOT NULL, finished_ms INTEGER NOT NULL, "
          "artifacts TEXT NOT NULL); CREATE UNIQUE INDEX jobs_request ON jobs(client_id, request_id) WHERE "
          "request_id <> ''; CREATE INDEX jobs_state ON jobs(state);");
  std::map<std::string, std::string> files;
  for (std::string content : {"the mesh", "the result", "an upload nobody used"}) {
    std::string sha = wire::sha256Hex(content);
    std::filesystem::create_directories(dir.path + "/blobs/" + sha.substr(0, 2));
    std::ofstream(dir.path + "/blobs/" + sha.substr(0, 2) + "/" + sha) << content;
    files[content] = sha;
  }
  execSql(db, std::string("INSERT INTO jobs(") + kLegacyColumns + ") VALUES ('j-done', 'token:abc', 'r1', 3, '" +
                  files["the mesh"] + "', 'low.glb', '', '', '{}', '{}', 1, 0, '', '', 1, 2, 3, '[{\"blob_id\":\"" +
                  files["the result"] + "\",\"name\":\"result.glb\",\"size\":10}]'), ('j-queued', 'token:abc', '', 1, '" +
                  files["the mesh"] + "', 'low.glb', '', '', '{}', '{}', 0, 0, '', '', 4, 0, 0, '[]')");
  store = open(dir.path);
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->schemaVersion(), 2);
  Caller abc{"token:abc", false}, other{"token:xyz", false};
  EXPECT_TRUE(store->get("j-done", abc)->has_value());
  EXPECT_FALSE(store->get("j-done", other)->has_value());
  EXPECT_EQ(store->size(files["the mesh"], abc)->value_or(0), 8u);
  EXPECT_TRUE(store->size(files["the result"], abc)->has_value());
  EXPECT_FALSE(store->size(files["the mesh"], other)->has_value());
  EXPECT_FALSE(store->size(files["an upload nobody used"], abc)->has_value()) << "held by no one";
  EXPECT_EQ(*store->read(files["the result"], 0, 100), "the result");
  auto c = store->claim("r1", 30);
  ASSERT_TRUE(c.isOk() && c->job.has_value());
  EXPECT_EQ(c->job->id, "j-queued");
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  auto collected = store->collectBlobs(0.01);
  ASSERT_TRUE(collected.isOk()) << collected.status().toString();
  EXPECT_EQ(collected->blobs, 1);
  std::string orphan = files["an upload nobody used"];
  EXPECT_FALSE(std::filesystem::exists(dir.path + "/blobs/" + orphan.substr(0, 2) + "/" + orphan));
  EXPECT_EQ(*store->read(files["the mesh"], 0, 100), "the mesh");
  // A second open changes nothing.
  store = open(dir.path);
  EXPECT_EQ(store->schemaVersion(), 2);
  EXPECT_EQ(selectText(db, "SELECT COUNT(*) FROM schema_migrations"), "2");
}

}  // namespace
}  // namespace sigparam::server
