// A farm under test, through the C++ SDK: three sigparam-server replicas on one real PostgreSQL 15
// the test starts itself (farm.h). Sixty jobs from six clients, each submitted to one replica and
// watched and fetched through others, equal local bakes; kill -9 of a replica in the middle of its
// bakes, five times; PostgreSQL restarted under load; and health answers within a second through a
// burst of 30 clients x 3 jobs. Small jobs (mushroom at 64x64) and short leases keep it to minutes.
#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <pqxx/pqxx>
#include <random>
#include <set>
#include <thread>

#include "client/sdk_testing.h"
#include "server/farm.h"
#include "sigparam/client/client.h"
#include "sigparam/pipeline/bake.h"

namespace sc = sigparam::client;
using sigparam::test::dataPath;
using sigparam::test::Farm;
using sigparam::test::mushroom;
using sigparam::test::withoutSeconds;
using sigparam::test::readAll;
using sigparam::test::StoreKind;
using sigparam::test::TempDir;
using Clock = std::chrono::steady_clock;

namespace {

int64_t unixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::unique_ptr<sc::Client> connect(std::string const& addr, std::string const& token = "") {
  return sigparam::test::connectSdk(addr, token);
}

// Three kinds of small job, so that results are compared with the bake of their own options.
sigparam::BakeOptions variant(int k) {
  sigparam::BakeOptions o;
  o.size = 64;
  o.metric = k % 3 == 0 ? "linear" : k % 3 == 1 ? "constant" : "stretch";
  return o;
}

// Uploads the mushroom pair through c and submits a job of variant k.
sc::SubmitRequest mushroomRequest(sc::Client& c, int k) {
  auto in = mushroom();
  auto mesh = c.upload(in.mesh_bytes);
  auto sig = c.upload(in.signal_bytes);
  EXPECT_TRUE(mesh.isOk() && sig.isOk());
  sc::SubmitRequest r;
  r.mesh_blob_id = mesh ? mesh->blob_id : "";
  r.mesh_name = in.mesh_name;
  r.signal_blob_id = sig ? sig->blob_id : "";
  r.signal_name = in.signal_name;
  r.options = variant(k);
  return r;
}

// Per job: (SUCCEEDED attempts, attempts), from the database itself.
std::map<std::string, std::pair<int, int>> attemptsByJob(Farm& farm) {
  pqxx::connection c(farm.postgres()->url());
  pqxx::work w(c);
  std::map<std::string, std::pair<int, int>> out;
  for (auto const& row : w.exec("SELECT job_id, COUNT(*) FILTER (WHERE outcome = 'SUCCEEDED'), COUNT(*) FROM attempts "
                                "GROUP BY job_id"))
    out[row[0].c_str()] = {row[1].as<int>(), row[2].as<int>()};
  return out;
}

bool healthOf(std::string const& addr, std::string const& service, bool* serving) {
  sc::ClientOptions o;
  o.server = addr;
  o.max_retries = 0;
  o.rpc_timeout_seconds = 1;
  auto c = sc::Client::connect(o);
  if (!c) return false;
  auto h = (*c)->healthServing(service);
  if (!h) return false;
  *serving = *h;
  return true;
}

// Polls until pred() or the time is up.
bool eventually(double seconds, std::function<bool()> const& pred) {
  auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return pred();
}

}  // namespace

