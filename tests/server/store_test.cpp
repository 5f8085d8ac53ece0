// The store suite: every test runs on both stores, SQLite + the blob directory and a real
// PostgreSQL 15 the test starts itself (postgres_process.h). "Another replica" is a second store on
// the same PostgreSQL database; SQLite has one process, so there it is the same store.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <pqxx/pqxx>
#include <set>
#include <sqlite3.h>
#include <thread>

#include "proto/bake_options_testing.h"
#include "server/postgres_process.h"
#include "server/server_process.h"
#include "sigparam/wire/sha256.h"
#include "sql_store.h"

namespace sigparam::server {
namespace {

using test::PostgresProcess;
using test::TempDir;

enum class Kind { kSqlite, kPostgres };

class StoreTest : public testing::TestWithParam<Kind> {
 protected:
  void SetUp() override {
    if (GetParam() == Kind::kPostgres) pg_ = std::make_unique<PostgresProcess>();
    store_ = open();
    ASSERT_NE(store_, nullptr);
  }

  bool postgres() const { return GetParam() == Kind::kPostgres; }

  // A new store on the same database (a restart with SQLite).
  std::shared_ptr<SqlStore> open() {
    if (!postgres()) {
      auto s = openSqliteStore(dir_.path);
      EXPECT_TRUE(s.isOk()) << s.status().toString();
      return s ? *s : nullptr;
    }
    auto s = makePostgresStore({pg_->url(), 4, 3});
    EXPECT_TRUE(s.isOk()) << s.status().toString();
    if (!s) return nullptr;
    Status st = (*s)->open();
    EXPECT_TRUE(st.isOk()) << st.toString();
    return *s;
  }
  // Another replica's store (PostgreSQL), or this one (SQLite: one process).
  std::shared_ptr<SqlStore> replica() { return postgres() ? open() : store_; }

