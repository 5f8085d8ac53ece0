#include "job_service.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <random>

#include "sigparam/mesh/mesh_io.h"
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
  char buf[40];
  std::snprintf(buf, sizeof buf, "j-%011llx-%08llx", static_cast<unsigned long long>(nowMs()),
                static_cast<unsigned long long>(rng() & 0xffffffffu));
  return buf;
}

}  // namespace

int threadsPerJob(ServiceConfig const& cfg) {
  if (cfg.threads_per_job > 0) return cfg.threads_per_job;
  return std::max(1, resolveThreads(0) / std::max(1, cfg.workers));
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
  return o;
}

JobService::JobService(ServiceConfig cfg, JobStore& store, BlobStore& blobs, Metrics& metrics)
    : cfg_(cfg), store_(store), blobs_(blobs), metrics_(metrics) {}

JobService::~JobService() { stop(); }

Status JobService::start() {
  auto unfinished = store_.listUnfinished();
  if (!unfinished) return unfinished.status();
  int requeued = 0, failed = 0;
  for (JobRecord& rec : *unfinished) {
    bool was_running = rec.state == JobState::kRunning;
    if (rec.cancel_requested) {
      rec.state = JobState::kCancelled;
      rec.error_code = "CANCELLED";
      rec.error_message = "cancelled by the client";
      rec.finished_ms = nowMs();
    } else if (rec.attempt >= cfg_.max_attempts) {
      rec.state = JobState::kFailed;
      rec.error_code = "INTERNAL";
      rec.error_message = "the server stopped during each of " + std::to_string(rec.attempt) +
                          " runs of this job (--max-attempts " + std::to_string(cfg_.max_attempts) +
                          "); giving up";
      rec.finished_ms = nowMs();
      ++failed;
      metrics_.jobFailed(rec.error_code);
    } else {
      rec.state = JobState::kQueued;
      ++requeued;
    }
    if (Status st = store_.update(rec); !st) return st;
    if (rec.state == JobState::kQueued) {
      spdlog::info("job={} recovered after restart (was {}, attempt {}), queued again", rec.id,
                   was_running ? "RUNNING" : "QUEUED", rec.attempt);
      auto a = std::make_shared<Active>();
      a->rec = rec;
      std::lock_guard lock(mu_);
      active_[rec.id] = a;
      queue_.push_back(rec.id);  // accepted jobs are re-queued even beyond --queue-size
    } else {
      spdlog::warn("job={} recovered after restart: {} ({})", rec.id, jobStateName(rec.state),
                   rec.error_message);
    }
  }
  spdlog::info("recovery: {} job(s) re-queued, {} failed", requeued, failed);
  {
    std::lock_guard lock(mu_);
    updateGauges();
  }
  for (int i = 0; i < cfg_.workers; ++i) workers_.emplace_back([this, i] { workerLoop(i); });
  heartbeat_ = std::thread([this] { heartbeatLoop(); });
  return Status::ok();
}

void JobService::beginDrain() {
  draining_ = true;
  cv_.notify_all();
}

void JobService::drain(double grace_seconds) {
  beginDrain();
  std::unique_lock lock(mu_);
  auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_seconds);
  if (running_ > 0) spdlog::info("draining: waiting up to {}s for {} running job(s)", grace_seconds, running_);
  cv_.wait_until(lock, deadline, [this] { return running_ == 0; });
  if (running_ > 0) {
    spdlog::warn("drain grace period over: stopping {} running job(s); they run again after a restart",
                 running_);
    abort_running_ = true;
    cv_.wait(lock, [this] { return running_ == 0; });
  }
}

void JobService::stop() {
  {
    std::lock_guard lock(mu_);
    if (stop_ && workers_.empty() && !heartbeat_.joinable()) return;
    stop_ = true;
    abort_running_ = true;
  }
  cv_.notify_all();
  hb_cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
  if (heartbeat_.joinable()) heartbeat_.join();
}

void JobService::updateGauges() {
  metrics_.setQueueDepth(static_cast<double>(queue_.size()));
  metrics_.setRunningJobs(running_);
}

// ------------------------------------------------------------------------------------ uploads