TEST(Farm, SixtyJobsFromSixClientsOnThreeReplicasEqualLocalBakes) {
  std::map<int, sigparam::BakeOutputs> local;
  for (int k = 0; k < 3; ++k) {
    auto out = sigparam::bake(mushroom(), variant(k));
    ASSERT_TRUE(out.isOk()) << out.status().toString();
    local[k] = std::move(*out);
  }
  TempDir dir;
  std::string tokens = dir.path + "/tokens";
  {
    std::ofstream f(tokens);
    for (int t = 0; t < 6; ++t) f << "client-" << t << "\n";
  }
  Farm farm(StoreKind::kPostgres, 3,
            {"--auth-tokens-file", tokens, "--queue-size", "100", "--max-jobs-per-client", "0", "--lease-seconds",
             "5", "--reaper-seconds", "1", "--heartbeat-seconds", "1"});
  auto t0 = Clock::now();
  struct Done {
    std::string id;
    int variant, submitted_to, watched_on, fetched_from;
    sc::JobInfo job;
    std::map<std::string, std::string> files;
    std::string error;
  };
  std::mutex mu;
  std::vector<Done> done;
  std::vector<std::thread> clients;
  for (int t = 0; t < 6; ++t)
    clients.emplace_back([&, t] {
      std::mt19937 rng(1000 + t);
      std::vector<std::unique_ptr<sc::Client>> via;
      for (int r = 0; r < 3; ++r) via.push_back(connect(farm.address(r), "client-" + std::to_string(t)));
      std::vector<Done> mine;
      for (int k = 0; k < 10; ++k) {
        Done d;
        d.variant = (t + k) % 3;
        d.submitted_to = static_cast<int>(rng() % 3);
        d.watched_on = (d.submitted_to + 1 + static_cast<int>(rng() % 2)) % 3;
        d.fetched_from = (d.submitted_to + 1 + static_cast<int>(rng() % 2)) % 3;
        sc::SubmitRequest req = mushroomRequest(*via[d.submitted_to], d.variant);
        req.request_id = "c" + std::to_string(t) + "-" + std::to_string(k);
        auto s = via[d.submitted_to]->submit(req);
        if (!s) d.error = "submit: " + s.status().toString();
        else d.id = s->job.id;
        mine.push_back(std::move(d));
      }
      for (Done& d : mine) {
        if (d.id.empty()) continue;
        auto fin = via[d.watched_on]->watch(d.id);
        if (!fin) {
          d.error = "watch: " + fin.status().toString();
          continue;
        }
        d.job = *fin;
        for (auto const& a : fin->artifacts) {
          auto bytes = via[d.fetched_from]->fetch(d.id, a.name);
          if (bytes) d.files[a.name] = *bytes;
          else d.error = "fetch " + a.name + ": " + bytes.status().toString();
        }
      }
      std::lock_guard lock(mu);
      for (auto& d : mine) done.push_back(std::move(d));
    });
  for (auto& c : clients) c.join();
  double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(done.size(), 60u);
  auto db = attemptsByJob(farm);
  std::map<std::string, int> by_replica;
  int attempts = 0;
  for (auto const& d : done) {
    SCOPED_TRACE(d.id + " (variant " + std::to_string(d.variant) + ")");
    ASSERT_TRUE(d.error.empty()) << d.error << "\n" << farm.logs();
    EXPECT_EQ(d.job.state, sc::JobState::kSucceeded) << d.job.error_code << ": " << d.job.error_message;
    int succeeded = 0;
    for (auto const& a : d.job.attempts) {
      succeeded += a.outcome == "SUCCEEDED";
      if (a.outcome == "SUCCEEDED") ++by_replica[a.replica];
    }
    attempts += static_cast<int>(d.job.attempts.size());
    EXPECT_EQ(succeeded, 1) << "completed exactly once";
    EXPECT_EQ(db[d.id].first, 1) << "one SUCCEEDED attempt in the database";
    EXPECT_EQ(db[d.id].second, static_cast<int>(d.job.attempts.size()));
    auto const& want = local[d.variant];
    EXPECT_EQ(d.files.at("result.glb"), *want.find("result.glb"));
    EXPECT_EQ(d.files.at("texture.png"), *want.find("texture.png"));
    EXPECT_EQ(withoutSeconds(d.files.at("report.json")), withoutSeconds(*want.find("report.json")));
  }
  std::cout << "[farm] 60 jobs, 6 clients, 3 replicas: " << seconds << " s (" << 60 / seconds << " jobs/s), "
            << attempts << " attempts; baked by";
  for (auto const& [r, n] : by_replica) std::cout << " " << r << ": " << n;
  std::cout << "\n";
  EXPECT_EQ(by_replica.size(), 3u) << "every replica baked";
}

