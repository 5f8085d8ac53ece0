// The C++ SDK against real sigparam-server processes on loopback ports: remote = local bake byte for
// byte, concurrency with a small queue, kill -9 and restart, cancel latency, the installed CMake
// package in a separate consumer project, and the CLI's remote commands (health, jobs, bake --server).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "client/sdk_testing.h"
#include "server/server_process.h"
#include "sigparam/client/client.h"
#include "sigparam/pipeline/bake.h"

namespace sc = sigparam::client;
using sigparam::test::artifact;
using sigparam::test::mushroom;
using sigparam::test::ServerProcess;
using sigparam::test::TempDir;
using sigparam::test::dataPath;
using sigparam::test::readAll;
using sigparam::test::withoutSeconds;

namespace {

std::unique_ptr<sc::Client> connect(std::string const& addr) { return sigparam::test::connectSdk(addr); }

sigparam::BakeOptions small() {
  sigparam::BakeOptions o;
  o.size = 64;
  return o;
}

// A job that runs for seconds (for cancel / kill tests).
sc::SubmitRequest longJob(sc::Client& c) { return sigparam::test::lionHeadRequest(c, 1024); }

bool waitState(sc::Client& c, std::string const& id, sc::JobState s, double seconds) {
  auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    auto j = c.getJob(id);
    if (j && j->state == s) return true;
    if (j && sc::isTerminal(j->state)) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// Bakes `in` with `o` locally and through `c`: every artifact of the local bake equals the remote
// one (report.json but for its timings). Returns the remote job's id ("" when a bake failed).
std::string expectRemoteEqualsLocal(sc::Client& c, sigparam::BakeInputs const& in, sigparam::BakeOptions const& o) {
  auto local = sigparam::bake(in, o);
  EXPECT_TRUE(local.isOk()) << local.status().toString();
  std::string id;
  auto remote = c.bake(in, o, {}, &id);
  EXPECT_TRUE(remote.isOk()) << remote.status().toString();
  if (!local.isOk() || !remote.isOk()) return "";
  EXPECT_EQ(remote->artifacts.size(), local->artifacts.size());
  for (sigparam::BakeArtifact const& a : local->artifacts) {
    if (a.name == "report.json") {
      EXPECT_EQ(withoutSeconds(artifact(*remote, a.name)), withoutSeconds(a.bytes));
    } else {
      EXPECT_EQ(artifact(*remote, a.name), a.bytes) << a.name;
    }
  }
  return id;
}

// A server of its own on loopback bakes `in` with `o` as the core does locally (every artifact the
// same, expectRemoteEqualsLocal) and lists exactly `names` as the job's artifacts, each fetchable;
// the job's record, for its stored options.
std::optional<sc::JobInfo> remoteJobEqualsLocal(sigparam::BakeInputs const& in, sigparam::BakeOptions const& o,
                                                std::set<std::string> const& names) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  std::string const id = expectRemoteEqualsLocal(*c, in, o);
  EXPECT_FALSE(id.empty());
  if (id.empty()) return std::nullopt;
  auto j = c->getJob(id);
  EXPECT_TRUE(j.isOk()) << j.status().toString();
  if (!j.isOk()) return std::nullopt;
  std::set<std::string> listed;
  for (sc::ArtifactInfo const& a : j->artifacts) listed.insert(a.name);
  EXPECT_EQ(listed, names);
  for (std::string const& name : names) EXPECT_TRUE(c->fetch(id, name).isOk()) << name;
  return std::move(j).value();
}

}  // namespace

TEST(Client, RemoteBakeEqualsLocalBakeByteForByte) {
  auto in = mushroom();
  auto local = sigparam::bake(in, small());
  ASSERT_TRUE(local.isOk()) << local.status().toString();
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  std::vector<std::string> stages;
  std::string id;
  auto remote = c->bake(in, small(), [&](sigparam::Progress const& p) {
    if (stages.empty() || stages.back() != p.stage) stages.push_back(p.stage);
    return true;
  }, &id);
  ASSERT_TRUE(remote.isOk()) << remote.status().toString();
  EXPECT_EQ(artifact(*remote, "result.glb"), artifact(*local, "result.glb"));
  EXPECT_EQ(artifact(*remote, "texture.png"), artifact(*local, "texture.png"));
  EXPECT_EQ(artifact(*remote, "preview.png"), artifact(*local, "preview.png"));
  // The reports agree but for the measured stage durations.
  EXPECT_EQ(withoutSeconds(artifact(*remote, "report.json")), withoutSeconds(artifact(*local, "report.json")));
  EXPECT_GE(stages.size(), 3u);
  // The job record carries the artifacts' hashes; a finished job cannot be cancelled.
  auto j = c->getJob(id);
  ASSERT_TRUE(j.isOk());
  EXPECT_EQ(j->state, sc::JobState::kSucceeded);
  EXPECT_EQ(j->artifacts.size(), 4u);  // result.glb, texture.png, preview.png, report.json
  auto cancel = c->cancel(id);
  EXPECT_EQ(cancel.status().code(), sigparam::StatusCode::kFailedPrecondition);
  EXPECT_EQ(c->cancel("j-unknown").status().code(), sigparam::StatusCode::kNotFound);
  EXPECT_EQ(c->getJob("j-unknown").status().code(), sigparam::StatusCode::kNotFound);
}