Result<std::optional<UploadDone>> JobService::UploadStream::begin(UploadHeaderParams const& h) {
  if (svc_.draining()) return unavailable("the server is draining; retry on another replica");
  if (!wire::isSha256Hex(h.sha256))
    return invalidArgument("header.sha256: must be 64 lowercase hex characters, got '" +
                           h.sha256.substr(0, 80) + "'");
  if (h.size == 0) return invalidArgument("header.size: must be > 0");
  if (h.size > svc_.cfg_.max_blob_bytes)
    return resourceExhausted("header.size: " + std::to_string(h.size) + " bytes exceeds the limit of " +
                             std::to_string(svc_.cfg_.max_blob_bytes) + " (--max-blob-bytes)");
  header_ = h;
  begun_ = true;
  if (svc_.blobs_.has(h.sha256)) {
    auto sz = svc_.blobs_.size(h.sha256);
    if (!sz) return sz.status();
    if (*sz != h.size)
      return invalidArgument("header.size: blob " + h.sha256 + " exists with " + std::to_string(*sz) +
                             " bytes");
    return std::optional<UploadDone>(UploadDone{h.sha256, *sz, true});
  }
  auto up = svc_.blobs_.beginUpload(h.sha256, h.size, h.offset);
  if (!up) return up.status();
  upload_ = std::move(*up);
  return std::optional<UploadDone>();
}

Status JobService::UploadStream::append(std::string const& chunk, bool) {
  if (!upload_) return invalidArgument("chunk: the first message must be the header");
  if (chunk.empty()) return invalidArgument("chunk: empty chunk");
  if (chunk.size() > kMaxChunk)
    return invalidArgument("chunk: " + std::to_string(chunk.size()) + " bytes is over the 1 MiB maximum");
  // Only the final chunk may be shorter than 64 KiB.
  if (short_chunk_seen_)
    return invalidArgument("chunk: a chunk shorter than 64 KiB was followed by another chunk");
  if (chunk.size() < kMinChunk && upload_->received() + chunk.size() != header_.size)
    short_chunk_seen_ = true;
  return upload_->append(chunk);
}

Result<UploadDone> JobService::UploadStream::finish() {
  if (!upload_) return invalidArgument("header: missing (the stream carried no header)");
  Status st = upload_->finish();
  if (!st) return st;
  spdlog::info("blob {} stored ({} bytes)", header_.sha256, header_.size);
  return UploadDone{header_.sha256, header_.size, false};
}

Result<JobService::UploadState> JobService::queryUpload(std::string const& sha256) const {
  if (!wire::isSha256Hex(sha256))
    return invalidArgument("sha256: must be 64 lowercase hex characters");
  if (blobs_.has(sha256)) {
    auto sz = blobs_.size(sha256);
    if (!sz) return sz.status();
    return UploadState{*sz, true};
  }
  return UploadState{blobs_.partialSize(sha256), false};
}

// ------------------------------------------------------------------------------------ jobs

Status JobService::validateMesh(std::string const& field, std::string const& blob_id,
                                std::string const& name, BakeOptions const& options) const {
  if (!wire::isSha256Hex(blob_id))
    return invalidArgument(field + ": not a blob id (64 lowercase hex characters): '" +
                           blob_id.substr(0, 80) + "'");
  if (!blobs_.has(blob_id))
    return notFound(field + ": blob " + blob_id + " not found (upload it first)");
  auto bytes = blobs_.read(blob_id);
  if (!bytes) return bytes.status();
  MeshLoadOptions mo;
  mo.allow_external_uris = false;
  mo.gltf.max_faces = static_cast<int>(std::min<int64_t>(options.max_faces, INT32_MAX));
  mo.repair = true;
  auto loaded = loadMeshBytes(*bytes, name, mo);
  if (!loaded) return Status(loaded.status().code(), field + ": " + loaded.status().message());
  return Status::ok();
}