// kill -9 of a replica while it bakes: the others claim its jobs again within the lease time +
// the reaper's period + the first backoff; none lost, none completed twice. Five trials.
TEST(Farm, KillDashNineOfAReplicaMidBakeFiveTrials) {
  double const lease = 2, reaper = 0.5, backoff = 0.5, kClaimSlack = 0.25;
  Farm farm(StoreKind::kPostgres, 3,
            {"--workers", "2", "--queue-size", "100", "--max-jobs-per-client", "0", "--lease-seconds", "2",
             "--reaper-seconds", "0.5", "--retry-backoff-seconds", "0.5", "--heartbeat-seconds", "0.5"});
  std::vector<std::unique_ptr<sc::Client>> via;
  for (int r = 0; r < 3; ++r) via.push_back(connect(farm.address(r)));
  sc::SubmitRequest lion = sigparam::test::lionHeadRequest(*via[0], 256);
  double worst = 0;
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    // Three jobs on six worker slots: whichever replica dies, the other two have room for its jobs.
    std::vector<std::string> ids;
    for (int k = 0; k < 3; ++k) {
      sc::SubmitRequest r = lion;
      r.options.seed = 100 * trial + k;
      auto s = via[k]->submit(r);
      ASSERT_TRUE(s.isOk()) << s.status().toString();
      ids.push_back(s->job.id);
    }
    // In the middle of the bakes: every job running, past loading.
    std::map<std::string, sc::JobInfo> seen;
    ASSERT_TRUE(eventually(60, [&] {
      for (auto const& id : ids) {
        auto j = via[trial % 3]->getJob(id);
        if (!j || j->state != sc::JobState::kRunning || j->progress.stage.empty() || j->progress.stage == "load")
          return false;
        seen[id] = *j;
      }
      return true;
    })) << farm.logs();
    std::string victim_name = seen[ids[0]].attempts.back().replica;
    int victim = victim_name.back() - '0';
    std::vector<std::string> victims_jobs;
    for (auto const& [id, j] : seen)
      if (j.attempts.back().replica == victim_name) victims_jobs.push_back(id);
    int64_t killed_ms = unixMs();
    farm.replica(victim).kill(SIGKILL);
    int survivor = (victim + 1) % 3;
    for (auto const& id : victims_jobs) {
      auto fin = via[survivor]->watch(id);
      ASSERT_TRUE(fin.isOk()) << fin.status().toString();
      EXPECT_EQ(fin->state, sc::JobState::kSucceeded) << fin->error_message;
      ASSERT_GE(fin->attempts.size(), 2u);
      auto const& first = fin->attempts[fin->attempts.size() - 2];
      auto const& again = fin->attempts.back();
      EXPECT_EQ(first.replica, victim_name);
      EXPECT_EQ(first.outcome, "LEASE_EXPIRED");
      EXPECT_NE(again.replica, victim_name);
      double delay = (again.start_time_ms - killed_ms) / 1000.0;
      worst = std::max(worst, delay);
      std::cout << "[kill -9] trial " << trial << ": " << id << " of " << victim_name << " claimed again by "
                << again.replica << " " << delay << " s after the kill (bound " << lease + reaper + backoff
                << " s + " << kClaimSlack << " s for the claim itself)\n";
      // The bound, plus the claim's own round trips and the scheduling of a loaded machine.
      EXPECT_LE(delay, lease + reaper + backoff + kClaimSlack) << farm.logs();
    }
    for (auto const& id : ids) {
      auto fin = via[survivor]->watch(id);
      ASSERT_TRUE(fin.isOk());
      EXPECT_EQ(fin->state, sc::JobState::kSucceeded) << id << ": " << fin->error_message;
    }
    auto db = attemptsByJob(farm);
    for (auto const& id : ids) EXPECT_EQ(db[id].first, 1) << id << " completed " << db[id].first << " times";
    farm.replica(victim).start();  // the same replica id, a new process
    via[victim] = connect(farm.address(victim));
  }
  std::cout << "[kill -9] worst re-claim " << worst << " s after the kill, bound " << lease + reaper + backoff << " s\n";
}