// A .gltf with an external buffer and image (tests/assets): the SDK packs it with its files into one
// GLB before the upload (BakeInputs::mesh_dir), and the server's bake equals the local one, which
// reads the files in place. Without the folder the bytes name a file the server does not have: the
// submission is refused with the URI named.
TEST(Client, GltfWithItsFilesRemoteEqualsLocal) {
  sigparam::BakeInputs in;
  in.mesh_bytes = readAll(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/scene.gltf");
  in.mesh_name = "scene.gltf";
  in.mesh_dir = SIGPARAM_GLTF_ASSETS_DIR;
  auto local = sigparam::bake(in, small());
  ASSERT_TRUE(local.isOk()) << local.status().toString();
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  auto remote = c->bake(in, small());
  ASSERT_TRUE(remote.isOk()) << remote.status().toString();
  EXPECT_EQ(artifact(*remote, "result.glb"), artifact(*local, "result.glb"));
  EXPECT_EQ(artifact(*remote, "texture.png"), artifact(*local, "texture.png"));
  EXPECT_EQ(withoutSeconds(artifact(*remote, "report.json")), withoutSeconds(artifact(*local, "report.json")));
  in.mesh_dir.clear();
  auto refused = c->bake(in, small());
  EXPECT_EQ(refused.status().code(), sigparam::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("buffer 0: external URI 'scene.bin' refused"), std::string::npos)
      << refused.status().message();
}

// `sigparam bake scene.gltf --server`: the CLI packs the .gltf with its files, and the artifacts
// equal a local bake's.
TEST(Client, CliRemoteBakeOfAGltfEqualsTheLocalOne) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  std::string const args = std::string(SIGPARAM_CLI_PATH) + " bake " + SIGPARAM_GLTF_ASSETS_DIR +
                           "/scene.gltf --size 64 -q -o ";
  std::string const log = dir.path + "/log.txt";
  ASSERT_EQ(std::system((args + dir.path + "/remote --server " + server.address() + " > " + log + " 2>&1").c_str()), 0)
      << readAll(log);
  ASSERT_EQ(std::system((args + dir.path + "/local > " + log + " 2>&1").c_str()), 0) << readAll(log);
  for (char const* f : {"result.glb", "texture.png"})
    EXPECT_EQ(readAll(dir.path + "/remote/" + f), readAll(dir.path + "/local/" + f)) << f;
  EXPECT_EQ(withoutSeconds(readAll(dir.path + "/remote/report.json")),
            withoutSeconds(readAll(dir.path + "/local/report.json")));
}

// uv (keep / repack) travels through the SDK, the proto and the job record: a target with UVs of its
// own (a geometric-stretch bake's result.glb) baked onto them remotely equals the local bake.
TEST(Client, KeptAndRepackedUvsRemoteEqualLocal) {
  auto in = mushroom();
  sigparam::BakeOptions authored = small();
  authored.metric = "stretch";
  authored.preview = false;
  auto laid_out = sigparam::bake(in, authored);
  ASSERT_TRUE(laid_out.isOk()) << laid_out.status().toString();
  in.mesh_bytes = artifact(*laid_out, "result.glb");
  in.mesh_name = "mushroom-authored.glb";
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  for (std::string const uv : {"keep", "repack"}) {
    sigparam::BakeOptions o = small();
    o.uv = uv;
    std::string const id = expectRemoteEqualsLocal(*c, in, o);
    ASSERT_FALSE(id.empty()) << uv;
    auto j = c->getJob(id);
    ASSERT_TRUE(j.isOk());
    EXPECT_EQ(j->options.uv, uv);
    auto fetched = c->fetch(id, "report.json");
    ASSERT_TRUE(fetched.isOk()) << fetched.status().toString();
    EXPECT_EQ(nlohmann::json::parse(*fetched)["uv"], uv);
  }
  // A target without TEXCOORD_0 is refused when the job runs, with the reason.
  sigparam::BakeOptions o = small();
  o.uv = "keep";
  auto refused = c->bake(mushroom(), o);
  EXPECT_EQ(refused.status().code(), sigparam::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("TEXCOORD_0"), std::string::npos) << refused.status().message();
}

