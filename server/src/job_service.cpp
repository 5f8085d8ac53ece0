#include "job_service.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <unistd.h>
#include <mutex>
#include <random>

#include "sigparam/pipeline/bake.h"
#include "sigparam/pipeline/memory_estimate.h"
#include "sigparam/util/parallel.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::server {

int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

namespace {

Status unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
Status failedPrecondition(std::string m) { return {StatusCode::kFailedPrecondition, std::move(m)}; }

std::string newJobId() {
  static std::mutex mu;
  static std::mt19937_64 rng(std::random_device{}() ^ static_cast<uint64_t>(nowMs()));
  std::lock_guard lock(mu);
  char buf[48];
  std::snprintf(buf, sizeof buf, "j-%011llx-%016llx", static_cast<unsigned long long>(nowMs()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

bool endsWith(std::string const& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

uint32_t u32le(std::string const& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// The checks of a GLB that need its first 20 bytes only (glTF 2.0 binary: magic "glTF", version 2,
// the total length, then the JSON chunk's length and type); the rest is the worker's full parse.
Status checkGlbHeader(std::string const& head, uint64_t size, std::string const& name) {
  if (head.size() < 20 || head.compare(0, 4, "glTF") != 0)
    return invalidArgument(name + ": not glTF binary (no 'glTF' magic in the first 4 bytes)");
  if (u32le(head, 4) != 2)
    return invalidArgument(name + ": GLB version " + std::to_string(u32le(head, 4)) + ", expected 2");
  if (u32le(head, 8) != size)
    return invalidArgument(name + ": truncated GLB: the header's length says " + std::to_string(u32le(head, 8)) +
                           " bytes, the blob has " + std::to_string(size));
  uint64_t json_len = u32le(head, 12);
  if (20 + json_len > size)
    return invalidArgument(name + ": the JSON chunk's length " + std::to_string(json_len) +
                           " runs past the end of the GLB (" + std::to_string(size) + " bytes)");
  if (u32le(head, 16) != 0x4E4F534Au)
    return invalidArgument(name + ": the first chunk of the GLB is not its JSON chunk");
  return Status::ok();
}

}  // namespace

int threadsPerJob(ServiceConfig const& cfg) {
  if (cfg.threads_per_job > 0) return cfg.threads_per_job;
  return std::max(1, resolveThreads(0) / std::max(1, cfg.workers));
}

namespace {
// The bytes this process may use: physical memory, or less under a cgroup (v2 memory.max, v1
// memory.limit_in_bytes) as in a container with a memory limit.
int64_t usableMemoryBytes() {
  int64_t bytes = static_cast<int64_t>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGESIZE);
  for (char const* path : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream f(path);
    int64_t limit = 0;
    if (f >> limit && limit > 0 && limit < bytes) bytes = limit;  // "max" does not parse: no limit
  }
  return bytes;
}
}  // namespace

int64_t jobMemoryBytes(ServiceConfig const& cfg) {
  if (cfg.max_job_memory_mb > 0) return cfg.max_job_memory_mb << 20;
  static int64_t const usable = usableMemoryBytes();
  return std::max<int64_t>(usable / 10 * 8 / std::max(1, cfg.workers), 256LL << 20);
}

Result<BakeOptions> resolveOptions(SubmitOptions const& in, ServiceConfig const& cfg) {
  BakeOptions o = in.bake;
  o.max_faces = std::min<int64_t>(in.max_faces.value_or(cfg.max_faces), cfg.max_faces);
  o.max_size = std::min(in.max_size.value_or(cfg.max_texture_size), cfg.max_texture_size);

  // The server decides a job's threads: its share of the cores (--threads-per-job), which a client's
  // request may lower but not raise; 0 asks for the share.
  if (o.threads < 0 || o.threads > 256)
    return invalidArgument("options.threads: must be in 0..256, got " + std::to_string(o.threads));
  int const share = threadsPerJob(cfg);
  o.threads = o.threads == 0 ? share : std::min(o.threads, share);
  // Everything else exactly as the bake itself checks it, so a job that is accepted can run.
  if (Status s = validateBakeOptions(o); !s) return s;
  // The texture alone must fit in a job's memory (the meshes are checked once a worker loads them).
  o.max_memory_bytes = jobMemoryBytes(cfg);
  if (Status s = checkBakeMemory(0, 0, o.size > 0 ? o.size : o.target_sae > 0 ? 64 : 512, o); !s)
    return Status(s.code(), "options.size: " + s.message() + " (--max-job-memory-mb)");
  return o;
}

Status JobService::checkBlob(std::string const& field, std::string const& blob_id, std::string const& name,
                             Caller const& caller) {
  if (!wire::isSha256Hex(blob_id))
    return invalidArgument(field + ": not a blob id (64 lowercase hex characters): '" + blob_id.substr(0, 80) + "'");
  auto size = blobs_.size(blob_id, caller);
  if (!size) return size.status();
  if (!*size) return notFound(field + ": blob " + blob_id + " not found (upload it first)");
  if (!endsWith(name, ".glb")) return Status::ok();
  auto head = blobs_.read(blob_id, 0, 20);
  if (!head) return head.status();
  if (Status st = checkGlbHeader(*head, **size, name); !st) return Status(st.code(), field + ": " + st.message());
  return Status::ok();
}

Result<InsertResult> JobService::submit(SubmitParams const& p, Caller const& caller) {
  if (state_.draining) return unavailable("the server is draining; submit to another replica");
  if (p.request_id.size() > 200) return invalidArgument("request_id: longer than 200 characters");
  auto options = resolveOptions(p.options, cfg_);
  if (!options) return options.status();
  JobRecord rec;
  rec.id = newJobId();
  rec.owner = caller.id;
  rec.request_id = p.request_id;
  rec.mesh_blob_id = p.mesh_blob_id;
  rec.mesh_name = p.mesh_name.empty() ? "mesh.glb" : p.mesh_name;
  rec.signal_blob_id = p.signal_blob_id;
  rec.signal_name = p.signal_blob_id.empty() ? "" : (p.signal_name.empty() ? "signal.glb" : p.signal_name);
  rec.options = *options;
  if (Status st = checkBlob("mesh_blob_id", rec.mesh_blob_id, rec.mesh_name, caller); !st) return st;
  if (!rec.signal_blob_id.empty())
    if (Status st = checkBlob("signal_blob_id", rec.signal_blob_id, rec.signal_name, caller); !st) return st;
  auto r = jobs_.insert(rec, {cfg_.queue_size, cfg_.max_jobs_per_client});
  if (!r) return r.status();
  if (r->deduplicated) return r;
  metrics_.jobSubmitted();
  JobRecord const& j = r->job;
  spdlog::info("job={} submitted by {} (request_id '{}', mesh {} '{}', signal {}, size {}, metric {}{})", j.id,
               caller.id, j.request_id, j.mesh_blob_id.substr(0, 12), j.mesh_name,
               j.signal_blob_id.empty() ? "self" : j.signal_blob_id.substr(0, 12), j.options.size, j.options.metric,
               j.options.tune_stretch_fraction ? ", stretch fraction tuned" : "");
  return r;
}

Result<JobRecord> JobService::get(std::string const& id, Caller const& caller) {
  auto r = jobs_.get(id, caller);
  if (!r) return r.status();
  if (!*r) return notFound("job '" + id.substr(0, 80) + "' not found");
  return std::move(**r);
}

Result<ListResult> JobService::list(Caller const& caller, int page_size, std::string const& page_token) {
  if (page_size < 0 || page_size > 1000) return invalidArgument("page_size: must be in 0..1000");
  if (page_size == 0) page_size = 50;
  int64_t before = 0;
  if (!page_token.empty()) {
    char* end = nullptr;
    before = std::strtoll(page_token.c_str(), &end, 10);
    if (!end || *end != '\0' || before <= 0) return invalidArgument("page_token: not a token from ListJobs");
  }
  auto page = jobs_.list(caller, page_size, before);
  if (!page) return page.status();
  ListResult out;
  out.jobs = std::move(page->jobs);
  if (page->next_before_seq > 0) out.next_page_token = std::to_string(page->next_before_seq);
  return out;
}

Result<JobRecord> JobService::cancel(std::string const& id, Caller const& caller) {
  auto r = jobs_.cancel(id, caller);
  if (!r) return r.status();
  bool queued = r->state == JobState::kCancelled;
  if (queued) metrics_.jobFinished("cancelled", 0);
  spdlog::info("job={} cancel requested by {} ({})", id, caller.id,
               queued ? "was queued: cancelled" : "running: stopping");
  return r;
}

Result<JobService::ArtifactRef> JobService::artifact(std::string const& job_id, std::string const& name,
                                                     Caller const& caller) {
  auto job = get(job_id, caller);
  if (!job) return job.status();
  if (job->state != JobState::kSucceeded)
    return failedPrecondition("job " + job_id + " is " + jobStateName(job->state) +
                              ": artifacts exist only for SUCCEEDED jobs");
  for (auto const& a : job->artifacts)
    if (a.name == name) return ArtifactRef{a.blob_id, a.size};
  std::string listed;
  for (auto const& a : job->artifacts) listed += (listed.empty() ? "" : ", ") + a.name;
  return notFound("name: job " + job_id + " has no artifact '" + name.substr(0, 80) + "' (it has " + listed + ")");
}

Result<std::string> JobService::readBlobRange(std::string const& blob_id, uint64_t offset, uint64_t n) {
  return blobs_.read(blob_id, offset, n);
}

}  // namespace sigparam::server
