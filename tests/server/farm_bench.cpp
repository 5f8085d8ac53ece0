// farm_bench: the numbers of docs/BENCHMARKS.md, "The farm". Prints
//  1. jobs per second of a farm of 1, 2, 3 ... replicas on one PostgreSQL (and of one server on
//     SQLite): small jobs (mushroom-low with mushroom-high's normals at 64x64), submitted by
//     --clients threads round-robin over the replicas, from the first submission to the last job
//     SUCCEEDED;
//  2. the store's cost per job, in-process: the store calls one job makes (insert, claim, five
//     progress writes, a renewal, three artifacts, finish, a read), on SQLite and on PostgreSQL,
//     both flushing every commit to disk.
// Usage: farm_bench [--replicas 1,2,3] [--jobs 60] [--clients 6] [--workers 1] [--store-jobs 200]
// It starts its own PostgreSQL 15 (tests/server/postgres_process.h) and servers.
#include <sys/sysinfo.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "server/farm.h"
#include "server/raw_client.h"
#include "sql_store.h"

using sigparam::test::Conn;
using sigparam::test::dataPath;
using sigparam::test::Farm;
using sigparam::test::readAll;
using sigparam::test::StoreKind;
using Clock = std::chrono::steady_clock;
namespace v1 = sigparam::v1;
namespace ss = sigparam::server;

namespace {

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

std::string machine() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::ostringstream o;
  o << std::thread::hardware_concurrency() << " cores (" << model << "), load average " << load[0] << " "
    << load[1] << " " << load[2];
  return o.str();
}

// Jobs per second of `jobs` small jobs on the farm.
double throughput(Farm& farm, int jobs, int clients) {
  std::string mesh, signal;
  {
    Conn c(farm.address(0));
    if (!c.upload(readAll(dataPath("mushroom-low.glb")), &mesh).ok() ||
        !c.upload(readAll(dataPath("mushroom-high.glb")), &signal).ok())
      throw std::runtime_error("upload failed");
  }
  std::atomic<int> next{0}, failed{0};
  auto t0 = Clock::now();
  std::vector<std::thread> ts;
  for (int t = 0; t < clients; ++t)
    ts.emplace_back([&, t] {
      std::vector<std::unique_ptr<Conn>> via;
      for (int r = 0; r < farm.size(); ++r) via.push_back(std::make_unique<Conn>(farm.address(r)));
      std::vector<std::pair<int, std::string>> mine;
      for (int k; (k = next++) < jobs;) {
        v1::SubmitJobRequest req;
        req.set_request_id("bench-" + std::to_string(k));
        req.set_mesh_blob_id(mesh);
        req.set_mesh_name("mushroom-low.glb");
        req.set_signal_blob_id(signal);
        req.mutable_options()->set_size(64);
        req.mutable_options()->set_seed(k);
        v1::SubmitJobResponse resp;
        int r = k % farm.size();
        if (!via[r]->submit(req, &resp).ok()) {
          ++failed;
          continue;
        }
        mine.emplace_back(r, resp.job().id());
      }
      for (auto const& [r, id] : mine)
        if (via[(r + 1) % farm.size()]->waitDone(id, 600).state() != v1::JOB_STATE_SUCCEEDED) ++failed;
    });
  for (auto& t : ts) t.join();
  double s = seconds(t0, Clock::now());
  if (failed) throw std::runtime_error(std::to_string(failed) + " job(s) did not succeed");
  return jobs / s;
}