// maps travel through the SDK, the proto and the job record: a bake of two maps in one atlas
// (tests/assets mushroom-high-textured.glb as the source) has the same artifacts remotely, and
// the job lists each texture.
TEST(Client, SeveralMapsRemoteEqualLocal) {
  auto in = mushroom();
  in.signal_bytes = readAll(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/mushroom-high-textured.glb");
  in.signal_name = "mushroom-high-textured.glb";
  sigparam::BakeOptions o = small();
  o.maps = "normal,basecolor";
  auto j = remoteJobEqualsLocal(
      in, o, {"result.glb", "texture-normal.png", "texture-basecolor.png", "preview.png", "report.json"});
  ASSERT_TRUE(j);
  EXPECT_EQ(j->options.maps, "normal,basecolor");
}

// atlas_per travels through the SDK, the proto and the job record: the two-material scene
// (tests/assets scene.glb) with one atlas per material has the same artifacts remotely, and the
// job lists each material's texture.
TEST(Client, AtlasPerMaterialRemoteEqualsLocal) {
  sigparam::BakeInputs in;
  in.mesh_bytes = readAll(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/scene.glb");
  in.mesh_name = "scene.glb";
  sigparam::BakeOptions o = small();
  o.atlas_per = "material";
  auto j = remoteJobEqualsLocal(
      in, o, {"result.glb", "texture-material0.png", "texture-material1.png", "preview.png", "report.json"});
  ASSERT_TRUE(j);
  EXPECT_EQ(j->options.atlas_per, "material");
}

// chart_count travels through the SDK, the proto and the job record: mushroom at 64² with a chart
// budget (fewer charts than the default's 101) has the same artifacts remotely.
TEST(Client, ChartBudgetRemoteEqualsLocal) {
  sigparam::BakeOptions o = small();
  o.size = 64;
  o.chart_count = "budget";
  auto j = remoteJobEqualsLocal(mushroom(), o, {"result.glb", "texture.png", "preview.png", "report.json"});
  ASSERT_TRUE(j);
  EXPECT_EQ(j->options.chart_count, "budget");
}

// tune_stretch_fraction travels through the SDK, the proto, the server's resolution and its SQLite
// job record, and the tuned bake is the same on the server as locally.
TEST(Client, TunedStretchFractionRemoteEqualsLocal) {
  auto in = mushroom();
  sigparam::BakeOptions o = small();
  o.size = 128;
  o.tune_stretch_fraction = true;
  auto local = sigparam::bake(in, o);
  ASSERT_TRUE(local.isOk()) << local.status().toString();
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  std::string id;
  std::vector<std::string> stages;
  auto remote = c->bake(in, o, [&](sigparam::Progress const& p) {
    if (stages.empty() || stages.back() != p.stage) stages.push_back(p.stage);
    return true;
  }, &id);
  ASSERT_TRUE(remote.isOk()) << remote.status().toString();
  EXPECT_EQ(artifact(*remote, "texture.png"), artifact(*local, "texture.png"));
  EXPECT_EQ(artifact(*remote, "result.glb"), artifact(*local, "result.glb"));
  nlohmann::json rep = nlohmann::json::parse(artifact(*remote, "report.json"));
  ASSERT_TRUE(rep.contains("stretch_fraction_tuning"));
  EXPECT_EQ(rep["stretch_fraction_tuning"]["tries"].size(), std::size(sigparam::kTuneStretchFractions));
  EXPECT_NE(std::find(stages.begin(), stages.end(), "tune"), stages.end());
  auto j = c->getJob(id);
  ASSERT_TRUE(j.isOk());
  EXPECT_TRUE(j->options.tune_stretch_fraction);
  // Refused at submit when combined with an explicit λ.
  o.stretch_fraction = 0.05;
  auto refused = c->bake(in, o);
  EXPECT_EQ(refused.status().code(), sigparam::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("tune_stretch_fraction"), std::string::npos)
      << refused.status().message();
}

TEST(Client, FourClientsFortyJobsTwoWorkersSmallQueue) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--workers", "2", "--queue-size", "4", "--max-jobs-per-client", "0"});
  auto in = mushroom();
  {  // upload once so the 40 submissions race only on the queue
    auto c = connect(server.address());
    ASSERT_TRUE(c->upload(in.mesh_bytes).isOk());
    ASSERT_TRUE(c->upload(in.signal_bytes).isOk());
  }
  std::mutex mu;
  std::map<std::string, int> outcome;  // SUCCEEDED / FAILED / RESOURCE_EXHAUSTED / other
  std::vector<std::string> accepted;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      auto c = connect(server.address());
      auto mesh = c->upload(in.mesh_bytes);
      auto sig = c->upload(in.signal_bytes);
      std::vector<std::string> mine;
      for (int k = 0; k < 10; ++k) {
        sc::SubmitRequest r;
        r.mesh_blob_id = mesh->blob_id;
        r.mesh_name = in.mesh_name;
        r.signal_blob_id = sig->blob_id;
        r.signal_name = in.signal_name;
        r.options = small();
        r.request_id = "c" + std::to_string(t) + "-" + std::to_string(k);
        auto s = c->submit(r);
        std::lock_guard lock(mu);
        if (s) {
          mine.push_back(s->job.id);
          accepted.push_back(s->job.id);
        } else if (s.status().code() == sigparam::StatusCode::kResourceExhausted) {
          ++outcome["RESOURCE_EXHAUSTED"];
        } else {
          ++outcome["other: " + s.status().toString()];
        }
      }
      for (auto const& id : mine) {
        auto j = c->watch(id);
        std::lock_guard lock(mu);
        ++outcome[j ? sc::jobStateName(j->state) : "watch failed: " + j.status().toString()];
      }
    });
  }
  for (auto& t : threads) t.join();
  long rss = server.peakRssKiB();
  int total = 0;
  for (auto const& [k, n] : outcome) {
    std::cout << "[40 jobs] " << k << ": " << n << "\n";
    total += n;
  }
  std::cout << "[40 jobs] server peak RSS (VmHWM): " << rss << " KiB\n";
  EXPECT_EQ(total, 40) << "every submission is accounted for";
  EXPECT_EQ(outcome["SUCCEEDED"] + outcome["RESOURCE_EXHAUSTED"], 40);
  EXPECT_GE(outcome["SUCCEEDED"], 6) << "2 running + 4 queued at least";
  EXPECT_GT(rss, 0);
  EXPECT_LT(rss, 1024 * 1024) << "peak RSS over 1 GiB";
  // None lost: every accepted job is listed, SUCCEEDED, with its artifacts.
  auto c = connect(server.address());
  auto page = c->listJobs(1000);
  ASSERT_TRUE(page.isOk());
  EXPECT_EQ(page->jobs.size(), accepted.size());
  for (auto const& j : page->jobs) EXPECT_EQ(j.state, sc::JobState::kSucceeded) << j.id << " " << j.error_message;
}

