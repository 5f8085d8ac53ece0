// sigparam-server: runs bakes as queued jobs behind the gRPC API of proto/sigparam/v1/sigparam.proto.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <thread>

#include "auth.h"
#include "io_pool.h"
#include "job_service.h"
#include "log.h"
#include "maintenance.h"
#include "metrics.h"
#include "rpc_service.h"
#include "runner.h"
#include "sql_store.h"
#include "uploads.h"
#include "watch_hub.h"
#include "sigparam/util/allocator.h"

namespace {

std::string readFile(std::string const& path, std::string const& flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(flag + ": cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// HOST of HOST:PORT ("[::]" of "[::]:50051").
std::string hostOf(std::string const& address) {
  auto colon = address.rfind(':');
  return colon == std::string::npos ? address : address.substr(0, colon);
}

std::string defaultReplicaId() {
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "%04x", static_cast<unsigned>(std::random_device{}() & 0xffff));
  return std::string(host[0] ? host : "replica") + "-" + std::to_string(::getpid()) + "-" + suffix;
}

// The health service names: readiness (the overall "" and the service's own name) and liveness.
constexpr char kLiveness[] = "liveness";
constexpr char kServiceName[] = "sigparam.v1.Sigparam";

}  // namespace

int main(int argc, char** argv) {
  sigparam::configureProcessMemory(argv);  // first: it may execute the program again (util/allocator.h)
  using namespace sigparam::server;
  CLI::App app{"sigparam-server: signal-specialized texture atlas bakes as gRPC jobs (sigparam.v1)"};
  std::string listen = "0.0.0.0:50051";
  std::string data_dir = "./sigparam-data";
  std::string store_spec = "sqlite";
  std::string log_level = "info";
  std::string tls_cert, tls_key, tls_client_ca, tokens_file, port_file, metrics_address;
  std::vector<std::string> admin_subjects;
  int metrics_port = 0;
  double drain_seconds = 30;
  ServiceConfig cfg;
  cfg.replica_id = defaultReplicaId();
  PostgresOptions pg;
  app.add_option("--listen", listen, "address:port to serve on (port 0 = pick a free port)")->capture_default_str();
  app.add_option("--data-dir", data_dir, "with --store sqlite: the job database (jobs.sqlite) and blob directory")
      ->capture_default_str();
  app.add_option("--store", store_spec,
                 "sqlite (one node: jobs.sqlite and blobs in --data-dir), or postgres://USER@HOST:PORT/DB shared by "
                 "every replica of a farm (jobs, leases and blob bytes; the password from PGPASSWORD or ~/.pgpass)")
      ->capture_default_str()->envname("SIGPARAM_STORE");
  int pool_size = 0;
  app.add_option("--store-pool-size", pool_size,
                 "PostgreSQL connections of this replica (plus one that LISTENs); 0 = --workers + --io-threads + 3, "
                 "one for each thread that may use the store at once")
      ->capture_default_str()->check(CLI::Range(0, 1000));
  app.add_option("--replica-id", cfg.replica_id, "this replica's name in leases and attempts (default HOSTNAME-PID-RANDOM)");
  app.add_option("--workers", cfg.workers, "worker threads running jobs")->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--max-job-memory-mb", cfg.max_job_memory_mb,
                 "memory one job may use, estimated before it runs (beyond: RESOURCE_EXHAUSTED); 0 = 80 % of the "
                 "machine's or container's memory divided among --workers")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--threads-per-job", cfg.threads_per_job,
                 "threads of each running job (a client's request is capped to it); 0 = the cores divided among --workers")
      ->capture_default_str()->check(CLI::Range(0, 256));
  app.add_option("--queue-size", cfg.queue_size,
                 "queued (not yet running) jobs of the whole store; SubmitJob beyond is RESOURCE_EXHAUSTED")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--max-jobs-per-client", cfg.max_jobs_per_client,
                 "unfinished jobs per identity (bearer token, mTLS subject, or peer IP), counted in the store; 0 = no limit")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-blob-bytes", cfg.max_blob_bytes, "largest upload in bytes")->capture_default_str();
  app.add_option("--max-faces", cfg.max_faces, "largest mesh in triangles")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-texture-size", cfg.max_texture_size, "largest texture width/height in texels")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-job-seconds", cfg.max_job_seconds, "a job running longer FAILS with DEADLINE_EXCEEDED; 0 = no limit")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-attempts", cfg.max_attempts,
                 "runs of one job (each ended by a lost lease or a shutdown) before it is FAILED with every attempt's error")
      ->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--lease-seconds", cfg.lease_seconds,
                 "a running job's lease (database clock), renewed every third of it; when it expires another replica "
                 "runs the job")
      ->capture_default_str()->check(CLI::Range(0.3, 3600.0));
  app.add_option("--reaper-seconds", cfg.reaper_seconds, "period of the reaper that re-queues expired leases")
      ->capture_default_str()->check(CLI::Range(0.05, 3600.0));
  app.add_option("--retry-backoff-seconds", cfg.retry_backoff_seconds,
                 "wait before a re-queued job runs again: at most this, doubled per attempt (up to 60 s), jittered")
      ->capture_default_str()->check(CLI::Range(0.0, 3600.0));
  app.add_option("--job-retention-seconds", cfg.job_retention_seconds,
                 "finished jobs (FAILED ones with every attempt's error included) are deleted this long after they end")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  app.add_option("--blob-retention-seconds", cfg.blob_retention_seconds,
                 "a blob no job of its owner uses, and a partial upload, are deleted this long after their last use")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  app.add_option("--collect-seconds", cfg.collect_seconds, "period of the collector of old jobs and unused blobs")
      ->capture_default_str()->check(CLI::Range(0.05, 1e6));
  app.add_option("--store-check-seconds", cfg.store_check_seconds,
                 "readiness pings the store this often; NOT_SERVING while it does not answer")
      ->capture_default_str()->check(CLI::Range(0.05, 3600.0));
  app.add_option("--worker-nice", cfg.worker_nice, "nice value of the bake threads (RPCs and health keep the CPU first)")
      ->capture_default_str()->check(CLI::Range(0, 19));
  app.add_option("--io-threads", cfg.io_threads, "threads running the RPCs' store calls (never gRPC's threads)")
      ->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--heartbeat-seconds", cfg.heartbeat_seconds, "WatchJob heartbeat period")
      ->capture_default_str()->check(CLI::Range(0.05, 3600.0));
  app.add_option("--drain-seconds", drain_seconds,
                 "on SIGTERM/SIGINT: grace period for running jobs before they are stopped (and go back to the queue)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--metrics-port", metrics_port, "Prometheus /metrics on PORT of --metrics-address; 0 = off")
      ->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--metrics-address", metrics_address,
                 "host /metrics binds to (no TLS, no auth); default: the host of --listen");
  app.add_option("--tls-cert", tls_cert, "PEM server certificate (enables TLS; needs --tls-key)");
  app.add_option("--tls-key", tls_key, "PEM server private key");
  app.add_option("--tls-client-ca", tls_client_ca,
                 "PEM CA bundle: require and verify client certificates (mTLS); without tokens the certificate's "
                 "subject is the caller's identity");
  app.add_option("--admin-subject", admin_subjects, "mTLS subject that sees every identity's jobs and blobs (repeatable)");
  app.add_option("--auth-tokens-file", tokens_file,
                 "bearer tokens, one per line ('TOKEN' or 'TOKEN admin'); then every sigparam.v1 RPC needs "
                 "'authorization: Bearer TOKEN' (missing: UNAUTHENTICATED, unknown: PERMISSION_DENIED; health and "
                 "reflection stay open) and the token is the identity that owns jobs and blobs");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--port-file", port_file, "write the bound port here once serving (for scripts and tests)");
  CLI11_PARSE(app, argc, argv);
  // The threads that may hold a connection at once: the workers, the RPCs' pool, the lease thread,
  // the maintenance thread and the watch hub.
  pg.pool_size = pool_size > 0 ? pool_size : cfg.workers + cfg.io_threads + 3;

  setupLogging(log_level);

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
    std::shared_ptr<SqlStore> store;
    if (store_spec == "sqlite") {
      auto s = openSqliteStore(data_dir);
      if (!s) throw std::runtime_error(s.status().toString());
      store = *s;
    } else {
      // The database hashes an upload as one bytea value, and such a value is at most 1 GiB.
      if (cfg.max_blob_bytes >= (1ull << 30))
        throw std::runtime_error("--max-blob-bytes must be below 1 GiB with a PostgreSQL --store");
      pg.url = store_spec;
      auto s = makePostgresStore(pg);
      if (!s) throw std::runtime_error(s.status().toString());
      store = *s;
    }
    Auth auth;
    if (!tokens_file.empty()) {
      auto a = Auth::fromTokensFile(tokens_file);
      if (!a) throw std::runtime_error(a.status().message());
      auth = std::move(*a);
    }
    auth.setAdminSubjects({admin_subjects.begin(), admin_subjects.end()});
    Metrics metrics(metrics_port > 0 ? (metrics_address.empty() ? hostOf(listen) : metrics_address) + ":" +
                                           std::to_string(metrics_port)
                                     : "");

    ServiceState state;
    IoPool pool(cfg.io_threads);
    WatchHub hub(*store, cfg.heartbeat_seconds);
    Runner runner(cfg, *store, *store, metrics, state);
    JobService jobs(cfg, *store, *store, metrics, state);
    Uploads uploads(cfg, *store, state);
    store->addListener(&runner);
    store->addListener(&hub);

    RpcService rpc(jobs, uploads, hub, pool, std::move(auth));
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
    auto* health = server->GetHealthCheckService();
    health->SetServingStatus(kLiveness, true);
    auto set_ready = [health](bool ready) {
      health->SetServingStatus("", ready);
      health->SetServingStatus(kServiceName, ready);
    };
    set_ready(false);

    hub.start();
    runner.start();
    Maintenance maintenance(cfg, *store, *store, runner, metrics, state, set_ready);
    maintenance.start();  // the first readiness check runs before it returns
    spdlog::info("sigparam-server {} listening on port {} ({}), store {}, {} worker(s) of {} thread(s) and {} MiB "
                 "each, queue {}{}{}, heap {}", cfg.replica_id, port, listen, store->describe(), cfg.workers, threadsPerJob(cfg),
                 jobMemoryBytes(cfg) >> 20, cfg.queue_size, tls_cert.empty() ? "" : ", TLS",
                 tokens_file.empty() ? "" : ", bearer tokens",
                 sigparam::heapOnHugePages() ? "on transparent huge pages" : "on 4 KiB pages");
    if (!port_file.empty()) {
      std::string tmp = port_file + ".tmp";
      std::ofstream(tmp) << port << "\n";
      std::filesystem::rename(tmp, port_file);
    }

    int sig = 0;
    sigwait(&sigs, &sig);
    spdlog::info("signal {}: draining (readiness NOT_SERVING, new submissions UNAVAILABLE, grace {}s)", sig,
                 drain_seconds);
    state.draining = true;
    maintenance.poke();
    set_ready(false);
    runner.drain(drain_seconds);
    hub.closeAll();  // open WatchJob streams end now (UNAVAILABLE: the SDK watches again)
    // The grace period was the RPCs' too (new work refused, watch streams closed): what is still in
    // flight gets 0.5 s, then it is cancelled (an upload resumes at its offset on another replica).
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
    maintenance.stop();
    runner.stop();
    store->stopNotifications();
    hub.stop();
    spdlog::info("stopped");
  } catch (std::exception const& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
  return 0;
}
