// sigparam C++ client SDK: talks to sigparam-server (proto/sigparam/v1/sigparam.proto).
// The header exposes no gRPC or protobuf types; errors are sigparam::Status with the server's
// status code mapped back one to one where sigparam has the code (UNAUTHENTICATED and
// PERMISSION_DENIED included); the gRPC codes sigparam lacks arrive as kInternal with the gRPC code
// name as the message prefix.
// Client::lastError() gives the exact gRPC code name of the last failed call on this thread.
// Link: find_package(sigparam CONFIG) -> target sigparam::client (a shared library; consumers need
// neither gRPC nor protobuf). The SDK's bakes are Client::bake (artifacts in memory) and
// Client::bakeToDirectory (artifacts streamed to files); the core's sigparam::bake is not in the
// SDK (the installed pipeline/bake_types.h has only the option, input and output types).
//
// Thread safety: one Client may be used from several threads at once.
//
//   sigparam::client::ClientOptions o;  o.server = "127.0.0.1:50051";
//   auto c = sigparam::client::Client::connect(o);
//   auto out = (*c)->bake(inputs, options, [](auto const& p) { return true; });
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sigparam/pipeline/bake_types.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam::client {

struct ClientOptions {
  std::string server;             // "host:port" (required)
  std::string token;              // bearer token; "" = none
  std::string tls_ca_pem;         // PEM roots: enables TLS ("" = plaintext unless tls is true)
  std::string tls_cert_pem;       // PEM client certificate (mTLS), with tls_key_pem
  std::string tls_key_pem;        // PEM client private key
  bool tls = false;               // TLS with the system roots when tls_ca_pem is empty
  double rpc_timeout_seconds = 60;  // deadline of each unary RPC and of each upload/read stream
  size_t chunk_bytes = 1 << 20;   // upload chunk size, 64 KiB..1 MiB (default 1 MiB)
  int max_retries = 8;            // reconnect attempts of watch/upload/fetch after a dropped stream
  double retry_backoff_seconds = 0.25;  // first backoff, doubled per attempt up to 4 s
};

// The values of sigparam.v1.JobState.
enum class JobState { kUnspecified = 0, kQueued, kRunning, kSucceeded, kFailed, kCancelled };
// "UNSPECIFIED", "QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED" (the wire enum's names
// without the JOB_STATE_ prefix); "UNKNOWN" for another value.
char const* jobStateName(JobState s);
inline bool isTerminal(JobState s) {
  return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled;
}

struct ArtifactInfo {
  std::string name;  // "result.glb", "texture.png", "report.json"
  uint64_t size = 0;
  std::string sha256;
};

// One run of a job on a replica (sigparam.v1.JobAttempt).
struct AttemptInfo {
  int attempt = 0;
  std::string replica;
  int64_t start_time_ms = 0, end_time_ms = 0;
  // "" while it runs; "SUCCEEDED", "FAILED", "CANCELLED", "LEASE_EXPIRED", "INTERRUPTED".
  std::string outcome;
  std::string error_code, error_message;
};

struct JobInfo {
  std::string id;
  JobState state = JobState::kUnspecified;
  std::string request_id;
  std::string mesh_blob_id, mesh_name, signal_blob_id, signal_name;
  BakeOptions options;  // as resolved by the server
  Progress progress;
  int attempt = 0;
  std::string error_code;  // StatusCode name when FAILED / CANCELLED
  std::string error_message;
  int64_t create_time_ms = 0, start_time_ms = 0, finish_time_ms = 0;
  std::vector<ArtifactInfo> artifacts;
  bool cancel_requested = false;
  uint64_t version = 0;  // grows with every change of the job, on any replica
  std::vector<AttemptInfo> attempts;  // every run, oldest first
  std::string owner;     // the identity that submitted it
};

struct UploadResult {
  std::string blob_id;     // lowercase hex SHA-256
  uint64_t size = 0;
  bool already_present = false;
  uint64_t resumed_from = 0;  // bytes the server already held when the last attempt started
};

struct SubmitRequest {
  std::string request_id;      // idempotency key; "" = the SDK makes a random one
  std::string mesh_blob_id;
  std::string mesh_name = "mesh.glb";
  std::string signal_blob_id;  // "" = the mesh's own attribute
  std::string signal_name = "signal.glb";
  BakeOptions options;         // every field is sent
};

struct SubmitResult {
  JobInfo job;
  bool deduplicated = false;
};

struct JobPage {
  std::vector<JobInfo> jobs;
  std::string next_page_token;  // "" on the last page
};

// The last error of an RPC with the exact gRPC status code name ("UNAUTHENTICATED", ...).
struct Error {
  std::string grpc_code;
  std::string message;
};

// Called for every WatchJob message; return false to stop watching (the job keeps running).
using WatchCallback = std::function<bool(JobInfo const& job, bool heartbeat)>;

// What a bake (Client::bake, Client::bakeToDirectory) tells its caller while it runs. Every member
// may be left empty.
struct BakeEvents {
  // Once, as soon as the server accepted the job: its id.
  std::function<void(std::string const& job_id)> submitted;
  // Every WatchJob message: the job (state, progress, ...) and whether it is a heartbeat (nothing
  // changed since the previous message). Return false to cancel the job: the cancel is sent once,
  // the watch goes on until the job ends, and the bake returns CANCELLED.
  WatchCallback job;
};

// The step of a bake that failed.
enum class BakeStep { kUploadMesh, kUploadSignal, kSubmit, kWatch, kJob, kFetch };

// Where a failed bake stopped, for callers that word their own messages.
struct BakeFailure {
  BakeStep step = BakeStep::kUploadMesh;
  JobInfo job;           // the job as last seen (job.id once submitted); with kJob, as it ended
  std::string artifact;  // with kFetch: the artifact that could not be fetched
};

// The bytes of the mesh file at `path` as a server takes them: a glTF packed with the files it
// names (external buffers and images, read in its folder and never outside it) into one
// self-contained GLB, other formats as they are (docs/FORMAT.md §1). What Client::bake does with
// BakeInputs::mesh_dir, for callers that upload themselves. NOT_FOUND when the file cannot be read;
// INVALID_ARGUMENT naming the URI for one that is refused.
Result<std::string> packMeshFile(std::string const& path);

class Client {
 public:
  static Result<std::unique_ptr<Client>> connect(ClientOptions const& options);
  ~Client();
  Client(Client const&) = delete;
  Client& operator=(Client const&) = delete;

  // Uploads bytes (content addressed: skipped when the server has them). Resumes from the bytes the
  // server already holds (QueryUpload) and retries a dropped stream up to max_retries times.
  Result<UploadResult> upload(std::string const& bytes);
  // Bytes of the blob with this sha256 the server holds, and whether it is complete.
  Result<std::pair<uint64_t, bool>> queryUpload(std::string const& sha256);

  Result<SubmitResult> submit(SubmitRequest const& request);
  Result<JobInfo> getJob(std::string const& job_id);
  Result<JobPage> listJobs(int page_size = 50, std::string const& page_token = "");
  // Watches until the job ends (returns its final state), the callback returns false (returns the
  // last state seen), or reconnecting failed max_retries times in a row. Reconnects after a
  // dropped stream.
  Result<JobInfo> watch(std::string const& job_id, WatchCallback const& callback = {});
  Result<JobInfo> cancel(std::string const& job_id);
  // Reads a whole artifact; a dropped stream resumes at the received offset.
  Result<std::string> fetch(std::string const& job_id, std::string const& name);
  // fetch() streamed into a file as the chunks arrive (written to path.part, then renamed).
  Status fetchToFile(std::string const& job_id, std::string const& name, std::string const& path);
  // grpc.health.v1 Check: true when SERVING. service "" (and "sigparam.v1.Sigparam") is readiness:
  // the server's store answers and it does not drain; "liveness": the process serves.
  Result<bool> healthServing(std::string const& service = "");

  // One call: upload the mesh (and the signal mesh when inputs.signal_bytes is not empty; a glTF
  // with inputs.mesh_dir / signal_dir is first packed with the files it names into one
  // self-contained GLB, its URIs confined to that folder: a refused or unreadable file fails the
  // upload step, the message naming the URI), submit,
  // watch (the progress of a RUNNING job forwarded; returning false from it cancels the job), then
  // fetch every artifact the finished job lists, in its order. A job that ends FAILED or CANCELLED
  // returns its error code and message ("job ID FAILED: message").
  Result<BakeOutputs> bake(BakeInputs const& inputs, BakeOptions const& options,
                           ProgressCallback const& progress = {}, std::string* job_id = nullptr);
  // The same bake with its events, each artifact the finished job lists streamed into
  // out_dir/NAME (out_dir is created; each file is written to NAME.part, then renamed) rather than
  // held in memory. Returns the finished job (its artifacts: names, sizes, SHA-256). On failure,
  // `failure` (when given) says which step failed.
  Result<JobInfo> bakeToDirectory(BakeInputs const& inputs, BakeOptions const& options,
                                  std::string const& out_dir, BakeEvents const& events = {},
                                  BakeFailure* failure = nullptr);

  // The gRPC status code name and message of the most recent failed call on this thread.
  static Error lastError();

 private:
  struct Impl;
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sigparam::client