TEST(Client, KillDashNineThenRestartLosesNothing) {
  TempDir dir;
  std::string data = dir.path + "/data";
  auto server = std::make_unique<ServerProcess>(data, std::vector<std::string>{"--workers", "1"});
  auto c = connect(server->address());
  // A finished job first.
  std::string done_id;
  auto first = c->bake(mushroom(), small(), {}, &done_id);
  ASSERT_TRUE(first.isOk()) << first.status().toString();
  // Then a long job that runs and two more queued behind it.
  sc::SubmitRequest lr = longJob(*c);
  lr.options.size = 512;
  auto running = c->submit(lr);
  ASSERT_TRUE(running.isOk()) << running.status().toString();
  auto up_mesh = c->upload(mushroom().mesh_bytes);
  auto up_sig = c->upload(mushroom().signal_bytes);
  std::vector<std::string> ids = {running->job.id};
  for (int k = 0; k < 2; ++k) {
    sc::SubmitRequest r;
    r.mesh_blob_id = up_mesh->blob_id;
    r.mesh_name = "mushroom-low.glb";
    r.signal_blob_id = up_sig->blob_id;
    r.signal_name = "mushroom-high.glb";
    r.options = small();
    r.options.seed = 10 + k;
    auto s = c->submit(r);
    ASSERT_TRUE(s.isOk());
    ids.push_back(s->job.id);
  }
  ASSERT_TRUE(waitState(*c, ids[0], sc::JobState::kRunning, 30));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server->kill(SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server->start();  // same data dir (a new port: reconnection on one port is tested below)
  auto c2 = connect(server->address());
  for (auto const& id : ids) {
    auto j = c2->watch(id);
    ASSERT_TRUE(j.isOk()) << j.status().toString();
    EXPECT_TRUE(j->state == sc::JobState::kSucceeded ||
                (j->state == sc::JobState::kFailed && !j->error_message.empty()))
        << id << " " << sc::jobStateName(j->state);
    std::cout << "[kill -9] " << id << " -> " << sc::jobStateName(j->state) << " attempt " << j->attempt
              << (j->error_message.empty() ? "" : " (" + j->error_message + ")") << "\n";
  }
  auto again = c2->getJob(ids[0]);
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(again->attempt, 2) << "the interrupted job ran again";
  // Artifacts finished before the kill are byte-identical.
  auto glb = c2->fetch(done_id, "result.glb");
  auto png = c2->fetch(done_id, "texture.png");
  auto rep = c2->fetch(done_id, "report.json");
  ASSERT_TRUE(glb.isOk() && png.isOk() && rep.isOk());
  EXPECT_EQ(*glb, artifact(*first, "result.glb"));
  EXPECT_EQ(*png, artifact(*first, "texture.png"));
  EXPECT_EQ(*rep, artifact(*first, "report.json"));
}

TEST(Client, WatchReconnectsAcrossAServerRestartOnTheSamePort) {
  TempDir dir;
  int port = sigparam::test::freeLoopbackPort();
  std::string data = dir.path + "/data";
  std::vector<std::string> args = {"--listen", "127.0.0.1:" + std::to_string(port)};
  auto server = std::make_unique<ServerProcess>(data, args);
  std::string addr = "127.0.0.1:" + std::to_string(port);
  auto c = connect(addr);
  auto r = longJob(*c);
  r.options.size = 256;
  auto s = c->submit(r);
  ASSERT_TRUE(s.isOk());
  ASSERT_TRUE(waitState(*c, s->job.id, sc::JobState::kRunning, 30));
  std::atomic<bool> saw_running{false};
  std::thread restarter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    server->kill(SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server->start();
  });
  int messages = 0;
  auto j = c->watch(s->job.id, [&](sc::JobInfo const& info, bool) {
    ++messages;
    if (info.state == sc::JobState::kRunning) saw_running = true;
    return true;
  });
  restarter.join();
  ASSERT_TRUE(j.isOk()) << j.status().toString();
  EXPECT_TRUE(sc::isTerminal(j->state));
  EXPECT_TRUE(saw_running);
  EXPECT_EQ(j->attempt, 2);
}