// A job running on one replica, watched through a second (its stages arrive) and cancelled
// through the third: the bake stops within a second (the cancel travels as a notification).
TEST(Farm, WatchAndCancelThroughOtherReplicas) {
  Farm farm(StoreKind::kPostgres, 3, {"--workers", "1", "--heartbeat-seconds", "0.5"});
  std::vector<std::unique_ptr<sc::Client>> via;
  for (int r = 0; r < 3; ++r) via.push_back(connect(farm.address(r)));
  auto ls = via[0]->submit(sigparam::test::lionHeadRequest(*via[0], 1024));
  ASSERT_TRUE(ls.isOk());
  std::string id = ls->job.id;
  int holder = -1;
  ASSERT_TRUE(eventually(60, [&] {
    auto j = via[0]->getJob(id);
    if (j && j->state == sc::JobState::kRunning) holder = j->attempts.back().replica.back() - '0';
    return holder >= 0;
  }));
  int watcher = (holder + 1) % 3, canceller = (holder + 2) % 3;
  std::vector<std::string> stages;
  Clock::time_point cancelled_at;
  bool cancel_sent = false;
  auto done = via[watcher]->watch(id, [&](sc::JobInfo const& j, bool) {
    if (j.state == sc::JobState::kRunning && !j.progress.stage.empty() &&
        (stages.empty() || stages.back() != j.progress.stage))
      stages.push_back(j.progress.stage);
    if (!cancel_sent && j.progress.stage == "param") {
      cancel_sent = true;
      cancelled_at = Clock::now();
      EXPECT_TRUE(via[canceller]->cancel(id).isOk());
    }
    return true;
  });
  double latency = std::chrono::duration<double>(Clock::now() - cancelled_at).count();
  ASSERT_TRUE(done.isOk()) << done.status().toString();
  ASSERT_TRUE(cancel_sent) << "the watch never saw the param stage";
  EXPECT_EQ(done->state, sc::JobState::kCancelled);
  EXPECT_EQ(done->attempts.back().outcome, "CANCELLED");
  EXPECT_GE(stages.size(), 3u) << "the watch on r" << watcher << " saw the stages of the bake on r" << holder;
  std::cout << "[cancel] running on r" << holder << ", watched through r" << watcher << " (" << stages.size()
            << " stages), cancelled through r" << canceller << ": CANCELLED after " << latency * 1000 << " ms\n";
  EXPECT_LT(latency, 1.0);
}

// PostgreSQL restarted under load: every replica reports NOT_SERVING on readiness (liveness stays
// SERVING), comes back by itself without a restart, and every job ends SUCCEEDED exactly once.
TEST(Farm, PostgresRestartedUnderLoad) {
  Farm farm(StoreKind::kPostgres, 3,
            {"--workers", "1", "--queue-size", "100", "--max-jobs-per-client", "0", "--lease-seconds", "3",
             "--reaper-seconds", "0.5", "--retry-backoff-seconds", "0.5", "--store-check-seconds", "0.25",
             "--heartbeat-seconds", "0.5"});
  std::vector<std::unique_ptr<sc::Client>> via;
  for (int r = 0; r < 3; ++r) via.push_back(connect(farm.address(r)));
  std::vector<std::string> ids;
  for (int k = 0; k < 12; ++k) {
    sc::SubmitRequest r = mushroomRequest(*via[k % 3], k);
    r.options.size = k % 2 ? 128 : 64;
    auto s = via[k % 3]->submit(r);
    ASSERT_TRUE(s.isOk()) << s.status().toString();
    ids.push_back(s->job.id);
  }
  std::vector<pid_t> pids;
  for (int r = 0; r < 3; ++r) pids.push_back(farm.replica(r).pid());
  ASSERT_TRUE(eventually(30, [&] {
    auto j = via[0]->getJob(ids[3]);
    return j && j->state != sc::JobState::kQueued;
  }));
  auto down = Clock::now();
  farm.postgres()->stop("fast");
  for (int r = 0; r < 3; ++r) {
    bool serving = true;
    EXPECT_TRUE(eventually(10, [&] { return healthOf(farm.address(r), "", &serving) && !serving; }))
        << "r" << r << " still SERVING without its database";
    bool alive = false;
    EXPECT_TRUE(healthOf(farm.address(r), "liveness", &alive) && alive) << "liveness follows the process only";
  }
  double to_not_serving = std::chrono::duration<double>(Clock::now() - down).count();
  std::this_thread::sleep_for(std::chrono::seconds(4));  // longer than the lease: bakes lose theirs
  farm.postgres()->start();
  auto up = Clock::now();
  for (int r = 0; r < 3; ++r) {
    bool serving = false;
    EXPECT_TRUE(eventually(30, [&] { return healthOf(farm.address(r), "", &serving) && serving; }))
        << "r" << r << " did not come back\n" << farm.logs();
  }
  double to_serving = std::chrono::duration<double>(Clock::now() - up).count();
  for (int r = 0; r < 3; ++r) EXPECT_EQ(farm.replica(r).pid(), pids[r]) << "r" << r << " was restarted";
  int reclaimed = 0;
  for (auto const& id : ids) {
    auto fin = via[1]->watch(id);
    ASSERT_TRUE(fin.isOk()) << fin.status().toString() << "\n" << farm.logs();
    EXPECT_EQ(fin->state, sc::JobState::kSucceeded) << id << ": " << fin->error_message;
    reclaimed += fin->attempts.size() > 1;
  }
  auto db = attemptsByJob(farm);
  for (auto const& id : ids) EXPECT_EQ(db[id].first, 1) << id;
  std::cout << "[postgres restart] all replicas NOT_SERVING " << to_not_serving << " s after the stop, SERVING "
            << to_serving << " s after the start; 12 jobs SUCCEEDED once each, " << reclaimed
            << " of them run again after a lost lease\n";
}

