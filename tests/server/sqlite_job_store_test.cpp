// SqliteJobStore (server/src/sqlite_job_store.cpp) on real SQLite files: records round-trip, and
// rows in the form earlier servers wrote (options and progress as hand-listed JSON, 64-bit integers
// as JSON numbers) still load with every field.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <memory>

#include "job_store.h"
#include "proto/bake_options_testing.h"
#include "server/server_process.h"

namespace sigparam::server {
namespace {

using test::expectSameOptions;
using test::TempDir;
using test::unusualOptions;

// Runs one SQL statement on the database file, outside the store.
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
  if (sqlite3_step(st) == SQLITE_ROW)
    out = reinterpret_cast<char const*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

std::unique_ptr<JobStore> open(std::string const& path) {
  auto s = openSqliteJobStore(path);
  EXPECT_TRUE(s.isOk()) << s.status().toString();
  return s ? std::move(*s) : nullptr;
}

// A database file in a fresh directory.
class SqliteJobStoreTest : public testing::Test {
 protected:
  TempDir dir;
  std::string db = dir.path + "/jobs.sqlite";

  // Writes a row by SQL (`values`: of every column but seq) into a database the store created,
  // opens a new store on it and keeps it in `store`.
  void insertRawRowAndReopen(std::string const& values) {
    ASSERT_NE(open(db), nullptr);  // creates the schema
    execSql(db,
            "INSERT INTO jobs(id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob,"
            " signal_name, options, progress, attempt, cancel_requested, error_code, error_message,"
            " created_ms, started_ms, finished_ms, artifacts) VALUES(" +
                values + ")");
    store = open(db);
    ASSERT_NE(store, nullptr);
  }
  std::unique_ptr<JobStore> store;
};

TEST_F(SqliteJobStoreTest, LoadsARowInTheFormEarlierServersWrote) {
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
  auto got = store->get("j-old");
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_TRUE(got->has_value());
  JobRecord const& r = **got;
  EXPECT_GT(r.seq, 0);
  EXPECT_EQ(r.id, "j-old");
  EXPECT_EQ(r.client_id, "token:abc");
  EXPECT_EQ(r.request_id, "req-1");
  EXPECT_EQ(r.state, JobState::kFailed);
  EXPECT_EQ(r.mesh_blob_id, "aa");
  EXPECT_EQ(r.mesh_name, "low.glb");
  EXPECT_EQ(r.signal_blob_id, "bb");
  EXPECT_EQ(r.signal_name, "high.glb");
  expectSameOptions(r.options, unusualOptions());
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
  ASSERT_EQ(r.artifacts.size(), 1u);
  EXPECT_EQ(r.artifacts[0].name, "result.glb");
  EXPECT_EQ(r.artifacts[0].blob_id, "cc");
  EXPECT_EQ(r.artifacts[0].size, 123u);
}

TEST_F(SqliteJobStoreTest, AFieldARowLacksKeepsItsDefaultAndAnUnknownOneIsIgnored) {
  // A row from before tune_stretch_fraction existed, with a field this server does not know.
  insertRawRowAndReopen(
      "'j-older', 'ip:127.0.0.1', '', 1, 'aa', 'low.glb', '', '', "
      R"('{"metric":"stretch","size":128,"from_the_future":[1,2]}', '{}', )"
      "0, 0, '', '', 1, 0, 0, '[]'");
  auto got = store->get("j-older");
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_TRUE(got->has_value());
  BakeOptions expected;
  expected.metric = "stretch";
  expected.size = 128;
  expectSameOptions((*got)->options, expected);
  EXPECT_EQ((*got)->progress.stage, "");
  EXPECT_EQ((*got)->progress.fraction, 0);
  auto unfinished = store->listUnfinished();
  ASSERT_TRUE(unfinished.isOk());
  ASSERT_EQ(unfinished->size(), 1u);
  EXPECT_EQ((*unfinished)[0].id, "j-older");
}

TEST_F(SqliteJobStoreTest, RecordsRoundTripAndOptionsAreStoredAsTheWireMessagesJson) {
  JobRecord rec;
  rec.id = "j-new";
  rec.client_id = "token:def";
  rec.request_id = "req-2";
  rec.state = JobState::kRunning;
  rec.mesh_blob_id = "aa";
  rec.mesh_name = "low.obj";
  rec.options = unusualOptions();
  rec.progress = {"tensors", 0.5, 3, 2.25, "tensors of 100 faces"};
  rec.attempt = 1;
  rec.created_ms = 11;
  rec.started_ms = 12;
  {
    auto first = open(db);
    ASSERT_TRUE(first->insert(rec).isOk());
    EXPECT_GT(rec.seq, 0);
    EXPECT_EQ(first->insert(rec).code(), StatusCode::kFailedPrecondition)
        << "(client_id, request_id) is unique";
    rec.state = JobState::kSucceeded;
    rec.finished_ms = 13;
    rec.artifacts = {{"result.glb", "cc", 5}, {"texture.png", "dd", 6}};
    ASSERT_TRUE(first->update(rec).isOk());
  }
  store = open(db);  // reopened: what is on disk
  auto got = store->findByRequestId("token:def", "req-2");
  ASSERT_TRUE(got.isOk()) << got.status().toString();
  ASSERT_TRUE(got->has_value());
  JobRecord const& r = **got;
  EXPECT_EQ(r.seq, rec.seq);
  EXPECT_EQ(r.state, JobState::kSucceeded);
  EXPECT_EQ(r.mesh_name, "low.obj");
  expectSameOptions(r.options, rec.options);
  EXPECT_EQ(r.progress.stage, "tensors");
  EXPECT_EQ(r.progress.fraction, 0.5);
  EXPECT_EQ(r.progress.iteration, 3);
  EXPECT_EQ(r.progress.energy, 2.25);
  EXPECT_EQ(r.progress.message, "tensors of 100 faces");
  EXPECT_EQ(r.finished_ms, 13);
  ASSERT_EQ(r.artifacts.size(), 2u);
  EXPECT_EQ(r.artifacts[1].name, "texture.png");
  EXPECT_EQ(r.artifacts[1].size, 6u);
  // The proto field names of sigparam.v1.BakeOptions (protobuf writes 64-bit integers as strings).
  std::string stored = selectText(db, "SELECT options FROM jobs WHERE id='j-new'");
  EXPECT_NE(stored.find("\"tune_stretch_fraction\":true"), std::string::npos) << stored;
  EXPECT_NE(stored.find("\"seed\":\"18446744073709551557\""), std::string::npos) << stored;
  auto page = store->list(10, 0);
  ASSERT_TRUE(page.isOk());
  ASSERT_EQ(page->jobs.size(), 1u);
  expectSameOptions(page->jobs[0].options, rec.options);
}

TEST_F(SqliteJobStoreTest, ARowWhoseOptionsDoNotParseIsAnInternalErrorNamingTheJob) {
  insertRawRowAndReopen(
      "'j-bad', 'c', '', 1, 'aa', 'low.glb', '', '', "
      R"('{"size":"large"}', '{}', )"
      "0, 0, '', '', 1, 0, 0, '[]'");
  auto got = store->get("j-bad");
  ASSERT_FALSE(got.isOk());
  EXPECT_EQ(got.status().code(), StatusCode::kInternal);
  EXPECT_NE(got.status().message().find("j-bad"), std::string::npos) << got.status().message();
  EXPECT_FALSE(store->listUnfinished().isOk());
}

}  // namespace
}  // namespace sigparam::server