TEST(Client, CancelStopsARunningJobWithinOneSecond) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  auto r = longJob(*c);
  auto s = c->submit(r);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  std::string id = s->job.id;
  ASSERT_TRUE(waitState(*c, id, sc::JobState::kRunning, 30));
  // Cancel inside the optimizer (the longest stage) when it gets there within 20 s.
  for (int i = 0; i < 2000; ++i) {
    auto j = c->getJob(id);
    if (!j || j->state != sc::JobState::kRunning || j->progress.stage == "param") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto before = c->getJob(id);
  ASSERT_TRUE(before.isOk());
  ASSERT_EQ(before->state, sc::JobState::kRunning) << "the job ended before it could be cancelled";
  auto t0 = std::chrono::steady_clock::now();
  auto cr = c->cancel(id);
  ASSERT_TRUE(cr.isOk()) << cr.status().toString();
  auto fin = c->watch(id);
  double latency = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(fin.isOk());
  std::cout << "[cancel] stage " << before->progress.stage << ": CANCELLED after " << latency * 1000 << " ms\n";
  EXPECT_EQ(fin->state, sc::JobState::kCancelled);
  EXPECT_LT(latency, 1.0);
  EXPECT_EQ(c->cancel(id).status().code(), sigparam::StatusCode::kFailedPrecondition);
  // A queued job is cancelled at once.
  auto a = c->submit(r);
  auto b = c->submit(r);
  ASSERT_TRUE(a.isOk() && b.isOk());
  auto cb = c->cancel(b->job.id);
  ASSERT_TRUE(cb.isOk());
  EXPECT_EQ(cb->state, sc::JobState::kCancelled);
  ASSERT_TRUE(c->cancel(a->job.id).isOk());
}

