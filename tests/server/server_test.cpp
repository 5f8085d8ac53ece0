// sigparam-server through the raw gRPC stubs: uploads (resume, limits, malformed streams), mesh
// validation at submit, status codes, auth, paging, idempotency, draining, metrics.
#include <arpa/inet.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <sstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "server/raw_client.h"
#include "server/server_process.h"
#include "sigparam/v1/sigparam.grpc.pb.h"
#include "sigparam/wire/sha256.h"

namespace v1 = sigparam::v1;
using sigparam::test::Conn;
using sigparam::test::ServerProcess;
using sigparam::test::TempDir;
using sigparam::test::dataPath;
using sigparam::test::readAll;
using sigparam::wire::sha256Hex;

namespace {

// A GLB with one triangle primitive: float32 positions, uint32 indices.
std::string makeGlb(std::vector<float> const& pos, std::vector<uint32_t> const& idx) {
  std::string bin(reinterpret_cast<char const*>(pos.data()), pos.size() * 4);
  size_t ioff = bin.size();
  bin.append(reinterpret_cast<char const*>(idx.data()), idx.size() * 4);
  std::string json = R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":)" + std::to_string(bin.size()) +
                     R"(}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" +
                     std::to_string(ioff) + R"(},{"buffer":0,"byteOffset":)" + std::to_string(ioff) +
                     R"(,"byteLength":)" + std::to_string(idx.size() * 4) +
                     R"(}],"accessors":[{"bufferView":0,"componentType":5126,"count":)" +
                     std::to_string(pos.size() / 3) +
                     R"(,"type":"VEC3"},{"bufferView":1,"componentType":5125,"count":)" +
                     std::to_string(idx.size()) +
                     R"(,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<char const*>(&v), 4); };
  uint32_t total = 12 + 8 + json.size() + 8 + bin.size();
  return u32(0x46546C67) + u32(2) + u32(total) + u32(json.size()) + u32(0x4E4F534A) + json + u32(bin.size()) +
         u32(0x004E4942) + bin;
}

// A tetrahedron (closed, valid).
std::vector<float> tetPositions() { return {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}; }
std::vector<uint32_t> tetIndices() { return {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}; }

void setU32(std::string& s, size_t at, uint32_t v) { std::memcpy(s.data() + at, &v, 4); }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

TEST(Server, HealthServingAndHelpListsEveryFlag) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  Conn c(server.address());
  EXPECT_TRUE(c.serving());
  EXPECT_TRUE(c.serving("liveness"));
  EXPECT_TRUE(c.serving("sigparam.v1.Sigparam"));
  std::string help_file = dir.path + "/help.txt";
  ASSERT_EQ(std::system((std::string(SIGPARAM_SERVER_PATH) + " --help > " + help_file).c_str()), 0);
  std::string help = readAll(help_file);
  for (char const* flag : {"--listen", "--data-dir", "--store", "--store-pool-size", "--replica-id", "--workers",
                           "--queue-size", "--max-jobs-per-client", "--max-blob-bytes", "--max-faces",
                           "--max-texture-size", "--max-job-seconds", "--max-attempts", "--lease-seconds",
                           "--reaper-seconds", "--retry-backoff-seconds", "--job-retention-seconds",
                           "--blob-retention-seconds", "--collect-seconds", "--store-check-seconds", "--worker-nice",
                           "--io-threads", "--heartbeat-seconds", "--drain-seconds", "--metrics-port",
                           "--metrics-address", "--tls-cert", "--tls-key", "--tls-client-ca", "--admin-subject",
                           "--auth-tokens-file", "--log-level", "--port-file"})
    EXPECT_NE(help.find(flag), std::string::npos) << flag;
}

