// sigparam-server: runs bakes as queued jobs behind the gRPC API of proto/sigparam/v1/sigparam.proto.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "auth.h"
#include "blob_store.h"
#include "job_service.h"
#include "job_store.h"
#include "metrics.h"
#include "rpc_service.h"

namespace {

std::string readFile(std::string const& path, std::string const& flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(flag + ": cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sigparam::server;
  CLI::App app{"sigparam-server: signal-specialized texture atlas bakes as gRPC jobs (sigparam.v1)"};
  std::string listen = "0.0.0.0:50051";
  std::string data_dir = "./sigparam-data";
  std::string log_level = "info";
  std::string tls_cert, tls_key, tls_client_ca, tokens_file, port_file;
  int metrics_port = 0;
  double drain_seconds = 30;
  ServiceConfig cfg;
  app.add_option("--listen", listen, "address:port to serve on (port 0 = pick a free port)")->capture_default_str();
  app.add_option("--data-dir", data_dir, "job database (jobs.sqlite) and blob directory")->capture_default_str();
  app.add_option("--workers", cfg.workers, "worker threads running jobs")->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--threads-per-job", cfg.threads_per_job,
                 "threads of each running job (a client's request is capped to it); 0 = the cores divided among --workers")
      ->capture_default_str()->check(CLI::Range(0, 256));
  app.add_option("--queue-size", cfg.queue_size, "queued (not yet running) jobs; SubmitJob beyond is RESOURCE_EXHAUSTED")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--max-jobs-per-client", cfg.max_jobs_per_client,
                 "unfinished jobs per client (bearer token, or peer IP without auth); 0 = no limit")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-blob-bytes", cfg.max_blob_bytes, "largest upload in bytes")->capture_default_str();
  app.add_option("--max-faces", cfg.max_faces, "largest mesh in triangles")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-texture-size", cfg.max_texture_size, "largest texture width/height in texels")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-job-seconds", cfg.max_job_seconds, "a job running longer FAILS with DEADLINE_EXCEEDED; 0 = no limit")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-attempts", cfg.max_attempts,
                 "runs of one job interrupted by server stops before it is FAILED")
      ->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--heartbeat-seconds", cfg.heartbeat_seconds, "WatchJob heartbeat period")
      ->capture_default_str()->check(CLI::Range(0.05, 3600.0));
  app.add_option("--drain-seconds", drain_seconds,
                 "on SIGTERM/SIGINT: grace period for running jobs before they are stopped (and re-run after a restart)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--metrics-port", metrics_port, "Prometheus /metrics on 0.0.0.0:PORT; 0 = off")
      ->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--tls-cert", tls_cert, "PEM server certificate (enables TLS; needs --tls-key)");
  app.add_option("--tls-key", tls_key, "PEM server private key");
  app.add_option("--tls-client-ca", tls_client_ca, "PEM CA bundle: require and verify client certificates (mTLS)");
  app.add_option("--auth-tokens-file", tokens_file,
                 "bearer tokens, one per line; then every sigparam.v1 RPC needs 'authorization: Bearer TOKEN' "
                 "(missing: UNAUTHENTICATED, unknown: PERMISSION_DENIED; health and reflection stay open)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--port-file", port_file, "write the bound port here once serving (for scripts and tests)");
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("sigparam-server");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%t] %v");

  // Block the shutdown signals in every thread; one thread waits for them.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);

  try {
    if (tls_cert.empty() != tls_key.empty()) throw std::runtime_error("--tls-cert and --tls-key go together");
    if (!tls_client_ca.empty() && tls_cert.empty()) throw std::runtime_error("--tls-client-ca needs --tls-cert");
    std::filesystem::create_directories(data_dir);
    auto blobs = BlobStore::open(data_dir);
    if (!blobs) throw std::runtime_error(blobs.status().toString());
    auto store = openSqliteJobStore(data_dir + "/jobs.sqlite");
    if (!store) throw std::runtime_error(store.status().toString());
    TokenAuth auth;
    if (!tokens_file.empty()) {
      auto a = TokenAuth::fromFile(tokens_file);
      if (!a) throw std::runtime_error(a.status().message());
      auth = std::move(*a);
    }
    Metrics metrics(metrics_port > 0 ? "0.0.0.0:" + std::to_string(metrics_port) : "");

    JobService jobs(cfg, **store, **blobs, metrics);
    if (auto st = jobs.start(); !st) throw std::runtime_error(st.toString());

    RpcService rpc(jobs, std::move(auth));
    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();
    std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
    if (!tls_cert.empty()) {
      grpc::SslServerCredentialsOptions ssl(tls_client_ca.empty()
                                                ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
      ssl.pem_key_cert_pairs.push_back({readFile(tls_key, "--tls-key"), readFile(tls_cert, "--tls-cert")});
      if (!tls_client_ca.empty()) ssl.pem_root_certs = readFile(tls_client_ca, "--tls-client-ca");
      creds = grpc::SslServerCredentials(ssl);
    }
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort(listen, creds, &port);
    builder.RegisterService(&rpc);
    builder.SetMaxReceiveMessageSize(4 << 20);
    std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
    if (!server || port == 0) throw std::runtime_error("cannot listen on " + listen);
    server->GetHealthCheckService()->SetServingStatus(true);
    spdlog::info("sigparam-server listening on port {} ({}), data dir {}, {} worker(s), queue {}{}{}", port,
                 listen, data_dir, cfg.workers, cfg.queue_size, tls_cert.empty() ? "" : ", TLS",
                 tokens_file.empty() ? "" : ", bearer tokens");
    if (!port_file.empty()) {
      std::string tmp = port_file + ".tmp";
      std::ofstream(tmp) << port << "\n";
      std::filesystem::rename(tmp, port_file);
    }

    int sig = 0;
    sigwait(&sigs, &sig);
    spdlog::info("signal {}: draining (health NOT_SERVING, new submissions UNAVAILABLE, grace {}s)", sig,
                 drain_seconds);
    server->GetHealthCheckService()->SetServingStatus(false);
    jobs.beginDrain();
    jobs.drain(drain_seconds);
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    jobs.stop();
    spdlog::info("stopped");
  } catch (std::exception const& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
  return 0;
}