Result<SubmitOutcome> JobService::submit(SubmitParams const& p, std::string const& client_id) {
  if (draining_) return unavailable("the server is draining; submit to another replica");
  if (p.request_id.size() > 200) return invalidArgument("request_id: longer than 200 characters");
  std::unique_lock submit_lock(submit_mu_);
  if (!p.request_id.empty()) {
    auto existing = store_.findByRequestId(client_id, p.request_id);
    if (!existing) return existing.status();
    if (*existing) {
      auto snap = get((*existing)->id);
      if (!snap) return snap.status();
      return SubmitOutcome{*snap, true};
    }
  }
  auto options = resolveOptions(p.options, cfg_);
  if (!options) return options.status();
  JobRecord rec;
  rec.id = newJobId();
  rec.client_id = client_id;
  rec.request_id = p.request_id;
  rec.mesh_blob_id = p.mesh_blob_id;
  rec.mesh_name = p.mesh_name.empty() ? "mesh.glb" : p.mesh_name;
  rec.signal_blob_id = p.signal_blob_id;
  rec.signal_name = p.signal_blob_id.empty() ? "" : (p.signal_name.empty() ? "signal.glb" : p.signal_name);
  rec.options = *options;
  rec.state = JobState::kQueued;
  rec.created_ms = nowMs();
  if (Status st = validateMesh("mesh_blob_id", rec.mesh_blob_id, rec.mesh_name, rec.options); !st)
    return st;
  if (!rec.signal_blob_id.empty()) {
    BakeOptions signal_opts = rec.options;
    signal_opts.max_faces = cfg_.max_faces * 16;  // the high-resolution mesh may be much finer
    if (Status st = validateMesh("signal_blob_id", rec.signal_blob_id, rec.signal_name, signal_opts); !st)
      return st;
  }
  auto a = std::make_shared<Active>();
  {
    std::lock_guard lock(mu_);
    if (static_cast<int>(queue_.size()) >= cfg_.queue_size)
      return resourceExhausted("queue full: " + std::to_string(queue_.size()) + " jobs waiting (--queue-size " +
                               std::to_string(cfg_.queue_size) + "); retry later");
    if (cfg_.max_jobs_per_client > 0) {
      int mine = 0;
      for (auto const& [id, j] : active_) mine += j->rec.client_id == client_id;
      if (mine >= cfg_.max_jobs_per_client)
        return resourceExhausted("client " + client_id + " has " + std::to_string(mine) +
                                 " unfinished jobs (--max-jobs-per-client " +
                                 std::to_string(cfg_.max_jobs_per_client) + ")");
    }
    // Insert while holding mu_ so the queue bound holds; the store is fast (one row).
    if (Status st = store_.insert(rec); !st) return st;
    a->rec = rec;
    active_[rec.id] = a;
    queue_.push_back(rec.id);
    updateGauges();
  }
  cv_.notify_one();
  metrics_.jobSubmitted();
  spdlog::info(
      "job={} submitted by {} (request_id '{}', mesh {} '{}', signal {}, size {}, metric {}{})", rec.id,
      client_id, rec.request_id, rec.mesh_blob_id.substr(0, 12), rec.mesh_name,
      rec.signal_blob_id.empty() ? "self" : rec.signal_blob_id.substr(0, 12), rec.options.size,
      rec.options.metric, rec.options.tune_stretch_fraction ? ", stretch fraction tuned" : "");
  return SubmitOutcome{JobSnapshot{rec, 1}, false};
}

Result<JobSnapshot> JobService::get(std::string const& id) const {
  {
    std::lock_guard lock(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) return JobSnapshot{it->second->rec, it->second->version};
  }
  auto r = store_.get(id);
  if (!r) return r.status();
  if (!*r) return notFound("job '" + id.substr(0, 80) + "' not found");
  return JobSnapshot{**r, 0};
}

Result<ListResult> JobService::list(int page_size, std::string const& page_token) const {
  if (page_size < 0 || page_size > 1000) return invalidArgument("page_size: must be in 0..1000");
  if (page_size == 0) page_size = 50;
  int64_t before = 0;
  if (!page_token.empty()) {
    char* end = nullptr;
    before = std::strtoll(page_token.c_str(), &end, 10);
    if (!end || *end != '\0' || before <= 0) return invalidArgument("page_token: not a token from ListJobs");
  }
  auto page = store_.list(page_size, before);
  if (!page) return page.status();
  ListResult out;
  for (auto const& rec : page->jobs) {
    auto snap = get(rec.id);  // live progress for active jobs
    out.jobs.push_back(snap ? *snap : JobSnapshot{rec, 0});
  }
  if (page->next_before_seq > 0) out.next_page_token = std::to_string(page->next_before_seq);
  return out;
}