TEST(Server, UploadIsContentAddressedResumableAndChecked) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--max-blob-bytes", "4194304"});
  Conn c(server.address());
  std::string bytes(2'500'000, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  std::string sha = sha256Hex(bytes);
  std::string const mib(1 << 20, 'x');

  // First attempt: one 1 MiB chunk, then the stream ends early -> INVALID_ARGUMENT, bytes kept.
  v1::UploadBlobResponse r;
  auto st = c.uploadRaw(bytes.size(), sha, 0, {bytes.substr(0, 1 << 20)}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::QueryUploadRequest q;
    q.set_sha256(sha);
    v1::QueryUploadResponse qr;
    ASSERT_TRUE(c.stub->QueryUpload(&ctx, q, &qr).ok());
    EXPECT_EQ(qr.received_bytes(), 1u << 20);
    EXPECT_FALSE(qr.complete());
  }
  // Resume at a wrong offset -> FAILED_PRECONDITION.
  st = c.uploadRaw(bytes.size(), sha, 2 << 20, {bytes.substr(2 << 20)}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
  // Resume at the held offset -> OK.
  st = c.uploadRaw(bytes.size(), sha, 1 << 20, {bytes.substr(1 << 20, 1 << 20), bytes.substr(2 << 20)}, &r);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(r.blob_id(), sha);
  EXPECT_FALSE(r.already_present());
  // Again: already present.
  st = c.uploadRaw(bytes.size(), sha, 0, {}, &r);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(r.already_present());

  // Malformed streams.
  std::string small = bytes.substr(0, 300'000);
  std::string ssha = sha256Hex(small);
  st = c.uploadRaw(small.size(), ssha, 0, {small.substr(0, 1000), small.substr(1000)}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << "short chunk in the middle";
  EXPECT_NE(st.error_message().find("chunk"), std::string::npos) << st.error_message();
  std::string big = bytes.substr(0, (1 << 20) + 10);
  st = c.uploadRaw(big.size(), sha256Hex(big), 0, {big}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << "chunk over 1 MiB";
  EXPECT_NE(st.error_message().find("1 MiB"), std::string::npos) << st.error_message();
  st = c.uploadRaw(small.size(), std::string(64, 'a'), 0, {small}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << "hash mismatch";
  EXPECT_NE(st.error_message().find("sha256"), std::string::npos) << st.error_message();
  st = c.uploadRaw(small.size(), "not-a-hash", 0, {small}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  st = c.uploadRaw(10, ssha, 0, {small}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << "more bytes than declared";
  // A 2 GiB declared upload is over --max-blob-bytes: a quota, RESOURCE_EXHAUSTED.
  st = c.uploadRaw(2ull << 30, ssha, 0, {}, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("max-blob-bytes"), std::string::npos) << st.error_message();
  {  // no header at all
    grpc::ClientContext ctx;
    c.prep(ctx);
    auto w = c.stub->UploadBlob(&ctx, &r);
    v1::UploadBlobRequest m;
    m.set_chunk("abc");
    w->Write(m);
    w->WritesDone();
    EXPECT_EQ(w->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  EXPECT_TRUE(c.serving());
}

// SubmitJob keeps to cheap checks on its thread: a GLB whose 20-byte header is wrong is refused at
// once; a mesh that needs the full parse to be found malformed is accepted, and its job FAILS with
// INVALID_ARGUMENT when a worker loads it. Either way the message names the problem and the server
// keeps serving.
TEST(Server, MalformedMeshesAreInvalidArgumentAtSubmitOrInTheirJob) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  Conn c(server.address());
  std::string good = readAll(dataPath("mushroom-low.glb"));
  ASSERT_GT(good.size(), 1000u);
  std::string truncated = good.substr(0, good.size() / 2);
  std::string bad_chunk = good;
  setU32(bad_chunk, 12, 0x7ffffff0u);  // JSON chunk length far past the end
  std::string huge_declared = good;
  setU32(huge_declared, 8, 0x80000000u);  // header: total length 2 GiB
  std::vector<uint32_t> oob = tetIndices();
  oob[4] = 99;
  std::vector<float> nan_pos = tetPositions();
  nan_pos[4] = std::nanf("");
  struct Case {
    char const* what;
    std::string bytes;
    std::vector<char const*> any_of;  // the message names the problem (one of these, lower case)
    bool at_submit;                   // refused by SubmitJob (else: the job fails)
  };
  std::vector<Case> cases = {
      {"truncated GLB", truncated, {"truncated", "length"}, true},
      {"bad chunk length", bad_chunk, {"chunk"}, true},
      {"2 GB declared size", huge_declared, {"length", "truncated"}, true},
      {"not glTF", std::string("solid cube\nfacet normal 0 0 1\n") + std::string(200, 'z'), {"not gltf", "gltf"}, true},
      {"indices out of range", makeGlb(tetPositions(), oob), {"out of range"}, false},
      {"NaN position", makeGlb(nan_pos, tetIndices()), {"nan", "finite"}, false},
  };
  for (auto const& cs : cases) {
    std::string blob;
    ASSERT_TRUE(c.upload(cs.bytes, &blob).ok()) << cs.what;
    v1::SubmitJobRequest req;
    req.set_mesh_blob_id(blob);
    req.set_mesh_name("mesh.glb");
    req.mutable_options()->set_size(64);
    v1::SubmitJobResponse resp;
    auto st = c.submit(req, &resp);
    std::string m = lower(st.error_message());
    if (cs.at_submit) {
      EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << cs.what << ": " << st.error_message();
      EXPECT_NE(m.find("mesh_blob_id"), std::string::npos) << cs.what << ": " << st.error_message();
    } else {
      ASSERT_TRUE(st.ok()) << cs.what << ": " << st.error_message();
      v1::Job j = c.waitDone(resp.job().id(), 60);
      EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED) << cs.what << ": " << j.DebugString();
      EXPECT_EQ(j.error().code(), "INVALID_ARGUMENT") << cs.what;
      m = lower(j.error().message());
      EXPECT_NE(m.find("mesh.glb"), std::string::npos) << cs.what << ": " << j.error().message();
    }
    bool named = false;
    for (char const* k : cs.any_of) named |= m.find(k) != std::string::npos;
    EXPECT_TRUE(named) << cs.what << ": " << m;
    std::cout << "[malformed] " << cs.what << (cs.at_submit ? " -> SubmitJob " : " -> job FAILED ") << m << "\n";
    EXPECT_TRUE(c.serving()) << "after " << cs.what;
  }
  // The valid mesh is accepted.
  std::string blob;
  ASSERT_TRUE(c.upload(good, &blob).ok());
  v1::SubmitJobRequest req;
  req.set_mesh_blob_id(blob);
  req.mutable_options()->set_size(64);
  v1::SubmitJobResponse resp;
  auto st = c.submit(req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(c.serving());
}

TEST(Server, StatusCodesForUnknownAndBadRequests) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--max-texture-size", "1024"});
  Conn c(server.address());
  v1::Job j;
  EXPECT_EQ(c.getJob("j-nope", &j).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(c.cancel("j-nope", &j).error_code(), grpc::StatusCode::NOT_FOUND);
  {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::ReadArtifactRequest r;
    r.set_job_id("j-nope");
    r.set_name("result.glb");
    auto rd = c.stub->ReadArtifact(&ctx, r);
    v1::ArtifactChunk ch;
    while (rd->Read(&ch)) {
    }
    EXPECT_EQ(rd->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::WatchJobRequest r;
    r.set_job_id("j-nope");
    auto rd = c.stub->WatchJob(&ctx, r);
    v1::WatchJobResponse m;
    while (rd->Read(&m)) {
    }
    EXPECT_EQ(rd->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
  }
  v1::SubmitJobRequest req;
  v1::SubmitJobResponse resp;
  req.set_mesh_blob_id(std::string(64, 'a'));
  auto st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
  req.set_mesh_blob_id("xyz");
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("mesh_blob_id"), std::string::npos) << st.error_message();

  std::string blob;
  ASSERT_TRUE(c.upload(readAll(dataPath("mushroom-low.glb")), &blob).ok());
  req.set_mesh_blob_id(blob);
  req.mutable_options()->set_bits(12);
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("options.bits"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_bits();
  req.mutable_options()->set_metric("quadratic");
  st = c.submit(req, &resp);
  EXPECT_NE(st.error_message().find("options.metric"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_metric();
  // The server applies the bake's own rules (validateBakeOptions): a λ that would let flat-signal
  // triangles collapse is refused at submit time, not after a worker has run the job.
  for (double lambda : {0.0, 0.0005, 101.0}) {
    req.mutable_options()->set_stretch_fraction(lambda);
    st = c.submit(req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << lambda;
    EXPECT_NE(st.error_message().find("options.stretch_fraction"), std::string::npos)
        << st.error_message();
  }
  req.mutable_options()->set_stretch_fraction(0.05);
  req.mutable_options()->set_tune_stretch_fraction(true);
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("tune_stretch_fraction"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_stretch_fraction();
  req.mutable_options()->set_metric("stretch");
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("tune_stretch_fraction"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_metric();
  req.mutable_options()->clear_tune_stretch_fraction();
  // A material slot the signal kind cannot fill, and a malformed shot bound, are refused at submit.
  req.mutable_options()->set_signal_kind("color");
  req.mutable_options()->set_material_slot("orm");
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("options.material_slot"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_signal_kind();
  req.mutable_options()->clear_material_slot();
  req.mutable_options()->set_max_distance("5 %");
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("options.max_distance"), std::string::npos) << st.error_message();
  req.mutable_options()->clear_max_distance();
  // The bounds themselves are accepted (the server's own rule used to stop at 1).
  for (double lambda : {0.001, 1.5, 100.0}) {
    req.mutable_options()->set_stretch_fraction(lambda);
    req.mutable_options()->set_size(64);
    req.set_request_id("lambda-" + std::to_string(lambda));
    st = c.submit(req, &resp);
    EXPECT_TRUE(st.ok()) << lambda << ": " << st.error_message();
  }
  req.clear_request_id();
  req.mutable_options()->clear_size();
  req.mutable_options()->clear_stretch_fraction();
  req.mutable_options()->set_threads(300);
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("options.threads"), std::string::npos) << st.error_message();
  // 0 asks for the server's share of the cores; a larger request is capped to it.
  for (int asked : {0, 200}) {
    req.mutable_options()->set_threads(asked);
    req.mutable_options()->set_size(64);
    req.set_request_id("threads-" + std::to_string(asked));
    st = c.submit(req, &resp);
    ASSERT_TRUE(st.ok()) << asked << ": " << st.error_message();
    int const share = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    EXPECT_EQ(resp.job().options().threads(), share) << "asked " << asked << " (one worker)";
  }
  req.clear_request_id();
  req.mutable_options()->clear_size();
  req.mutable_options()->clear_threads();
  req.mutable_options()->set_size(4096);
  st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::ListJobsRequest lr;
    lr.set_page_token("garbage");
    v1::ListJobsResponse lresp;
    EXPECT_EQ(c.stub->ListJobs(&ctx, lr, &lresp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  EXPECT_TRUE(c.serving());
}

TEST(Server, BearerTokens) {
  TempDir dir;
  std::string tokens = dir.path + "/tokens";
  std::ofstream(tokens) << "# farm tokens\nsecret-one\n\nsecret-two\n";
  ServerProcess server(dir.path + "/data", {"--auth-tokens-file", tokens});
  v1::Job j;
  Conn none(server.address());
  auto st = none.getJob("j-x", &j);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << st.error_message();
  Conn bad(server.address(), "secret-three");
  st = bad.getJob("j-x", &j);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  std::string blob;
  EXPECT_EQ(bad.upload("abc", &blob).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  // The streaming RPCs refuse before they start, and the server stays up.
  v1::WatchJobResponse w;
  EXPECT_EQ(none.watchFirst("j-x", &w).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(bad.watchFirst("j-x", &w).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  std::string data;
  EXPECT_EQ(none.readArtifact("j-x", "result.glb", &data).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  Conn good(server.address(), "secret-two");
  EXPECT_EQ(good.getJob("j-x", &j).error_code(), grpc::StatusCode::NOT_FOUND);  // authenticated
  EXPECT_TRUE(none.serving());  // health needs no token
}

TEST(Server, SubmitIsIdempotentAndListJobsPages) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--queue-size", "100"});
  Conn c(server.address());
  std::string blob;
  ASSERT_TRUE(c.upload(readAll(dataPath("mushroom-low.glb")), &blob).ok());
  std::set<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    v1::SubmitJobRequest req;
    req.set_request_id("req-" + std::to_string(i));
    req.set_mesh_blob_id(blob);
    req.mutable_options()->set_size(16);
    req.mutable_options()->set_metric("stretch");
    v1::SubmitJobResponse a, b;
    ASSERT_TRUE(c.submit(req, &a).ok());
    ASSERT_TRUE(c.submit(req, &b).ok());
    EXPECT_EQ(a.job().id(), b.job().id());
    EXPECT_FALSE(a.deduplicated());
    EXPECT_TRUE(b.deduplicated());
    ids.insert(a.job().id());
  }
  EXPECT_EQ(ids.size(), 5u);
  std::set<std::string> listed;
  std::string token;
  int pages = 0;
  do {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::ListJobsRequest lr;
    lr.set_page_size(2);
    lr.set_page_token(token);
    v1::ListJobsResponse resp;
    ASSERT_TRUE(c.stub->ListJobs(&ctx, lr, &resp).ok());
    EXPECT_LE(resp.jobs_size(), 2);
    for (auto const& j : resp.jobs()) listed.insert(j.id());
    token = resp.next_page_token();
    ++pages;
  } while (!token.empty() && pages < 10);
  EXPECT_EQ(pages, 3);
  EXPECT_EQ(listed, ids);
  for (auto const& id : ids) {
    v1::Job j = c.waitDone(id, 120);
    // Whether the core bakes this mesh is the core's business; the job must end either way.
    EXPECT_TRUE(j.state() == v1::JOB_STATE_SUCCEEDED || j.state() == v1::JOB_STATE_FAILED) << j.DebugString();
    if (j.state() == v1::JOB_STATE_FAILED) EXPECT_FALSE(j.error().message().empty());
  }
}

// GET /metrics from host:port; false when the connection is refused.
bool httpGet(char const* host, int port, std::string* body) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  ::inet_pton(AF_INET, host, &a.sin_addr);
  bool connected = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  if (connected) {
    std::string rq = "GET /metrics HTTP/1.0\r\nHost: " + std::string(host) + "\r\n\r\n";
    (void)!::write(fd, rq.data(), rq.size());
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fd, buf, sizeof buf)) > 0) body->append(buf, n);
  }
  ::close(fd);
  return connected;
}

std::string metricsBody(char const* host, int port) {
  std::string body;
  for (int attempt = 0; attempt < 50 && body.find("sigparam_queue_depth") == std::string::npos; ++attempt) {
    body.clear();
    if (!httpGet(host, port, &body)) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return body;
}

TEST(Server, MetricsEndpointServesPrometheusText) {
  TempDir dir;
  int mport = sigparam::test::freeLoopbackPort();
  ServerProcess server(dir.path + "/data", {"--metrics-port", std::to_string(mport)});
  Conn c(server.address());
  v1::Job j;
  (void)c.getJob("j-nope", &j);
  std::string body = metricsBody("127.0.0.1", mport);
  for (char const* m : {"sigparam_queue_depth", "sigparam_running_jobs", "sigparam_rpc_errors_total",
                        "sigparam_ready 1", "sigparam_leases_expired_total", "sigparam_collected_bytes_total"})
    EXPECT_NE(body.find(m), std::string::npos) << m << "\n" << body.substr(0, 2000);
}

// /metrics has neither TLS nor auth: it binds to the host of --listen (the whole 127.0.0.0/8 is
// loopback, so 127.0.0.2 reaches a socket bound to 0.0.0.0 but not one bound to 127.0.0.1), unless
// --metrics-address widens it.
TEST(Server, MetricsBindToTheListenAddressByDefault) {
  TempDir dir;
  int narrow = sigparam::test::freeLoopbackPort();
  ServerProcess server(dir.path + "/a", {"--listen", "127.0.0.1:0", "--metrics-port", std::to_string(narrow)});
  EXPECT_NE(metricsBody("127.0.0.1", narrow).find("sigparam_queue_depth"), std::string::npos);
  std::string body;
  EXPECT_FALSE(httpGet("127.0.0.2", narrow, &body)) << "/metrics answered on 127.0.0.2: " << body.substr(0, 200);
  int wide = sigparam::test::freeLoopbackPort();
  ServerProcess open(dir.path + "/b", {"--listen", "127.0.0.1:0", "--metrics-port", std::to_string(wide),
                                       "--metrics-address", "0.0.0.0"});
  EXPECT_NE(metricsBody("127.0.0.2", wide).find("sigparam_queue_depth"), std::string::npos)
      << "--metrics-address 0.0.0.0 listens on every address";
}

// Client strings reach log lines (the mesh name and the request id of every submission): none of
// them can end a line or start another one.
TEST(Server, AClientStringCannotForgeALogLine) {
  TempDir dir;
  ServerProcess server(dir.path + "/data");
  Conn c(server.address());
  std::string blob;
  ASSERT_TRUE(c.upload(readAll(dataPath("mushroom-low.glb")), &blob).ok());
  std::string forged = "2099-01-01T00:00:00.000 info [1] job=j-forged SUCCEEDED after 0.01s";
  v1::SubmitJobRequest req;
  req.set_mesh_blob_id(blob);
  req.set_mesh_name("x.glb\n" + forged);
  req.set_request_id("r\r\n" + forged + "\u2028" + forged);
  req.mutable_options()->set_size(16);
  req.mutable_options()->set_metric("stretch");
  v1::SubmitJobResponse resp;
  auto st = c.submit(req, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  req.set_request_id("again");
  req.mutable_options()->set_bits(12);  // refused: the refusal is logged with the request's strings
  v1::SubmitJobResponse refused;
  (void)c.submit(req, &refused);
  c.waitDone(resp.job().id(), 60);
  std::string log = server.log();
  std::istringstream lines(log);
  std::string line;
  int forged_lines = 0, escaped = 0;
  for (size_t at = log.find("\\n2099-01-01"); at != std::string::npos; at = log.find("\\n2099-01-01", at + 1))
    ++escaped;
  while (std::getline(lines, line)) {
    forged_lines += line.rfind("2099-", 0) == 0;
    EXPECT_EQ(line.find('\r'), std::string::npos) << line;
    EXPECT_EQ(line.find("\u2028"), std::string::npos) << line;
  }
  EXPECT_EQ(forged_lines, 0) << log;
  EXPECT_GE(escaped, 2) << "the mesh name and request id appear escaped:\n" << log;
}

// A blob no job uses (a 3 MB upload that is not glTF, say) and a partial upload are deleted after
// --blob-retention-seconds; a finished job after --job-retention-seconds, and then its blobs.
TEST(Server, UnusedBlobsAndOldJobsAreCollected) {
  TempDir dir;
  std::string data = dir.path + "/data";
  ServerProcess server(data, {"--blob-retention-seconds", "1", "--job-retention-seconds", "5",
                              "--collect-seconds", "0.2"});
  Conn c(server.address());
  auto query = [&](std::string const& sha) {
    grpc::ClientContext ctx;
    c.prep(ctx);
    v1::QueryUploadRequest q;
    q.set_sha256(sha);
    v1::QueryUploadResponse qr;
    EXPECT_TRUE(c.stub->QueryUpload(&ctx, q, &qr).ok());
    return qr;
  };
  std::string junk(3'000'000, 'j');
  std::string junk_id;
  ASSERT_TRUE(c.upload(junk, &junk_id).ok());
  // Checked at once: the retention (1 s) runs from the upload, whatever the job below takes.
  std::string junk_file = data + "/blobs/" + junk_id.substr(0, 2) + "/" + junk_id;
  EXPECT_TRUE(std::filesystem::exists(junk_file));
  EXPECT_TRUE(query(junk_id).complete());
  std::string mesh;
  ASSERT_TRUE(c.upload(readAll(dataPath("mushroom-low.glb")), &mesh).ok());
  v1::SubmitJobRequest req;
  req.set_mesh_blob_id(mesh);
  req.mutable_options()->set_size(64);
  req.mutable_options()->set_metric("stretch");
  v1::SubmitJobResponse resp;
  ASSERT_TRUE(c.submit(req, &resp).ok());
  v1::Job done = c.waitDone(resp.job().id(), 60);
  ASSERT_TRUE(done.state() == v1::JOB_STATE_SUCCEEDED) << done.DebugString();
  bool gone = false;
  for (int i = 0; i < 100 && !gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    gone = !std::filesystem::exists(junk_file);
  }
  EXPECT_TRUE(gone) << "the unused upload is still on disk";
  EXPECT_FALSE(query(junk_id).complete());
  EXPECT_TRUE(query(mesh).complete()) << "the job's mesh stays while the job exists";
  v1::Job j;
  EXPECT_TRUE(c.getJob(resp.job().id(), &j).ok());
  bool job_gone = false;
  for (int i = 0; i < 100 && !job_gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    job_gone = c.getJob(resp.job().id(), &j).error_code() == grpc::StatusCode::NOT_FOUND;
  }
  EXPECT_TRUE(job_gone) << "the job outlived --job-retention-seconds";
  bool artifacts_gone = false;
  std::string glb = done.artifacts(0).sha256();
  for (int i = 0; i < 100 && !artifacts_gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    artifacts_gone = !std::filesystem::exists(data + "/blobs/" + glb.substr(0, 2) + "/" + glb);
  }
  EXPECT_TRUE(artifacts_gone) << "the job's artifacts outlived it";
}

// Uploads lion-head-low/high and fills a request baking them at `size`; false if an upload failed.
bool lionHeadRequest(Conn& c, int size, v1::SubmitJobRequest* req) {
  std::string low, high;
  if (!c.upload(readAll(dataPath("lion-head-low.glb")), &low).ok()) return false;
  if (!c.upload(readAll(dataPath("lion-head-high.glb")), &high).ok()) return false;
  req->set_mesh_blob_id(low);
  req->set_mesh_name("lion-head-low.glb");
  req->set_signal_blob_id(high);
  req->mutable_options()->set_size(size);
  return true;
}

// The server executes itself again with glibc.malloc.hugetlb=1 where the kernel allows transparent
// huge pages (util/allocator.h): its environment then names the tunable, its log says so, and it
// serves a bake; a GLIBC_TUNABLES that names the tunable already (here opting out) is left as it is.
TEST(Server, ItsHeapIsOnTransparentHugePagesUnlessTheTunableIsSet) {
  std::string thp;
  std::getline(std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"), thp);
  bool const allowed = !thp.empty() && thp.find("[never]") == std::string::npos;
  auto environ_of = [](pid_t pid) {
    std::string env = readAll("/proc/" + std::to_string(pid) + "/environ");
    std::replace(env.begin(), env.end(), '\0', '\n');
    return env;
  };
  // GLIBC_TUNABLES as the test found it, restored however the test ends.
  struct Restore {
    bool had;
    std::string value;
    ~Restore() {
      if (had) setenv("GLIBC_TUNABLES", value.c_str(), 1); else unsetenv("GLIBC_TUNABLES");
    }
  } const restore{std::getenv("GLIBC_TUNABLES") != nullptr,
                  std::getenv("GLIBC_TUNABLES") ? std::getenv("GLIBC_TUNABLES") : ""};
  unsetenv("GLIBC_TUNABLES");
  {
    TempDir dir;
    ServerProcess server(dir.path + "/data");
    std::string const env = environ_of(server.pid());
    EXPECT_EQ(env.find("GLIBC_TUNABLES=glibc.malloc.hugetlb=1\n") != std::string::npos, allowed) << env;
    EXPECT_NE(server.log().find(allowed ? "heap on transparent huge pages" : "heap on 4 KiB pages"), std::string::npos)
        << server.log();
    Conn c(server.address());
    v1::SubmitJobRequest req;
    ASSERT_TRUE(lionHeadRequest(c, 128, &req));
    v1::SubmitJobResponse resp;
    ASSERT_TRUE(c.submit(req, &resp).ok());
    v1::Job const j = c.waitDone(resp.job().id(), 120);
    EXPECT_EQ(j.state(), v1::JOB_STATE_SUCCEEDED) << j.DebugString();
  }
  setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=0", 1);
  {
    TempDir dir;
    ServerProcess server(dir.path + "/data");
    std::string const env = environ_of(server.pid());
    EXPECT_NE(env.find("GLIBC_TUNABLES=glibc.malloc.hugetlb=0\n"), std::string::npos) << env;
    EXPECT_NE(server.log().find("heap on 4 KiB pages"), std::string::npos) << server.log();
  }
}

TEST(Server, SigtermDrainsRefusesSubmissionsAndExitsZero) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--drain-seconds", "20"});
  Conn c(server.address());
  v1::SubmitJobRequest req;
  ASSERT_TRUE(lionHeadRequest(c, 256, &req));
  v1::SubmitJobResponse resp;
  ASSERT_TRUE(c.submit(req, &resp).ok());
  std::string id = resp.job().id();
  // Wait until it runs.
  for (int i = 0; i < 400; ++i) {
    v1::Job j;
    if (c.getJob(id, &j).ok() && j.state() != v1::JOB_STATE_QUEUED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  server.kill(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  v1::SubmitJobResponse r2;
  req.set_request_id("after-sigterm");
  auto st = c.submit(req, &r2);
  bool finished_already = false;
  v1::Job j;
  if (!c.getJob(id, &j).ok() || j.state() >= v1::JOB_STATE_SUCCEEDED) finished_already = true;
  if (!finished_already) {
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE) << st.error_message();
    EXPECT_FALSE(c.serving());
  }
  EXPECT_EQ(server.wait(60), 0) << server.log();
  // The job finished within the grace period and is SUCCEEDED after a restart.
  server.start();
  Conn c2(server.address());
  v1::Job done = c2.waitDone(id, 60);
  // It ran to its end inside the grace period (SUCCEEDED, or FAILED by the core with a reason) and
  // was not run again.
  EXPECT_TRUE(done.state() == v1::JOB_STATE_SUCCEEDED ||
              (done.state() == v1::JOB_STATE_FAILED && !done.error().message().empty()))
      << done.DebugString();
  EXPECT_EQ(done.attempt(), 1) << readAll(dir.path + "/data/server-1.log") << server.log();
}

// Uploads fandisk-low/high (12,946 faces shot from 207,136) and fills a request baking them at
// `size`; false if an upload failed.
bool fandiskRequest(Conn& c, int size, v1::SubmitJobRequest* req) {
  std::string low, high;
  if (!c.upload(readAll(dataPath("fandisk-low.glb")), &low).ok()) return false;
  if (!c.upload(readAll(dataPath("fandisk-high.glb")), &high).ok()) return false;
  req->set_mesh_blob_id(low);
  req->set_mesh_name("fandisk-low.glb");
  req->set_signal_blob_id(high);
  req->mutable_options()->set_size(size);
  return true;
}

// --max-job-memory-mb: a texture that cannot fit is refused at submit; meshes that cannot fit with
// their texture fail the job with RESOURCE_EXHAUSTED once a worker has loaded them, before the bake.
TEST(Server, AJobThatCannotFitItsMemoryIsRefusedBeforeItRuns) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--max-job-memory-mb", "100"});
  Conn c(server.address());
  v1::SubmitJobRequest req;
  ASSERT_TRUE(fandiskRequest(c, 4096, &req));  // about 0.7 GiB of texels
  v1::SubmitJobResponse resp;
  grpc::Status st = c.submit(req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("--max-job-memory-mb"), std::string::npos) << st.error_message();
  // 512² fits alone, but not with 12,946 faces shot from 207,136.
  req.mutable_options()->set_size(512);
  req.set_request_id("fits-at-submit");
  ASSERT_TRUE(c.submit(req, &resp).ok());
  v1::Job done = c.waitDone(resp.job().id(), 60);
  EXPECT_EQ(done.state(), v1::JOB_STATE_FAILED) << done.DebugString();
  EXPECT_EQ(done.error().code(), "RESOURCE_EXHAUSTED") << done.DebugString();
  EXPECT_NE(done.error().message().find("12946 faces, 207136 source faces"), std::string::npos)
      << done.error().message();
  EXPECT_EQ(done.attempt(), 1) << "a refusal is not retried";
}

// A large bake (fandisk-low with the normals of fandisk-high at 4096², about a minute of one core)
// running when SIGTERM comes: the server exits within the grace period + 2 s whichever stage the
// bake is in, and the stopped job is queued again for the next start.
TEST(Server, SigtermWithALargeBakeRunningExitsWithinTheGracePlus2s) {
  double const grace = 1;
  for (std::string const stage : {"tensors", "pack", "bake"}) {
    TempDir dir;
    ServerProcess server(dir.path + "/data", {"--drain-seconds", "1"});
    Conn c(server.address());
    v1::SubmitJobRequest req;
    ASSERT_TRUE(fandiskRequest(c, 4096, &req));
    v1::SubmitJobResponse resp;
    ASSERT_TRUE(c.submit(req, &resp).ok());
    std::string const id = resp.job().id();
    v1::Job j;
    for (int i = 0; i < 1200; ++i) {  // up to 60 s
      if (c.getJob(id, &j).ok() && (j.progress().stage() == stage || j.state() >= v1::JOB_STATE_SUCCEEDED))
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(j.state(), v1::JOB_STATE_RUNNING) << stage << ": " << j.DebugString();
    ASSERT_EQ(j.progress().stage(), stage) << j.DebugString();
    // A watch open at the SIGTERM ends with UNAVAILABLE (the SDK watches again), not by the cut.
    grpc::ClientContext wctx;
    c.prep(wctx);
    v1::WatchJobRequest wr;
    wr.set_job_id(id);
    auto reader = c.stub->WatchJob(&wctx, wr);
    v1::WatchJobResponse m;
    ASSERT_TRUE(reader->Read(&m));
    grpc::Status watch_end;
    std::thread watcher([&] {
      while (reader->Read(&m)) {
      }
      watch_end = reader->Finish();
    });
    auto const t0 = std::chrono::steady_clock::now();
    server.kill(SIGTERM);
    EXPECT_EQ(server.wait(30), 0) << server.log();
    double const seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    watcher.join();
    EXPECT_EQ(watch_end.error_code(), grpc::StatusCode::UNAVAILABLE) << watch_end.error_message();
    EXPECT_NE(watch_end.error_message().find("shutting down"), std::string::npos) << watch_end.error_message();
    EXPECT_LE(seconds, grace + 2) << "SIGTERM in " << stage << ": exited after " << seconds << " s\n"
                                  << server.log();
    std::printf("SIGTERM in %s: exited after %.2f s (grace %.0f s)\n", stage.c_str(), seconds, grace);
  }
}

TEST(Server, WatchSendsASnapshotThenHeartbeats) {
  TempDir dir;
  ServerProcess server(dir.path + "/data", {"--heartbeat-seconds", "0.2"});
  Conn c(server.address());
  v1::SubmitJobRequest req;
  ASSERT_TRUE(lionHeadRequest(c, 1024, &req));
  v1::SubmitJobResponse busy, queued;
  ASSERT_TRUE(c.submit(req, &busy).ok());
  ASSERT_TRUE(c.submit(req, &queued).ok());
  // The second job waits behind the first: its watch sees a snapshot, then heartbeats.
  grpc::ClientContext ctx;
  c.prep(ctx);
  v1::WatchJobRequest wr;
  wr.set_job_id(queued.job().id());
  auto rd = c.stub->WatchJob(&ctx, wr);
  v1::WatchJobResponse m;
  int snapshots = 0, heartbeats = 0;
  auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(1200) && rd->Read(&m)) {
    if (m.job().state() != v1::JOB_STATE_QUEUED) break;
    (m.heartbeat() ? heartbeats : snapshots)++;
  }
  ctx.TryCancel();
  rd->Finish();
  EXPECT_EQ(snapshots, 1);
  EXPECT_GE(heartbeats, 3);
  v1::Job j;
  (void)c.cancel(queued.job().id(), &j);
  (void)c.cancel(busy.job().id(), &j);
  EXPECT_EQ(c.waitDone(busy.job().id(), 10).state(), v1::JOB_STATE_CANCELLED);
}