TEST(Client, InstalledPackageBuildsAConsumerThatBakesOnALiveServer) {
  TempDir dir;
  std::string cmake = SIGPARAM_CMAKE_COMMAND;
  std::string prefix = dir.path + "/prefix";
  std::string log = dir.path + "/log.txt";
  auto run = [&](std::string const& cmd) {
    int rc = std::system((cmd + " >> " + log + " 2>&1").c_str());
    return rc;
  };
  ASSERT_EQ(run(cmake + " --install " + SIGPARAM_BUILD_DIR + " --component sdk --prefix " + prefix), 0)
      << readAll(log);
  ASSERT_EQ(run(cmake + " -S " + SIGPARAM_CONSUMER_DIR + " -B " + dir.path + "/build -G Ninja -DCMAKE_BUILD_TYPE=Release" +
                " -DCMAKE_PREFIX_PATH=" + prefix),
            0)
      << readAll(log);
  ASSERT_EQ(run(cmake + " --build " + dir.path + "/build"), 0) << readAll(log);
  ServerProcess server(dir.path + "/data");
  ASSERT_EQ(run(dir.path + "/build/consumer " + server.address() + " " + dataPath("mushroom-low.glb") + " " +
                dataPath("mushroom-high.glb") + " " + dir.path + "/out"),
            0)
      << readAll(log);
  EXPECT_EQ(readAll(dir.path + "/out/result.glb").substr(0, 4), "glTF");
  // A .gltf with its external buffer and image, as target and as signal: packed by the installed SDK.
  std::string const gltf = std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/scene.gltf";
  ASSERT_EQ(run(dir.path + "/build/consumer " + server.address() + " " + gltf + " " + gltf + " " + dir.path + "/gltf"),
            0)
      << readAll(log);
  EXPECT_EQ(readAll(dir.path + "/gltf/result.glb").substr(0, 4), "glTF");
}

TEST(Client, CliHealthExitCode) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  std::string cli = SIGPARAM_CLI_PATH;
  EXPECT_EQ(std::system((cli + " health --server " + server.address() + " > /dev/null").c_str()), 0);
  EXPECT_EQ(std::system((cli + " health --service liveness --server " + server.address() + " > /dev/null").c_str()), 0);
  EXPECT_NE(std::system((cli + " health --service no-such-service --server " + server.address() + " > /dev/null 2>&1").c_str()), 0);
  int dead = sigparam::test::freeLoopbackPort();
  EXPECT_NE(std::system((cli + " health --server 127.0.0.1:" + std::to_string(dead) + " > /dev/null 2>&1").c_str()), 0);
}

TEST(Client, TlsAndMutualTls) {
  TempDir dir;
  auto gen = [&](std::string const& name) {
    std::string cmd = "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost"
                      " -addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout " +
                      dir.path + "/" + name + "-key.pem -out " + dir.path + "/" + name + "-cert.pem > /dev/null 2>&1";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(gen("server"), 0);
  ASSERT_EQ(gen("client"), 0);
  std::string d = dir.path + "/";
  ServerProcess server(d + "data", {"--tls-cert", d + "server-cert.pem", "--tls-key", d + "server-key.pem",
                                    "--tls-client-ca", d + "client-cert.pem"});
  sc::ClientOptions o;
  o.server = server.address();
  o.max_retries = 0;
  o.tls_ca_pem = readAll(d + "server-cert.pem");
  {  // TLS without a client certificate: the handshake is refused.
    auto c = sc::Client::connect(o);
    ASSERT_TRUE(c.isOk());
    EXPECT_FALSE((*c)->healthServing().isOk());
  }
  o.tls_cert_pem = readAll(d + "client-cert.pem");
  o.tls_key_pem = readAll(d + "client-key.pem");
  auto c = sc::Client::connect(o);
  ASSERT_TRUE(c.isOk());
  auto h = (*c)->healthServing();
  ASSERT_TRUE(h.isOk()) << h.status().toString();
  EXPECT_TRUE(*h);
  EXPECT_EQ((*c)->getJob("j-none").status().code(), sigparam::StatusCode::kNotFound);
  sc::ClientOptions plain;
  plain.server = server.address();
  plain.max_retries = 0;
  auto p = sc::Client::connect(plain);
  EXPECT_FALSE((*p)->healthServing().isOk()) << "plaintext against a TLS server";
}

TEST(Client, CliJobsCommands) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  auto in = mushroom();
  auto mesh = c->upload(in.mesh_bytes);
  ASSERT_TRUE(mesh.isOk());
  sc::SubmitRequest r;
  r.mesh_blob_id = mesh->blob_id;
  r.mesh_name = in.mesh_name;
  r.options = small();
  r.options.signal_kind = "normal";
  auto s = c->submit(r);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  auto fin = c->watch(s->job.id);
  ASSERT_TRUE(fin.isOk());
  std::string cli = std::string(SIGPARAM_CLI_PATH) + " ";
  std::string srv = " --server " + server.address();
  std::string out = dir.path + "/out.txt";
  auto run = [&](std::string const& args) { return std::system((cli + args + srv + " > " + out + " 2>&1").c_str()); };
  EXPECT_EQ(run("jobs list"), 0);
  EXPECT_NE(readAll(out).find(s->job.id), std::string::npos) << readAll(out);
  EXPECT_EQ(run("jobs show " + s->job.id), 0);
  EXPECT_NE(readAll(out).find(sc::jobStateName(fin->state)), std::string::npos) << readAll(out);
  // The record's owner and its one attempt, as JSON.
  nlohmann::json shown = nlohmann::json::parse(readAll(out));
  EXPECT_EQ(shown["owner"], "ip:127.0.0.1");
  ASSERT_EQ(shown["attempts"].size(), 1u) << readAll(out);
  EXPECT_EQ(shown["attempts"][0]["attempt"], 1);
  EXPECT_EQ(shown["attempts"][0]["outcome"], sc::jobStateName(fin->state));
  EXPECT_EQ(fin->attempts.size(), 1u);
  EXPECT_EQ(fin->owner, "ip:127.0.0.1");
  bool ok = fin->state == sc::JobState::kSucceeded;
  EXPECT_EQ(run("jobs watch --quiet " + s->job.id) == 0, ok) << readAll(out);
  if (ok) {
    EXPECT_EQ(run("jobs fetch -o " + dir.path + "/fetched " + s->job.id), 0) << readAll(out);
    // Every artifact the job lists, without naming them.
    for (char const* name : {"result.glb", "texture.png", "preview.png", "report.json"})
      EXPECT_EQ(readAll(dir.path + "/fetched/" + name).empty(), false) << name;
  }
  EXPECT_NE(run("jobs cancel " + s->job.id), 0);
  EXPECT_NE(readAll(out).find("FAILED_PRECONDITION"), std::string::npos) << readAll(out);
  EXPECT_NE(run("jobs show j-unknown"), 0);
  EXPECT_NE(readAll(out).find("NOT_FOUND"), std::string::npos) << readAll(out);
}