Result<JobSnapshot> JobService::cancel(std::string const& id) {
  std::shared_ptr<Active> a;
  {
    std::lock_guard lock(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) a = it->second;
  }
  if (!a) {
    auto snap = get(id);
    if (!snap) return snap.status();
    return failedPrecondition("job " + id + " already finished (" + jobStateName(snap->record.state) +
                              "); nothing to cancel");
  }
  JobRecord rec;
  bool queued = false;
  {
    std::lock_guard lock(mu_);
    if (isTerminal(a->rec.state))
      return failedPrecondition("job " + id + " already finished (" +
                                std::string(jobStateName(a->rec.state)) + ")");
    a->rec.cancel_requested = true;
    a->cancel = true;
    if (a->rec.state == JobState::kQueued) {
      queued = true;
      a->rec.state = JobState::kCancelled;
      a->rec.error_code = "CANCELLED";
      a->rec.error_message = "cancelled by the client while queued";
      a->rec.finished_ms = nowMs();
      for (auto it = queue_.begin(); it != queue_.end(); ++it)
        if (*it == id) {
          queue_.erase(it);
          break;
        }
    }
    ++a->version;
    rec = a->rec;
  }
  persist(rec);
  if (queued) {
    std::lock_guard lock(mu_);
    active_.erase(id);
    updateGauges();
    metrics_.jobFinished("cancelled", 0);
  }
  spdlog::info("job={} cancel requested ({})", id, queued ? "was queued: cancelled" : "running: stopping");
  notify(id, false);
  return JobSnapshot{rec, a->version};
}

Result<JobService::ArtifactRef> JobService::artifact(std::string const& job_id,
                                                     std::string const& name) const {
  auto snap = get(job_id);
  if (!snap) return snap.status();
  if (snap->record.state != JobState::kSucceeded)
    return failedPrecondition("job " + job_id + " is " + jobStateName(snap->record.state) +
                              ": artifacts exist only for SUCCEEDED jobs");
  for (auto const& a : snap->record.artifacts)
    if (a.name == name) return ArtifactRef{a.blob_id, a.size};
  return notFound("name: job " + job_id + " has no artifact '" + name.substr(0, 80) +
                  "' (result.glb, texture.png, report.json)");
}

Result<std::string> JobService::readBlobRange(std::string const& blob_id, uint64_t offset,
                                              uint64_t n) const {
  return blobs_.readRange(blob_id, offset, n);
}

void JobService::persist(JobRecord const& rec) {
  if (Status st = store_.update(rec); !st)
    spdlog::error("job={} could not be saved: {}", rec.id, st.toString());
}

// ------------------------------------------------------------------------------------ workers

void JobService::workerLoop(int index) {
  for (;;) {
    std::shared_ptr<Active> a;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [this] { return stop_ || (!draining_ && !queue_.empty()); });
      if (stop_ || draining_) return;
      std::string id = queue_.front();
      queue_.pop_front();
      auto it = active_.find(id);
      if (it == active_.end() || it->second->rec.state != JobState::kQueued) continue;
      a = it->second;
      a->rec.state = JobState::kRunning;
      a->rec.attempt += 1;
      a->rec.started_ms = nowMs();
      a->rec.progress = Progress{};
      ++a->version;
      ++running_;
      updateGauges();
    }
    spdlog::info("job={} started on worker {} (attempt {})", a->rec.id, index, a->rec.attempt);
    persist(a->rec);
    notify(a->rec.id, false);
    runJob(a);
  }
}