// 30 clients x 3 jobs at once on one server (--workers 2): `sigparam health` (a new process and
// connection each time, as a probe does) answers SERVING within 1 s every time.
TEST(Farm, HealthAnswersWithinOneSecondThroughABurstOfThirtyClients) {
  Farm farm(StoreKind::kSqlite, 1, {"--workers", "2", "--queue-size", "200", "--max-jobs-per-client", "0"});
  std::string addr = farm.address(0);
  std::atomic<bool> burst_over{false};
  std::vector<double> latencies;
  int failures = 0;
  std::thread prober([&] {
    TempDir out;
    while (!burst_over) {
      auto t = Clock::now();
      int rc = std::system((std::string(SIGPARAM_CLI_PATH) + " health --server " + addr + " > " + out.path +
                            "/h.txt 2>&1")
                               .c_str());
      double s = std::chrono::duration<double>(Clock::now() - t).count();
      latencies.push_back(s);
      if (rc != 0 || s >= 1.0) {
        ++failures;
        std::cout << "[health] " << s << " s: " << readAll(out.path + "/h.txt");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::atomic<int> succeeded{0};
  std::vector<std::thread> clients;
  for (int t = 0; t < 30; ++t)
    clients.emplace_back([&, t] {
      auto c = connect(addr);
      std::vector<std::string> ids;
      for (int k = 0; k < 3; ++k) {
        sc::SubmitRequest r = mushroomRequest(*c, t + k);
        auto s = c->submit(r);
        if (s) ids.push_back(s->job.id);
      }
      for (auto const& id : ids) {
        auto fin = c->watch(id);
        if (!fin || fin->state != sc::JobState::kSucceeded) continue;
        bool fetched = true;
        for (auto const& a : fin->artifacts) fetched &= c->fetch(id, a.name).isOk();
        succeeded += fetched;
      }
    });
  for (auto& c : clients) c.join();
  burst_over = true;
  prober.join();
  EXPECT_EQ(succeeded, 90);
  ASSERT_GE(latencies.size(), 10u) << "too few probes to say";
  std::sort(latencies.begin(), latencies.end());
  std::cout << "[health] " << latencies.size() << " probes through the burst: median " << latencies[latencies.size() / 2]
            << " s, max " << latencies.back() << " s, " << failures << " over 1 s or failed\n";
  EXPECT_EQ(failures, 0);
  EXPECT_LT(latencies.back(), 1.0);
}
