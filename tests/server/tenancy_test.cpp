// Tenants on both stores: SQLite (one server) and three replicas on one PostgreSQL. With two bearer
// tokens, every RPC of B about A's jobs and blobs is NOT_FOUND — through every replica, and with the
// same message as for an id that does not exist; an admin token sees everything; quotas are per
// identity and counted in the store. And mTLS subjects as identities.
#include <gtest/gtest.h>

#include <fstream>

#include "server/farm.h"
#include "server/raw_client.h"
#include "sigparam/wire/sha256.h"

namespace v1 = sigparam::v1;
using sigparam::test::Conn;
using sigparam::test::dataPath;
using sigparam::test::Farm;
using sigparam::test::readAll;
using sigparam::test::StoreKind;
using sigparam::test::TempDir;
using sigparam::wire::sha256Hex;

namespace {

class TenancyTest : public testing::TestWithParam<StoreKind> {
 protected:
  void SetUp() override {
    std::ofstream(tokens_) << "token-a\ntoken-b\n# the operator\ntoken-admin admin\n";
    farm_ = std::make_unique<Farm>(GetParam(), 3,
                                   std::vector<std::string>{"--auth-tokens-file", tokens_, "--max-jobs-per-client", "1"});
  }
  // The message with `id` replaced, to compare a refusal about A's job with one about no job.
  static std::string without(std::string m, std::string const& id) {
    for (auto at = m.find(id); at != std::string::npos; at = m.find(id)) m.replace(at, id.size(), "ID");
    return m;
  }
  TempDir dir_;
  std::string tokens_ = dir_.path + "/tokens";
  std::unique_ptr<Farm> farm_;
};

TEST_P(TenancyTest, AnotherIdentityGetsNotFoundForEveryRpcOnEveryReplica) {
  Conn a(farm_->address(0), "token-a");
  std::string mesh_bytes = readAll(dataPath("mushroom-low.glb")), signal_bytes = readAll(dataPath("mushroom-high.glb"));
  std::string mesh, signal;
  ASSERT_TRUE(a.upload(mesh_bytes, &mesh).ok());
  ASSERT_TRUE(a.upload(signal_bytes, &signal).ok());
  v1::SubmitJobRequest req;
  req.set_request_id("a-1");
  req.set_mesh_blob_id(mesh);
  req.set_mesh_name("mushroom-low.glb");
  req.set_signal_blob_id(signal);
  req.mutable_options()->set_size(64);
  v1::SubmitJobResponse sub;
  ASSERT_TRUE(a.submit(req, &sub).ok());
  std::string id = sub.job().id();
  v1::Job done = a.waitDone(id, 120);
  ASSERT_EQ(done.state(), v1::JOB_STATE_SUCCEEDED) << done.DebugString() << farm_->logs();
  // A's upload in progress: 1 MiB of 2 MiB.
  std::string partial(2 << 20, 'p');
  std::string partial_sha = sha256Hex(partial);
  v1::UploadBlobResponse ur;
  (void)a.uploadRaw(partial.size(), partial_sha, 0, {partial.substr(0, 1 << 20)}, &ur);

  for (int r = 0; r < farm_->size(); ++r) {
    SCOPED_TRACE("replica r" + std::to_string(r));
    Conn b(farm_->address(r), "token-b");
    v1::Job j;
    auto theirs = b.getJob(id, &j);
    auto none = b.getJob("j-00000000000-0000000000000000", &j);
    EXPECT_EQ(theirs.error_code(), grpc::StatusCode::NOT_FOUND) << theirs.error_message();
    EXPECT_EQ(without(theirs.error_message(), id), without(none.error_message(), "j-00000000000-0000000000000000"))
        << "B can tell A's job from no job";
    EXPECT_EQ(b.cancel(id, &j).error_code(), grpc::StatusCode::NOT_FOUND);
    v1::WatchJobResponse w;
    EXPECT_EQ(b.watchFirst(id, &w).error_code(), grpc::StatusCode::NOT_FOUND);
    for (auto const& art : done.artifacts()) {
      std::string data;
      EXPECT_EQ(b.readArtifact(id, art.name(), &data).error_code(), grpc::StatusCode::NOT_FOUND) << art.name();
      EXPECT_TRUE(data.empty());
    }
    v1::ListJobsResponse listed;
    ASSERT_TRUE(b.list(&listed).ok());
    for (auto const& lj : listed.jobs()) EXPECT_NE(lj.id(), id);
    // A's blobs are no key for B: not submittable, not reported, not "already present".
    v1::SubmitJobRequest steal = req;
    steal.set_request_id("b-steal-" + std::to_string(r));
    v1::SubmitJobResponse sr;
    auto st = b.submit(steal, &sr);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
    EXPECT_NE(st.error_message().find("mesh_blob_id"), std::string::npos) << st.error_message();
    for (std::string const* sha : {&mesh, &signal, &partial_sha}) {
      v1::QueryUploadResponse q;
      ASSERT_TRUE(b.query(*sha, &q).ok());
      EXPECT_EQ(q.received_bytes(), 0u) << *sha;
      EXPECT_FALSE(q.complete()) << *sha;
    }
    st = b.uploadRaw(mesh_bytes.size(), mesh, 0, {}, &ur);  // the header alone, no bytes
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << "a known hash stood in for the bytes";
    EXPECT_FALSE(ur.already_present());
    // A and the admin see the job through this replica.
    Conn again(farm_->address(r), "token-a"), admin(farm_->address(r), "token-admin");
    ASSERT_TRUE(again.getJob(id, &j).ok());
    EXPECT_EQ(j.owner(), done.owner());
    ASSERT_TRUE(admin.getJob(id, &j).ok());
    std::string glb;
    ASSERT_TRUE(admin.readArtifact(id, "result.glb", &glb).ok());
    EXPECT_EQ(glb.size(), done.artifacts(0).size());
    v1::ListJobsResponse all;
    ASSERT_TRUE(admin.list(&all).ok());
    bool seen = false;
    for (auto const& lj : all.jobs()) seen |= lj.id() == id;
    EXPECT_TRUE(seen);
  }
  // B uploading the same bytes in full holds them (stored once) and may bake them.
  Conn b(farm_->address(farm_->size() - 1), "token-b");
  ASSERT_TRUE(b.upload(mesh_bytes, &mesh).ok());
  ASSERT_TRUE(b.upload(signal_bytes, &signal).ok());
  req.set_request_id("b-1");
  auto st = b.submit(req, &sub);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_NE(sub.job().owner(), done.owner());
}

TEST_P(TenancyTest, QuotasArePerIdentityAndCountedInTheStore) {
  Conn a0(farm_->address(0), "token-a"), a1(farm_->address(farm_->size() - 1), "token-a");
  Conn b1(farm_->address(farm_->size() - 1), "token-b");
  v1::SubmitJobRequest req;
  std::string low, high;
  ASSERT_TRUE(a0.upload(readAll(dataPath("lion-head-low.glb")), &low).ok());
  ASSERT_TRUE(a0.upload(readAll(dataPath("lion-head-high.glb")), &high).ok());
  req.set_mesh_blob_id(low);
  req.set_mesh_name("lion-head-low.glb");
  req.set_signal_blob_id(high);
  req.mutable_options()->set_size(1024);  // seconds: still unfinished below
  v1::SubmitJobResponse first, second, other;
  ASSERT_TRUE(a0.submit(req, &first).ok());
  auto st = a1.submit(req, &second);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << "A's quota of 1, counted across replicas";
  EXPECT_NE(st.error_message().find("max-jobs-per-client"), std::string::npos) << st.error_message();
  ASSERT_TRUE(b1.upload(readAll(dataPath("lion-head-low.glb")), &low).ok());
  ASSERT_TRUE(b1.upload(readAll(dataPath("lion-head-high.glb")), &high).ok());
  st = b1.submit(req, &other);
  EXPECT_TRUE(st.ok()) << "B has a quota of its own: " << st.error_message();
  v1::Job j;
  EXPECT_TRUE(a1.cancel(first.job().id(), &j).ok());
  EXPECT_TRUE(b1.cancel(other.job().id(), &j).ok());
}

INSTANTIATE_TEST_SUITE_P(Stores, TenancyTest, testing::Values(StoreKind::kSqlite, StoreKind::kPostgres),
                         [](testing::TestParamInfo<StoreKind> const& i) { return storeName(i.param); });

// Without tokens, a verified client certificate is the identity; --admin-subject makes one an admin.
TEST(Tenancy, MutualTlsSubjectsAreIdentities) {
  TempDir dir;
  std::string d = dir.path + "/";
  auto gen = [&](std::string const& name, std::string const& cn) {
    std::string cmd = "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=" + cn +
                      " -addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout " + d + name + "-key.pem -out " +
                      d + name + "-cert.pem > /dev/null 2>&1";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(gen("server", "localhost"), 0);
  for (char const* c : {"alice", "bob", "ops"}) ASSERT_EQ(gen(c, std::string("client-") + c), 0);
  std::ofstream(d + "clients.pem") << readAll(d + "alice-cert.pem") << readAll(d + "bob-cert.pem")
                                   << readAll(d + "ops-cert.pem");
  sigparam::test::ServerProcess server(
      d + "data", {"--tls-cert", d + "server-cert.pem", "--tls-key", d + "server-key.pem", "--tls-client-ca",
                   d + "clients.pem", "--admin-subject", "CN=client-ops"});
  auto conn = [&](std::string const& who) {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = readAll(d + "server-cert.pem");
    o.pem_cert_chain = readAll(d + who + "-cert.pem");
    o.pem_private_key = readAll(d + who + "-key.pem");
    return std::make_unique<Conn>(server.address(), "", grpc::SslCredentials(o));
  };
  auto alice = conn("alice"), bob = conn("bob"), ops = conn("ops");
  std::string mesh;
  ASSERT_TRUE(alice->upload(readAll(dataPath("mushroom-low.glb")), &mesh).ok());
  v1::SubmitJobRequest req;
  req.set_mesh_blob_id(mesh);
  req.mutable_options()->set_size(64);
  req.mutable_options()->set_metric("stretch");
  v1::SubmitJobResponse sub;
  ASSERT_TRUE(alice->submit(req, &sub).ok());
  EXPECT_EQ(sub.job().owner(), "mtls:CN=client-alice");
  v1::Job j;
  EXPECT_EQ(bob->getJob(sub.job().id(), &j).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::SubmitJobResponse stolen;
  EXPECT_EQ(bob->submit(req, &stolen).error_code(), grpc::StatusCode::NOT_FOUND);
  ASSERT_TRUE(ops->getJob(sub.job().id(), &j).ok()) << "the admin subject sees every job";
  EXPECT_EQ(j.owner(), "mtls:CN=client-alice");
}

}  // namespace