void JobService::runJob(std::shared_ptr<Active> const& a) {
  std::string const id = a->rec.id;
  auto t0 = std::chrono::steady_clock::now();
  auto deadline = cfg_.max_job_seconds > 0
                      ? t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(cfg_.max_job_seconds))
                      : std::chrono::steady_clock::time_point::max();
  BakeInputs in;
  Status st;
  {
    auto mesh = blobs_.read(a->rec.mesh_blob_id);
    if (!mesh) st = mesh.status();
    else in.mesh_bytes = std::move(*mesh);
    in.mesh_name = a->rec.mesh_name;
    if (st && !a->rec.signal_blob_id.empty()) {
      auto sig = blobs_.read(a->rec.signal_blob_id);
      if (!sig) st = sig.status();
      else in.signal_bytes = std::move(*sig);
      in.signal_name = a->rec.signal_name;
    }
  }
  bool timed_out = false;
  std::string stage;
  auto stage_t0 = t0;
  auto last_persist = t0;
  ProgressCallback cb = [&](Progress const& p) -> bool {
    auto now = std::chrono::steady_clock::now();
    if (now > deadline) timed_out = true;
    if (a->cancel || abort_running_ || timed_out) return false;
    if (p.stage != stage) {
      if (!stage.empty())
        metrics_.stageFinished(stage, std::chrono::duration<double>(now - stage_t0).count());
      spdlog::debug("job={} stage {}", id, p.stage);
      stage = p.stage;
      stage_t0 = now;
    }
    JobRecord snapshot;
    bool save = false;
    {
      std::lock_guard lock(mu_);
      bool stage_changed = a->rec.progress.stage != p.stage;
      a->rec.progress = p;
      ++a->version;
      if (stage_changed || now - last_persist > std::chrono::duration<double>(cfg_.progress_persist_seconds)) {
        save = true;
        last_persist = now;
        snapshot = a->rec;
      }
    }
    if (save) persist(snapshot);
    notify(id, false);
    return true;
  };

  Result<BakeOutputs> out = st ? sigparam::bake(in, a->rec.options, cb) : Result<BakeOutputs>(st);
  auto now = std::chrono::steady_clock::now();
  if (!stage.empty()) metrics_.stageFinished(stage, std::chrono::duration<double>(now - stage_t0).count());
  double seconds = std::chrono::duration<double>(now - t0).count();
  if (now > deadline) timed_out = true;

  // Store the artifacts first: a SUCCEEDED record always points at durable blobs.
  std::vector<ArtifactRecord> artifacts;
  if (out) {
    for (BakeArtifact const& a : out->artifacts) {
      auto sha = blobs_.put(a.bytes);
      if (!sha) {
        out = Status(StatusCode::kInternal, "storing " + a.name + ": " + sha.status().message());
        break;
      }
      artifacts.push_back({a.name, *sha, a.bytes.size()});
    }
  }

  JobRecord rec;
  bool requeue = false;
  std::string outcome;
  {
    std::lock_guard lock(mu_);
    JobRecord& r = a->rec;
    if (out) {
      r.state = JobState::kSucceeded;
      r.artifacts = artifacts;
      r.error_code.clear();
      r.error_message.clear();
      outcome = "succeeded";
    } else if (a->cancel) {
      r.state = JobState::kCancelled;
      r.error_code = "CANCELLED";
      r.error_message = "cancelled by the client";
      outcome = "cancelled";
    } else if (timed_out) {
      r.state = JobState::kFailed;
      r.error_code = "DEADLINE_EXCEEDED";
      r.error_message = "the job ran longer than --max-job-seconds " + std::to_string(cfg_.max_job_seconds);
      outcome = "failed";
    } else if (abort_running_) {
      r.state = JobState::kQueued;  // interrupted by shutdown: runs again after a restart
      requeue = true;
      outcome = "interrupted";
    } else {
      r.state = JobState::kFailed;
      r.error_code = statusCodeName(out.status().code());
      r.error_message = out.status().message();
      outcome = "failed";
    }
    if (!requeue) r.finished_ms = nowMs();
    ++a->version;
    rec = r;
  }
  persist(rec);
  {
    std::lock_guard lock(mu_);
    --running_;
    active_.erase(id);
    updateGauges();
  }
  cv_.notify_all();
  if (outcome != "interrupted") metrics_.jobFinished(outcome, seconds);
  if (rec.state == JobState::kFailed) metrics_.jobFailed(rec.error_code);
  if (rec.state == JobState::kFailed)
    spdlog::warn("job={} FAILED after {:.2f}s: {}: {}", id, seconds, rec.error_code, rec.error_message);
  else
    spdlog::info("job={} {} after {:.2f}s", id, requeue ? "interrupted by shutdown (will re-run)" : jobStateName(rec.state), seconds);
  notify(id, false);
}

// ------------------------------------------------------------------------------------ watchers

uint64_t JobService::subscribe(std::string const& job_id, WatchFn fn) {
  std::lock_guard lock(watch_mu_);
  uint64_t t = next_token_++;
  watchers_[t] = {job_id, std::move(fn)};
  watchers_by_job_.emplace(job_id, t);
  return t;
}

void JobService::unsubscribe(uint64_t token) {
  std::lock_guard lock(watch_mu_);
  auto it = watchers_.find(token);
  if (it == watchers_.end()) return;
  auto range = watchers_by_job_.equal_range(it->second.first);
  for (auto j = range.first; j != range.second; ++j)
    if (j->second == token) {
      watchers_by_job_.erase(j);
      break;
    }
  watchers_.erase(it);
}

void JobService::notify(std::string const& id, bool heartbeat) {
  std::lock_guard lock(watch_mu_);
  auto range = watchers_by_job_.equal_range(id);
  for (auto j = range.first; j != range.second; ++j) watchers_[j->second].second(heartbeat);
}

void JobService::heartbeatLoop() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    hb_cv_.wait_for(lock, std::chrono::duration<double>(cfg_.heartbeat_seconds), [this] { return stop_; });
    if (stop_) break;
    lock.unlock();
    {
      std::lock_guard wl(watch_mu_);
      for (auto& [token, w] : watchers_) w.second(true);
    }
    lock.lock();
  }
}

}  // namespace sigparam::server