// Milliseconds of store calls per job, over n jobs.
void storeCost(ss::SqlStore& store, std::string const& name, int n) {
  std::string mesh = readAll(dataPath("mushroom-low.glb"));
  std::string art(50'000, 'a');
  ss::Caller owner{"token:bench", false};
  auto sha = store.put(owner.id, mesh);
  if (!sha) throw std::runtime_error(sha.status().toString());
  double insert = 0, claim = 0, progress = 0, artifacts = 0, finish = 0, read = 0;
  auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    ss::JobRecord rec;
    rec.id = "j-bench-" + name + "-" + std::to_string(i);
    rec.owner = owner.id;
    rec.request_id = "r" + std::to_string(i);
    rec.mesh_blob_id = *sha;
    rec.mesh_name = "mushroom-low.glb";
    auto a = Clock::now();
    auto in = store.insert(rec, {1'000'000, 0});
    auto b = Clock::now();
    auto c = store.claim("bench", 30);
    auto d = Clock::now();
    if (!in || !c || !c->job) throw std::runtime_error("insert/claim failed");
    ss::Lease lease{c->job->id, c->job->attempt};
    for (char const* stage : {"load", "signal", "charts", "param", "bake"})
      if (!store.saveProgress("bench", lease, {stage, 0.5, 1, 0, ""}, 30)) throw std::runtime_error("progress");
    if (!store.renew("bench", {lease}, 30)) throw std::runtime_error("renew");
    auto e = Clock::now();
    std::vector<ss::ArtifactRecord> arts;
    for (char const* a_name : {"result.glb", "texture.png", "report.json"}) {
      art[0] = static_cast<char>(i);
      art[1] = a_name[0];
      auto s = store.put(owner.id, art);
      if (!s) throw std::runtime_error(s.status().toString());
      arts.push_back({a_name, *s, art.size()});
    }
    auto f = Clock::now();
    if (!store.finish("bench", lease, {ss::JobState::kSucceeded, "", "", arts, {}})) throw std::runtime_error("finish");
    auto g = Clock::now();
    if (!store.get(rec.id, owner)) throw std::runtime_error("get");
    auto h = Clock::now();
    insert += seconds(a, b), claim += seconds(b, d), progress += seconds(d, e), artifacts += seconds(e, f),
        finish += seconds(f, g), read += seconds(g, h);
  }
  double total = seconds(t0, Clock::now());
  auto ms = [n](double s) { return 1000 * s / n; };
  std::printf("store %-10s %7.2f ms/job  (insert %.2f, claim %.2f, 5 progress + renew %.2f, 3 artifacts of 50 kB %.2f, "
              "finish %.2f, get %.2f) over %d jobs\n",
              name.c_str(), ms(total), ms(insert), ms(claim), ms(progress), ms(artifacts), ms(finish), ms(read), n);
}

// PostgreSQL as durable as the SQLite store (synchronous=FULL): every commit flushed. (The tests'
// server runs with fsync=off.)
constexpr char kDurable[] = "-c fsync=on -c synchronous_commit=on";

std::vector<int> parseList(std::string const& s) {
  std::vector<int> out;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) out.push_back(std::stoi(x));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> replicas = {1, 2, 3};
  int jobs = 60, clients = 6, workers = 1, store_jobs = 200;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i], v = argv[i + 1];
    if (k == "--replicas") replicas = parseList(v);
    else if (k == "--jobs") jobs = std::stoi(v);
    else if (k == "--clients") clients = std::stoi(v);
    else if (k == "--workers") workers = std::stoi(v);
    else if (k == "--store-jobs") store_jobs = std::stoi(v);
    else {
      std::cerr << "usage: farm_bench [--replicas 1,2,3] [--jobs 60] [--clients 6] [--workers 1] [--store-jobs 200]\n";
      return 2;
    }
  }
  try {
    std::cout << "machine: " << machine() << "\n";
    std::vector<std::string> args = {"--workers", std::to_string(workers), "--queue-size", "100000",
                                     "--max-jobs-per-client", "0"};
    {
      Farm one(StoreKind::kSqlite, 1, args);
      std::printf("sqlite     1 replica : %6.2f jobs/s (%d jobs, %d clients, --workers %d)\n", throughput(one, jobs, clients),
                  jobs, clients, workers);
    }
    for (int n : replicas) {
      Farm farm(StoreKind::kPostgres, n, args, kDurable);
      std::printf("postgres   %d replica%s: %6.2f jobs/s (%d jobs, %d clients, --workers %d)\n", n, n == 1 ? " " : "s",
                  throughput(farm, jobs, clients), jobs, clients, workers);
    }
    sigparam::test::TempDir dir;
    auto sqlite = ss::openSqliteStore(dir.path);
    if (!sqlite) throw std::runtime_error(sqlite.status().toString());
    storeCost(**sqlite, "sqlite", store_jobs);
    sigparam::test::PostgresProcess pg(kDurable);
    auto postgres = ss::makePostgresStore({pg.url(), 4, 3});
    if (!postgres || !(*postgres)->open()) throw std::runtime_error("cannot open the PostgreSQL store");
    storeCost(**postgres, "postgres", store_jobs);
    std::cout << "machine: " << machine() << "\n";
  } catch (std::exception const& e) {
    std::cerr << "farm_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