// Client::bakeToDirectory: the events arrive in order (the job id once submitted, then the job's
// states), returning false from the job event cancels the job, and the failure names the step.
TEST(Client, BakeToDirectoryEventsAndCancel) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  auto c = connect(server.address());
  sigparam::BakeInputs in;
  in.mesh_bytes = readAll(dataPath("lion-head-low.glb"));
  in.mesh_name = "lion-head-low.glb";
  in.signal_bytes = readAll(dataPath("lion-head-high.glb"));
  in.signal_name = "lion-head-high.glb";
  sigparam::BakeOptions o;
  o.size = 1024;
  std::string submitted_id;
  int events_before_submitted = 0, running_events = 0;
  sc::BakeEvents ev;
  ev.submitted = [&](std::string const& id) { submitted_id = id; };
  ev.job = [&](sc::JobInfo const& j, bool) {
    if (submitted_id.empty()) ++events_before_submitted;
    EXPECT_EQ(j.id, submitted_id);
    if (j.state == sc::JobState::kRunning) ++running_events;
    return j.state != sc::JobState::kRunning;  // cancel once it runs
  };
  sc::BakeFailure failure;
  std::string out = dir.path + "/out";
  auto r = c->bakeToDirectory(in, o, out, ev, &failure);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), sigparam::StatusCode::kCancelled) << r.status().toString();
  EXPECT_EQ(failure.step, sc::BakeStep::kJob);
  EXPECT_EQ(failure.job.id, submitted_id);
  EXPECT_EQ(failure.job.state, sc::JobState::kCancelled);
  EXPECT_EQ(events_before_submitted, 0);
  EXPECT_GE(running_events, 1);
  EXPECT_FALSE(std::filesystem::exists(out)) << "nothing is written for a job that did not succeed";
  // A refused submission fails at kSubmit, before any job exists.
  o.bits = 12;
  sc::BakeFailure refused;
  auto r2 = c->bakeToDirectory(in, o, out, {}, &refused);
  EXPECT_EQ(r2.status().code(), sigparam::StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.step, sc::BakeStep::kSubmit);
  EXPECT_TRUE(refused.job.id.empty());
}