  // A count by SQL, outside the store (in database pg_db, or the SQLite store of sqlite_dir).
  int64_t count(std::string const& sql, std::string const& pg_db = "postgres", std::string sqlite_dir = "") {
    if (postgres()) {
      pqxx::connection c(pg_->url(pg_db));
      pqxx::work w(c);
      return w.exec1(sql)[0].as<int64_t>();
    }
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(((sqlite_dir.empty() ? dir_.path : sqlite_dir) + "/jobs.sqlite").c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    int64_t n = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int64(st, 0) : -1;
    sqlite3_finalize(st);
    sqlite3_close(db);
    return n;
  }

  JobRecord job(std::string const& id, std::string const& owner, std::string const& request_id = "") {
    JobRecord r;
    r.id = id;
    r.owner = owner;
    r.request_id = request_id;
    r.mesh_blob_id = std::string(64, 'a');
    r.mesh_name = "low.glb";
    r.options.size = 64;
    return r;
  }
  JobRecord insert(JobRecord rec, SubmitLimits limits = {1000, 0}) {
    auto r = store_->insert(std::move(rec), limits);
    EXPECT_TRUE(r.isOk()) << r.status().toString();
    return r ? r->job : JobRecord();
  }
  JobRecord claim(SqlStore& s, std::string const& replica, double lease = 30) {
    auto c = s.claim(replica, lease);
    EXPECT_TRUE(c.isOk()) << c.status().toString();
    EXPECT_TRUE(c && c->job.has_value()) << "nothing to claim";
    return c && c->job ? *c->job : JobRecord();
  }
  std::optional<JobRecord> get(std::string const& id, Caller const& c = {"admin", true}) {
    auto r = store_->get(id, c);
    EXPECT_TRUE(r.isOk()) << r.status().toString();
    return r ? *r : std::nullopt;
  }

  TempDir dir_;
  std::unique_ptr<PostgresProcess> pg_;
  std::shared_ptr<SqlStore> store_;
};

Caller const kA{"token:aaa", false}, kB{"token:bbb", false}, kAdmin{"token:admin", true};

TEST_P(StoreTest, RecordsRoundTripAndBelongToTheirOwner) {
  JobRecord rec = job("j-1", kA.id, "req-1");
  rec.signal_blob_id = std::string(64, 'b');
  rec.signal_name = "high.glb";
  rec.options = test::unusualOptions();
  JobRecord in = insert(rec);
  EXPECT_GT(in.seq, 0);
  EXPECT_EQ(in.version, 1u);
  EXPECT_EQ(in.state, JobState::kQueued);
  EXPECT_GT(in.created_ms, 1'600'000'000'000);
  auto got = store_->get("j-1", kA);
  ASSERT_TRUE(got.isOk() && got->has_value());
  JobRecord const& r = **got;
  EXPECT_EQ(r.owner, kA.id);
  EXPECT_EQ(r.request_id, "req-1");
  EXPECT_EQ(r.mesh_name, "low.glb");
  EXPECT_EQ(r.signal_blob_id, std::string(64, 'b'));
  test::expectSameOptions(r.options, test::unusualOptions());
  // Another identity does not see it; an admin does.
  EXPECT_FALSE(store_->get("j-1", kB)->has_value());
  EXPECT_TRUE(store_->get("j-1", kAdmin)->has_value());
  insert(job("j-2", kB.id));
  insert(job("j-3", kA.id));
  auto page = store_->list(kA, 10, 0);
  ASSERT_TRUE(page.isOk());
  ASSERT_EQ(page->jobs.size(), 2u);
  EXPECT_EQ(page->jobs[0].id, "j-3");  // newest first
  EXPECT_EQ(page->jobs[1].id, "j-1");
  EXPECT_EQ(store_->list(kAdmin, 10, 0)->jobs.size(), 3u);
  auto first = store_->list(kAdmin, 2, 0);
  ASSERT_EQ(first->jobs.size(), 2u);
  ASSERT_GT(first->next_before_seq, 0);
  auto second = store_->list(kAdmin, 2, first->next_before_seq);
  ASSERT_EQ(second->jobs.size(), 1u);
  EXPECT_EQ(second->jobs[0].id, "j-1");
  EXPECT_EQ(second->next_before_seq, 0);
}

TEST_P(StoreTest, SubmitIsIdempotentPerOwnerAcrossReplicas) {
  JobRecord a = insert(job("j-a", kA.id, "same"));
  auto other = replica();
  auto again = other->insert(job("j-a2", kA.id, "same"), {1000, 0});
  ASSERT_TRUE(again.isOk()) << again.status().toString();
  EXPECT_TRUE(again->deduplicated);
  EXPECT_EQ(again->job.id, "j-a");
  auto b = other->insert(job("j-b", kB.id, "same"), {1000, 0});
  ASSERT_TRUE(b.isOk());
  EXPECT_FALSE(b->deduplicated) << "request ids are per identity";
  // Two replicas submitting the same request at once create one job.
  std::atomic<int> created{0}, deduplicated{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < 4; ++t)
    ts.emplace_back([&, t] {
      auto s = t % 2 ? other : store_;
      auto r = s->insert(job("j-race-" + std::to_string(t), kA.id, "race"), {1000, 0});
      if (r) (r->deduplicated ? deduplicated : created)++;
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(created, 1);
  EXPECT_EQ(deduplicated, 3);
  EXPECT_EQ(count("SELECT COUNT(*) FROM jobs WHERE request_id = 'race'"), 1);
}

TEST_P(StoreTest, QuotasAreCountedInTheStore) {
  SubmitLimits limits{3, 2};
  auto other = replica();
  ASSERT_TRUE(store_->insert(job("j-1", kA.id), limits).isOk());
  ASSERT_TRUE(other->insert(job("j-2", kA.id), limits).isOk());
  auto over = other->insert(job("j-3", kA.id), limits);
  EXPECT_EQ(over.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(over.status().message().find("max-jobs-per-client"), std::string::npos) << over.status().message();
  ASSERT_TRUE(store_->insert(job("j-4", kB.id), limits).isOk()) << "another identity has its own quota";
  auto full = store_->insert(job("j-5", "token:ccc"), limits);
  EXPECT_EQ(full.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(full.status().message().find("queue full"), std::string::npos) << full.status().message();
  // A finished job no longer counts.
  JobRecord c = claim(*store_, "r1");
  ASSERT_TRUE(store_->finish("r1", {c.id, c.attempt}, {JobState::kSucceeded, "", "", {}, {}}).isOk());
  EXPECT_TRUE(other->insert(job("j-6", c.owner), limits).isOk());
}

TEST_P(StoreTest, EachQueuedJobIsClaimedByExactlyOneReplica) {
  constexpr int kJobs = 24;
  for (int i = 0; i < kJobs; ++i) insert(job("j-" + std::to_string(100 + i), kA.id));
  std::vector<std::shared_ptr<SqlStore>> replicas = {store_, replica(), replica()};
  std::mutex mu;
  std::multiset<std::string> claimed;
  std::vector<std::thread> ts;
  for (int t = 0; t < 6; ++t)
    ts.emplace_back([&, t] {
      auto& s = replicas[t % 3];
      for (;;) {
        auto c = s->claim("r" + std::to_string(t), 30);
        ASSERT_TRUE(c.isOk()) << c.status().toString();
        if (!c->job) return;
        EXPECT_EQ(c->job->state, JobState::kRunning);
        EXPECT_EQ(c->job->attempt, 1);
        EXPECT_EQ(c->job->lease_owner, "r" + std::to_string(t));
        std::lock_guard lock(mu);
        claimed.insert(c->job->id);
      }
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(claimed.size(), static_cast<size_t>(kJobs));
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(), static_cast<size_t>(kJobs))
      << "a job was claimed twice";
  EXPECT_EQ(count("SELECT COUNT(*) FROM attempts"), kJobs);
  auto none = store_->claim("r9", 30);
  ASSERT_TRUE(none.isOk());
  EXPECT_FALSE(none->job.has_value());
  EXPECT_EQ(none->retry_in_ms, 0) << "nothing is queued";
}

TEST_P(StoreTest, AnExpiredLeaseIsRequeuedWithItsAttemptCountedAndABackoff) {
  insert(job("j-1", kA.id));
  JobRecord c = claim(*store_, "r1", 1.0);
  RetryPolicy policy{3, 2.0, 60};
  // Renewed, the lease holds past its first expiry.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  auto checks = store_->renew("r1", {{c.id, c.attempt}}, 1.0);
  ASSERT_TRUE(checks.isOk());
  ASSERT_EQ(checks->size(), 1u);
  EXPECT_TRUE((*checks)[0].held);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto reaped = replica()->reap(policy);
  ASSERT_TRUE(reaped.isOk());
  EXPECT_TRUE(reaped->requeued.empty()) << "renewed 500 ms ago with 1000 ms to go";
  // Not renewed any more: the next reaper re-queues it.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  reaped = replica()->reap(policy);
  ASSERT_TRUE(reaped.isOk());
  ASSERT_EQ(reaped->requeued, std::vector<std::string>{"j-1"});
  auto j = get("j-1");
  ASSERT_TRUE(j);
  EXPECT_EQ(j->state, JobState::kQueued);
  EXPECT_EQ(j->attempt, 1);
  ASSERT_EQ(j->attempts.size(), 1u);
  EXPECT_EQ(j->attempts[0].outcome, "LEASE_EXPIRED");
  EXPECT_EQ(j->attempts[0].replica, "r1");
  EXPECT_GT(j->attempts[0].ended_ms, 0);
  EXPECT_NE(j->attempts[0].error_message.find("r1"), std::string::npos) << j->attempts[0].error_message;
  // The backoff (1..2 s for the first retry of this policy) keeps it from being claimed at once.
  auto early = store_->claim("r2", 30);
  ASSERT_TRUE(early.isOk());
  EXPECT_FALSE(early->job.has_value());
  EXPECT_GT(early->retry_in_ms, 0);
  EXPECT_LE(early->retry_in_ms, 2000);
  std::this_thread::sleep_for(std::chrono::milliseconds(early->retry_in_ms + 50));
  JobRecord again = claim(*store_, "r2");
  EXPECT_EQ(again.attempt, 2);
  EXPECT_EQ(again.lease_owner, "r2");
}

TEST_P(StoreTest, OnlyTheLeaseHolderOfTheCurrentAttemptIsHeard) {
  insert(job("j-1", kA.id));
  auto other = replica();
  JobRecord first = claim(*store_, "r1", 0.2);
  Lease stale{first.id, first.attempt};
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(other->reap({3, 0, 0}).isOk());
  JobRecord second = claim(*other, "r2");
  ASSERT_EQ(second.attempt, 2);
  // The first holder is fenced off: its progress, renewal and result are refused.
  EXPECT_EQ(store_->saveProgress("r1", stale, {"param", 0.5, 1, 0, ""}, 30).code(), StatusCode::kFailedPrecondition);
  auto renewed = store_->renew("r1", {stale}, 30);
  ASSERT_TRUE(renewed.isOk());
  EXPECT_FALSE((*renewed)[0].held);
  Finish ok{JobState::kSucceeded, "", "", {{"result.glb", std::string(64, 'c'), 5}}, {}};
  EXPECT_EQ(store_->finish("r1", stale, ok).code(), StatusCode::kFailedPrecondition);
  // So is another replica claiming to hold the current attempt.
  EXPECT_EQ(store_->finish("r1", {second.id, second.attempt}, ok).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(other->saveProgress("r2", {second.id, 2}, {"bake", 0.25, 0, 0, "m"}, 30).isOk());
  EXPECT_EQ(get("j-1")->progress.stage, "bake");
  ASSERT_TRUE(other->finish("r2", {second.id, 2}, ok).isOk());
  EXPECT_TRUE(other->finish("r2", {second.id, 2}, ok).isOk()) << "a repeated finish of the same run is its own";
  auto j = get("j-1");
  EXPECT_EQ(j->state, JobState::kSucceeded);
  ASSERT_EQ(j->artifacts.size(), 1u);
  ASSERT_EQ(j->attempts.size(), 2u);
  EXPECT_EQ(j->attempts[0].outcome, "LEASE_EXPIRED");
  EXPECT_EQ(j->attempts[1].outcome, "SUCCEEDED");
  EXPECT_EQ(j->attempts[1].replica, "r2");
  EXPECT_EQ(count("SELECT COUNT(*) FROM attempts WHERE outcome = 'SUCCEEDED'"), 1);
}

TEST_P(StoreTest, AfterTheLastAttemptTheJobFailsWithEachAttemptsErrorAndIsKeptForTheRetention) {
  insert(job("j-1", kA.id));
  RetryPolicy policy{2, 0, 0};
  JobRecord c1 = claim(*store_, "r1", 0.1);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ASSERT_EQ(store_->reap(policy)->requeued.size(), 1u);
  JobRecord c2 = claim(*store_, "r2", 30);
  // The second run is given back by a replica that shuts down at its last attempt.
  ASSERT_TRUE(store_->release("r2", {c2.id, c2.attempt}, "replica r2 shut down", policy).isOk());
  auto j = get("j-1");
  ASSERT_TRUE(j);
  EXPECT_EQ(j->state, JobState::kFailed);
  EXPECT_EQ(j->error_code, "UNAVAILABLE");
  EXPECT_NE(j->error_message.find("#1 on r1: LEASE_EXPIRED"), std::string::npos) << j->error_message;
  EXPECT_NE(j->error_message.find("#2 on r2: INTERRUPTED"), std::string::npos) << j->error_message;
  EXPECT_NE(j->error_message.find("shut down"), std::string::npos) << j->error_message;
  EXPECT_GT(j->finished_ms, 0);
  // The dead letter stays until the retention has passed.
  EXPECT_EQ(*store_->collectJobs(3600), 0);
  EXPECT_TRUE(get("j-1").has_value());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(*store_->collectJobs(0.01), 1);
  EXPECT_FALSE(get("j-1").has_value());
  EXPECT_EQ(count("SELECT COUNT(*) FROM attempts"), 0);
}

TEST_P(StoreTest, ReleaseGivesARunBackToTheQueueAtOnce) {
  insert(job("j-1", kA.id));
  JobRecord c = claim(*store_, "r1");
  ASSERT_TRUE(store_->release("r1", {c.id, c.attempt}, "replica r1 shut down", {3, 60, 60}).isOk());
  JobRecord again = claim(*replica(), "r2");
  EXPECT_EQ(again.id, "j-1");
  EXPECT_EQ(again.attempt, 2);
  EXPECT_EQ(again.attempts[0].outcome, "INTERRUPTED");
  EXPECT_EQ(store_->release("r1", {c.id, c.attempt}, "again", {3, 0, 0}).code(), StatusCode::kFailedPrecondition);
}

TEST_P(StoreTest, CancelEndsAQueuedJobAtOnceAndFlagsARunningOne) {
  insert(job("j-q", kA.id));
  insert(job("j-r", kA.id));
  JobRecord running = claim(*store_, "r1");  // the older one: j-q
  ASSERT_EQ(running.id, "j-q");
  EXPECT_EQ(store_->cancel("j-r", kB).status().code(), StatusCode::kNotFound) << "not B's job";
  auto q = replica()->cancel("j-r", kA);
  ASSERT_TRUE(q.isOk()) << q.status().toString();
  EXPECT_EQ(q->state, JobState::kCancelled);
  auto r = replica()->cancel("j-q", kA);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(r->state, JobState::kRunning);
  EXPECT_TRUE(r->cancel_requested);
  auto checks = store_->renew("r1", {{running.id, running.attempt}}, 30);
  ASSERT_TRUE(checks.isOk());
  EXPECT_TRUE((*checks)[0].held);
  EXPECT_TRUE((*checks)[0].cancel_requested) << "the holder learns of the cancel when it renews";
  ASSERT_TRUE(store_->finish("r1", {running.id, running.attempt},
                             {JobState::kCancelled, "CANCELLED", "cancelled by the client", {}, {}})
                  .isOk());
  auto done = store_->cancel("j-q", kAdmin);
  EXPECT_EQ(done.status().code(), StatusCode::kFailedPrecondition);
}

class Recorder final : public StoreListener {
 public:
  void jobChanged(std::string const& id, uint64_t version, bool cancel) override {
    std::lock_guard lock(mu);
    changes.push_back({id, version, cancel});
  }
  void queueChanged() override { ++queue; }
  void resync() override {}
  struct Change {
    std::string id;
    uint64_t version;
    bool cancel;
  };
  bool waitFor(std::function<bool()> const& pred) {
    for (int i = 0; i < 200; ++i) {
      {
        std::lock_guard lock(mu);
        if (pred()) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  std::mutex mu;
  std::vector<Change> changes;
  std::atomic<int> queue{0};
};

TEST_P(StoreTest, ChangesOnOneReplicaAreNotifiedToEveryReplica) {
  auto other = replica();
  Recorder rec;
  other->addListener(&rec);
  other->startNotifications();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // LISTEN is in place
  insert(job("j-1", kA.id));
  EXPECT_TRUE(rec.waitFor([&] { return rec.queue > 0 && !rec.changes.empty(); })) << "insert";
  JobRecord c = claim(*store_, "r1");
  ASSERT_TRUE(store_->cancel("j-1", kA).isOk());
  EXPECT_TRUE(rec.waitFor([&] {
    for (auto const& ch : rec.changes)
      if (ch.id == "j-1" && ch.cancel && ch.version == c.version + 1) return true;
    return false;
  })) << "the cancel, with the job's version";
  other->stopNotifications();
}

TEST_P(StoreTest, BlobsBelongToTheirOwnersAndAreStoredOnce) {
  std::string bytes(3 * 1024 * 1024 + 17, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 11);
  std::string sha = wire::sha256Hex(bytes);
  auto put = store_->put(kA.id, bytes);
  ASSERT_TRUE(put.isOk()) << put.status().toString();
  EXPECT_EQ(*put, sha);
  auto other = replica();
  EXPECT_EQ(other->size(sha, kA)->value_or(0), bytes.size());
  EXPECT_FALSE(other->size(sha, kB)->has_value()) << "B does not hold A's blob";
  EXPECT_TRUE(other->size(sha, kAdmin)->has_value());
  auto range = other->read(sha, 1024 * 1024 - 5, 2 * 1024 * 1024);
  ASSERT_TRUE(range.isOk()) << range.status().toString();
  EXPECT_EQ(*range, bytes.substr(1024 * 1024 - 5, 2 * 1024 * 1024));
  EXPECT_EQ(other->read(sha, bytes.size(), 10)->size(), 0u);
  EXPECT_EQ(other->read(sha, bytes.size() + 1, 10).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(other->read(std::string(64, 'f'), 0, 10).status().code(), StatusCode::kNotFound);
  // B uploads the same bytes (all of them): B holds the blob, whose bytes exist once.
  auto up = other->beginUpload(kB.id, sha, bytes.size(), 0);
  ASSERT_TRUE(up.isOk()) << up.status().toString();
  for (size_t p = 0; p < bytes.size(); p += 1 << 20) ASSERT_TRUE((*up)->append(bytes.substr(p, 1 << 20)).isOk());
  ASSERT_TRUE((*up)->finish().isOk());
  EXPECT_TRUE(store_->size(sha, kB)->has_value());
  EXPECT_EQ(count("SELECT COUNT(*) FROM blobs"), 1);
  EXPECT_EQ(count("SELECT COUNT(*) FROM blob_owners"), 2);
  if (postgres())
    EXPECT_EQ(count("SELECT COUNT(DISTINCT key) FROM chunks"), 1) << "one copy of the bytes";
  else
    EXPECT_EQ(std::distance(std::filesystem::recursive_directory_iterator(dir_.path + "/blobs"),
                            std::filesystem::recursive_directory_iterator()),
              2)
        << "one directory, one file";
  EXPECT_EQ(*store_->read(sha, 0, bytes.size()), bytes);
}

TEST_P(StoreTest, UploadsResumeOnAnyReplicaAndAreCheckedAndPerOwner) {
  std::string bytes(2 * 1024 * 1024 + 100, 'x');
  for (size_t i = 0; i < bytes.size(); i += 7) bytes[i] = static_cast<char>(i);
  std::string sha = wire::sha256Hex(bytes);
  {
    auto up = store_->beginUpload(kA.id, sha, bytes.size(), 0);
    ASSERT_TRUE(up.isOk()) << up.status().toString();
    ASSERT_TRUE((*up)->append(bytes.substr(0, 1 << 20)).isOk());
  }  // the stream broke
  auto other = replica();
  EXPECT_EQ(*other->partialSize(kA.id, sha), 1u << 20);
  EXPECT_EQ(*other->partialSize(kB.id, sha), 0u) << "B sees nothing of A's upload";
  EXPECT_EQ(other->beginUpload(kA.id, sha, bytes.size(), 2 << 20).status().code(), StatusCode::kFailedPrecondition);
  auto up = other->beginUpload(kA.id, sha, bytes.size(), 1 << 20);
  ASSERT_TRUE(up.isOk()) << up.status().toString();
  ASSERT_TRUE((*up)->append(bytes.substr(1 << 20, 1 << 20)).isOk());
  EXPECT_EQ((*up)->finish().code(), StatusCode::kInvalidArgument) << "100 bytes missing";
  ASSERT_TRUE((*up)->append(bytes.substr(2 << 20)).isOk());
  EXPECT_EQ((*up)->append("more").code(), StatusCode::kInvalidArgument) << "past the declared size";
  ASSERT_TRUE((*up)->finish().isOk());
  EXPECT_EQ(*store_->read(sha, 0, bytes.size()), bytes);
  EXPECT_EQ(*store_->partialSize(kA.id, sha), 0u);
  // Bytes that do not hash to the declared sha256 are refused and dropped.
  std::string wrong = std::string(64, '0');
  auto bad = store_->beginUpload(kB.id, wrong, 1000, 0);
  ASSERT_TRUE(bad.isOk());
  ASSERT_TRUE((*bad)->append(std::string(1000, 'z')).isOk());
  Status st = (*bad)->finish();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("sha256"), std::string::npos) << st.message();
  EXPECT_FALSE(store_->size(wrong, kAdmin)->has_value());
  // Resuming at a smaller offset drops the tail.
  std::string s2 = bytes.substr(0, 300'000);
  std::string sha2 = wire::sha256Hex(s2);
  {
    auto u = store_->beginUpload(kA.id, sha2, s2.size(), 0);
    ASSERT_TRUE((*u)->append(s2.substr(0, 200'000)).isOk());
  }
  auto u = other->beginUpload(kA.id, sha2, s2.size(), 150'000);
  ASSERT_TRUE(u.isOk());
  EXPECT_EQ(*other->partialSize(kA.id, sha2), 150'000u);
  ASSERT_TRUE((*u)->append(s2.substr(150'000)).isOk());
  ASSERT_TRUE((*u)->finish().isOk());
  EXPECT_EQ(*store_->read(sha2, 0, s2.size()), s2);
}

TEST_P(StoreTest, TheCollectorDeletesWhatNoJobUsesAfterTheRetention) {
  std::string junk(1'000'000, 'j'), used = "mesh bytes", artifact = "artifact bytes";
  std::string junk_sha = *store_->put(kA.id, junk);
  std::string used_sha = *store_->put(kA.id, used);
  JobRecord rec = job("j-1", kA.id);
  rec.mesh_blob_id = used_sha;
  insert(rec);
  {  // a partial upload, abandoned
    auto up = store_->beginUpload(kB.id, std::string(64, 'e'), 200'000, 0);
    ASSERT_TRUE((*up)->append(std::string(100'000, 'p')).isOk());
  }
  auto kept = store_->collectBlobs(3600);
  ASSERT_TRUE(kept.isOk()) << kept.status().toString();
  EXPECT_EQ(kept->blobs, 0);
  EXPECT_EQ(kept->uploads, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto gone = replica()->collectBlobs(0.02);
  ASSERT_TRUE(gone.isOk()) << gone.status().toString();
  EXPECT_EQ(gone->blobs, 1) << "the blob no job uses";
  EXPECT_EQ(gone->uploads, 1);
  EXPECT_EQ(gone->bytes, junk.size() + 100'000);
  EXPECT_FALSE(store_->size(junk_sha, kAdmin)->has_value());
  EXPECT_EQ(store_->read(junk_sha, 0, 10).status().code(), StatusCode::kNotFound) << "its bytes are gone";
  EXPECT_EQ(*store_->partialSize(kB.id, std::string(64, 'e')), 0u);
  EXPECT_TRUE(store_->size(used_sha, kA)->has_value()) << "the job's mesh stays";
  // The job ends with an artifact; once the job is past its retention both blobs go.
  JobRecord c = claim(*store_, "r1");
  std::string art_sha = *store_->put(kA.id, artifact);
  ASSERT_TRUE(store_->finish("r1", {c.id, c.attempt}, {JobState::kSucceeded, "", "", {{"result.glb", art_sha, 14}}, {}})
                  .isOk());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(store_->collectBlobs(0.02)->blobs, 0) << "a finished job's blobs stay with the job";
  EXPECT_EQ(*store_->collectJobs(0.02), 1);
  auto last = store_->collectBlobs(0.02);
  ASSERT_TRUE(last.isOk());
  EXPECT_EQ(last->blobs, 2);
  EXPECT_EQ(count("SELECT COUNT(*) FROM blobs"), 0);
  EXPECT_EQ(count("SELECT COUNT(*) FROM blob_owners"), 0);
  EXPECT_EQ(count("SELECT COUNT(*) FROM job_blobs"), 0);
}

TEST_P(StoreTest, MigrationsApplyOnceWhenReplicasOpenTogether) {
  TempDir fresh;
  if (postgres()) {
    pqxx::connection c(pg_->url());
    pqxx::nontransaction w(c);
    w.exec0("CREATE DATABASE fresh");
  }
  std::atomic<int> opened{0};
  std::vector<int> versions(4, 0);
  std::vector<std::thread> ts;
  for (int t = 0; t < 4; ++t)
    ts.emplace_back([&, t] {
      auto s = postgres() ? makePostgresStore({pg_->url("fresh"), 2, 3}) : openSqliteStore(fresh.path);
      if (!s) return;
      if (Status st = (*s)->open(); !st) return;
      versions[t] = (*s)->schemaVersion();
      ++opened;
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(opened, 4);
  EXPECT_GT(versions[0], 0);
  for (int v : versions) EXPECT_EQ(v, versions[0]);
  EXPECT_EQ(count("SELECT COUNT(*) FROM schema_migrations", "fresh", fresh.path), versions[0]);
  EXPECT_EQ(count("SELECT COUNT(DISTINCT version) FROM schema_migrations", "fresh", fresh.path), versions[0]);
}

INSTANTIATE_TEST_SUITE_P(Stores, StoreTest, testing::Values(Kind::kSqlite, Kind::kPostgres),
                         [](testing::TestParamInfo<Kind> const& i) {
                           return i.param == Kind::kSqlite ? "Sqlite" : "Postgres";
                         });

}  // namespace
}  // namespace sigparam::server