// `sigparam bake --server`: the artifacts the job lists land in OUTDIR, byte-identical to a local
// bake's result.glb and texture.png; the messages and exit codes of each way it can end.
TEST(Client, CliRemoteBake) {
  TempDir dir;
  ServerProcess normal(dir.path + "/data");
  ServerProcess limited(dir.path + "/data-limited", {"--max-job-seconds", "0.05"});
  std::string cli = std::string(SIGPARAM_CLI_PATH) + " bake ";
  std::string log = dir.path + "/log.txt";
  auto run = [&](std::string const& args) {
    return std::system((cli + args + " > " + log + " 2>&1").c_str());
  };
  std::string mushroom =
      dataPath("mushroom-low.glb") + " --signal " + dataPath("mushroom-high.glb") + " --size 64";
  std::string remote = dir.path + "/remote", local = dir.path + "/local";
  ASSERT_EQ(run(mushroom + " --server " + normal.address() + " -o " + remote), 0) << readAll(log);
  std::string out = readAll(log);
  EXPECT_NE(out.find(" submitted to " + normal.address() + "\n"), std::string::npos) << out;
  EXPECT_NE(out.find(" SUCCEEDED: " + remote + "\n"), std::string::npos) << out;
  ASSERT_EQ(run(mushroom + " -q -o " + local), 0) << readAll(log);
  std::vector<std::string> files;
  for (auto const& e : std::filesystem::directory_iterator(remote))
    files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"preview.png", "report.json", "result.glb", "texture.png"}));
  EXPECT_EQ(readAll(remote + "/result.glb"), readAll(local + "/result.glb"));
  EXPECT_EQ(readAll(remote + "/texture.png"), readAll(local + "/texture.png"));
  // The server refuses the submission: exit 1, the gRPC code named.
  EXPECT_EQ(WEXITSTATUS(run(mushroom + " -q --bits 12 --server " + normal.address() + " -o " +
                            dir.path + "/x")),
            1);
  EXPECT_NE(readAll(log).find("sigparam: submit: INVALID_ARGUMENT: options.bits"),
            std::string::npos)
      << readAll(log);
  // The job FAILS on the server (over its time limit): exit 1, the job's state and error code.
  std::string lion = dataPath("lion-head-low.glb") + " --signal " + dataPath("lion-head-high.glb") +
                     " --size 1024";
  EXPECT_EQ(WEXITSTATUS(run(lion + " -q --server " + limited.address() + " -o " + dir.path + "/y")),
            1);
  EXPECT_NE(readAll(log).find(" FAILED: DEADLINE_EXCEEDED: "), std::string::npos) << readAll(log);
  EXPECT_FALSE(std::filesystem::exists(dir.path + "/y"));
  // An unreadable input: exit 2.
  EXPECT_EQ(WEXITSTATUS(run(dir.path + "/none.glb -q --server " + normal.address() + " -o " +
                            dir.path + "/z")),
            2);
  EXPECT_NE(readAll(log).find("sigparam: cannot read " + dir.path + "/none.glb"), std::string::npos)
      << readAll(log);
}

// Bearer tokens through the SDK and the CLI: no token is kUnauthenticated, an unknown one
// kPermissionDenied (sigparam's own codes, not FAILED_PRECONDITION), and `bake --server` without a
// token prints one status: "UNAUTHENTICATED: missing credentials ...".
TEST(Client, MissingAndUnknownTokensAreTheirOwnCodes) {
  TempDir dir;
  std::string tokens = dir.path + "/tokens";
  std::ofstream(tokens) << "secret-a\n";
  ServerProcess server(dir.path + "/data", {"--auth-tokens-file", tokens});
  auto none = connect(server.address());
  auto st = none->getJob("j-x");
  EXPECT_EQ(st.status().code(), sigparam::StatusCode::kUnauthenticated) << st.status().toString();
  sc::ClientOptions o;
  o.server = server.address();
  o.token = "secret-b";
  auto wrong = sc::Client::connect(o);
  ASSERT_TRUE(wrong.isOk());
  st = (*wrong)->getJob("j-x");
  EXPECT_EQ(st.status().code(), sigparam::StatusCode::kPermissionDenied) << st.status().toString();
  EXPECT_EQ(st.status().toString().rfind("PERMISSION_DENIED: unknown bearer token", 0), 0u)
      << st.status().toString();
  std::string log = dir.path + "/log.txt";
  std::string cmd = std::string("env -u SIGPARAM_TOKEN ") + SIGPARAM_CLI_PATH + " bake " +
                    dataPath("mushroom-low.glb") + " --size 64 -q --server " + server.address() +
                    " -o " + dir.path + "/out > " + log + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 1);
  std::string out = readAll(log);
  EXPECT_NE(out.find("sigparam: upload " + dataPath("mushroom-low.glb") +
                     ": UNAUTHENTICATED: missing credentials"),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("FAILED_PRECONDITION"), std::string::npos) << out;
}
