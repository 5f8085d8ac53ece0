#include "runner.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "sigparam/pipeline/bake.h"

namespace sigparam::server {
namespace {

std::chrono::milliseconds ms(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
}

}  // namespace

Runner::Runner(ServiceConfig const& cfg, JobStore& jobs, BlobStore& blobs, Metrics& metrics, ServiceState& state)
    : cfg_(cfg), jobs_(jobs), blobs_(blobs), metrics_(metrics), state_(state) {}

Runner::~Runner() { stop(); }

void Runner::start() {
  for (int i = 0; i < cfg_.workers; ++i) workers_.emplace_back([this, i] { workerLoop(i); });
  lease_thread_ = std::thread([this] { leaseLoop(); });
}

void Runner::wake() {
  {
    std::lock_guard lock(mu_);
    ++wake_;
  }
  cv_.notify_all();
}

int Runner::running() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(runs_.size());
}

void Runner::updateGauge() { metrics_.setRunningJobs(static_cast<double>(runs_.size())); }

void Runner::drain(double grace_seconds) {
  wake();
  std::unique_lock lock(mu_);
  if (!runs_.empty()) spdlog::info("draining: waiting up to {}s for {} running job(s)", grace_seconds, runs_.size());
  cv_.wait_for(lock, ms(grace_seconds), [this] { return runs_.empty() && claiming_ == 0; });
  if (!runs_.empty() || claiming_ > 0) {
    spdlog::warn("drain grace period over: stopping {} running job(s); they go back to the queue", runs_.size());
    cv_.wait(lock, [this] { return claiming_ == 0; });
    for (auto& [id, run] : runs_) run->abort = true;
    cv_.wait(lock, [this] { return runs_.empty(); });
  }
}

void Runner::stop() {
  stopping_ = true;
  {
    std::lock_guard lock(mu_);
    stop_ = true;
    for (auto& [id, run] : runs_) run->abort = true;
  }
  cv_.notify_all();
  lease_cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
  if (lease_thread_.joinable()) lease_thread_.join();
}

void Runner::jobChanged(std::string const& id, uint64_t, bool cancel_requested) {
  if (!cancel_requested) return;
  std::lock_guard lock(mu_);
  auto it = runs_.find(id);
  if (it != runs_.end()) it->second->cancel = true;
}

void Runner::resync() {
  {
    std::lock_guard lock(mu_);
    force_renew_ = true;
  }
  lease_cv_.notify_all();
  wake();
}

// ------------------------------------------------------------------------------------ workers

void Runner::workerLoop(int index) {
  // Bake threads (and the threads a bake's parallelFor starts, which inherit it) run at a lower
  // priority than the RPC and health threads of the same process.
  if (cfg_.worker_nice != 0 &&
      ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), cfg_.worker_nice) != 0)
    spdlog::warn("worker {}: cannot set nice {}: {}", index, cfg_.worker_nice, std::strerror(errno));
  uint64_t seen = 0;
  auto wait = std::chrono::milliseconds(0);
  for (;;) {
    {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, wait, [&] { return stop_ || wake_ != seen; });
      if (stop_) return;
      seen = wake_;
      if (state_.draining || !state_.store_ready) {
        wait = std::chrono::milliseconds(1000);
        continue;
      }
    }
    {
      std::lock_guard lock(mu_);
      ++claiming_;
    }
    auto c = jobs_.claim(cfg_.replica_id, cfg_.lease_seconds);
    std::shared_ptr<Run> run;
    {
      // A claimed job is in runs_ before a drain can see no claim in flight.
      std::lock_guard lock(mu_);
      --claiming_;
      if (c && c->job) {
        run = std::make_shared<Run>();
        run->lease = {c->job->id, c->job->attempt};
        run->owner = c->job->owner;
        run->renewed = run->saved = Clock::now();
        runs_[c->job->id] = run;
        updateGauge();
      }
    }
    cv_.notify_all();
    if (!c) {
      spdlog::warn("worker {}: cannot claim a job: {}", index, c.status().toString());
      wait = std::chrono::milliseconds(1000);
      continue;
    }
    if (!c->job) {
      // Notifications wake the worker; this poll only covers a missed one and the end of a backoff.
      wait = std::chrono::milliseconds(c->retry_in_ms > 0 ? std::min<int64_t>(c->retry_in_ms, 2000) : 2000);
      continue;
    }
    runJob(std::move(*c->job), run, index);
    wait = std::chrono::milliseconds(0);
  }
}

Status Runner::whileHeld(Run& run, std::function<Status()> const& op) {
  for (;;) {
    Status st = op();
    if (st || st.code() != StatusCode::kUnavailable || run.lost) return st;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

Status Runner::readInput(Run& run, std::string const& field, std::string const& blob_id, std::string* bytes) {
  Status st = whileHeld(run, [&] {
    auto b = blobs_.read(blob_id, 0, UINT64_MAX);
    if (b) *bytes = std::move(*b);
    return b ? Status::ok() : b.status();
  });
  return st ? st : Status(st.code(), field + ": " + st.message());
}

void Runner::markLost(Run& run, std::string const& why) {
  {
    std::lock_guard lock(run.mu);
    if (run.lost) return;
    run.lost_reason = why;
  }
  run.lost = true;
  spdlog::warn("job={} attempt {}: lease lost ({}); stopping its bake", run.lease.id, run.lease.attempt, why);
}

void Runner::runJob(JobRecord rec, std::shared_ptr<Run> const& run, int worker) {
  std::string const id = rec.id;
  spdlog::info("job={} started on worker {} (attempt {}, replica {})", id, worker, rec.attempt, cfg_.replica_id);
  auto t0 = Clock::now();
  auto deadline = cfg_.max_job_seconds > 0 ? t0 + ms(cfg_.max_job_seconds) : Clock::time_point::max();

  BakeInputs in;
  in.mesh_name = rec.mesh_name;
  Status st = readInput(*run, "mesh_blob_id", rec.mesh_blob_id, &in.mesh_bytes);
  if (st && !rec.signal_blob_id.empty()) {
    in.signal_name = rec.signal_name;
    st = readInput(*run, "signal_blob_id", rec.signal_blob_id, &in.signal_bytes);
  }

  bool timed_out = false;
  std::string stage;
  auto stage_t0 = t0;
  ProgressCallback cb = [&](Progress const& p) -> bool {
    auto now = Clock::now();
    if (now > deadline) timed_out = true;
    if (stopping_) run->abort = true;
    if (run->cancel || run->lost || run->abort || timed_out) return false;
    if (p.stage != stage) {
      if (!stage.empty()) metrics_.stageFinished(stage, std::chrono::duration<double>(now - stage_t0).count());
      spdlog::debug("job={} stage {}", id, p.stage);
      stage = p.stage;
      stage_t0 = now;
    }
    bool stage_changed;
    {
      std::lock_guard lock(run->mu);
      stage_changed = run->saved_stage != p.stage;
      run->latest = p;
      run->dirty = true;
    }
    if (stage_changed) lease_cv_.notify_all();
    return true;
  };

  BakeOptions options = rec.options;
  options.max_memory_bytes = jobMemoryBytes(cfg_);  // this replica's limit (not stored with the job)
  Result<BakeOutputs> out = st ? sigparam::bake(in, options, cb) : Result<BakeOutputs>(st);
  auto now = Clock::now();
  if (!stage.empty()) metrics_.stageFinished(stage, std::chrono::duration<double>(now - stage_t0).count());
  double seconds = std::chrono::duration<double>(now - t0).count();
  if (now > deadline) timed_out = true;

  Finish f;
  std::string outcome;
  if (out && !run->lost) {
    // Store the artifacts first: a SUCCEEDED record always points at durable blobs.
    for (BakeArtifact const& a : out->artifacts) {
      std::string sha;
      Status put = whileHeld(*run, [&] {
        auto r = blobs_.put(rec.owner, a.bytes);
        if (r) sha = *r;
        return r ? Status::ok() : r.status();
      });
      if (!put) {
        out = Status(StatusCode::kInternal, "storing " + a.name + ": " + put.message());
        break;
      }
      f.artifacts.push_back({a.name, sha, a.bytes.size()});
    }
  }
  if (run->lost) {
    outcome = "lost";
  } else if (out) {
    f.state = JobState::kSucceeded;
    outcome = "succeeded";
  } else if (run->cancel) {
    f = {JobState::kCancelled, "CANCELLED", "cancelled by the client", {}, {}};
    outcome = "cancelled";
  } else if (timed_out) {
    f = {JobState::kFailed, "DEADLINE_EXCEEDED",
         "the job ran longer than --max-job-seconds " + std::to_string(cfg_.max_job_seconds), {}, {}};
    outcome = "failed";
  } else if (run->abort) {
    outcome = "interrupted";
  } else {
    f = {JobState::kFailed, statusCodeName(out.status().code()), out.status().message(), {}, {}};
    outcome = "failed";
  }

  {
    std::lock_guard lock(run->mu);
    f.progress = run->latest;
  }
  Status done;
  if (outcome == "interrupted") {
    done = jobs_.release(cfg_.replica_id, run->lease, "replica " + cfg_.replica_id + " shut down", retryPolicy());
    if (done) spdlog::info("job={} interrupted by the shutdown of this replica after {:.2f}s: back in the queue", id, seconds);
  } else if (outcome != "lost") {
    done = whileHeld(*run, [&] { return jobs_.finish(cfg_.replica_id, run->lease, f); });
    if (done && f.state == JobState::kFailed)
      spdlog::warn("job={} FAILED after {:.2f}s: {}: {}", id, seconds, f.error_code, f.error_message);
    else if (done)
      spdlog::info("job={} {} after {:.2f}s", id, jobStateName(f.state), seconds);
  }
  if (outcome == "lost" || (!done && done.code() == StatusCode::kFailedPrecondition)) {
    std::string why;
    {
      std::lock_guard lock(run->mu);
      why = run->lost_reason;
    }
    spdlog::warn("job={} attempt {}: result discarded after {:.2f}s: {}", id, rec.attempt, seconds,
                 done ? why : done.message());
    outcome = "lost";
  } else if (!done) {
    spdlog::error("job={} attempt {}: cannot record its end ({}); its lease will expire", id, rec.attempt,
                  done.toString());
    outcome = "lost";
  }
  if (outcome != "interrupted") metrics_.jobFinished(outcome, seconds);
  if (outcome == "failed") metrics_.jobFailed(f.error_code);
  {
    std::lock_guard lock(mu_);
    runs_.erase(id);
    updateGauge();
  }
  cv_.notify_all();
}

// ------------------------------------------------------------------------------------ leases

void Runner::leaseLoop() {
  auto const renew_every = ms(cfg_.lease_seconds / 3);
  auto const progress_every = ms(cfg_.progress_seconds);
  for (;;) {
    std::vector<std::shared_ptr<Run>> runs;
    bool force;
    {
      std::unique_lock lock(mu_);
      lease_cv_.wait_for(lock, std::min(progress_every, renew_every));
      if (stop_ && runs_.empty()) return;
      for (auto& [id, r] : runs_) runs.push_back(r);
      force = force_renew_;
      force_renew_ = false;
    }
    auto now = Clock::now();
    // Progress (a stage change at once), which renews the lease too.
    for (auto& r : runs) {
      Progress p;
      {
        std::lock_guard lock(r->mu);
        if (!r->dirty || (r->latest.stage == r->saved_stage && now - r->saved < progress_every)) continue;
        p = r->latest;
        r->dirty = false;
      }
      Status st = jobs_.saveProgress(cfg_.replica_id, r->lease, p, cfg_.lease_seconds);
      if (st.code() == StatusCode::kFailedPrecondition) markLost(*r, "the job was re-queued or ended elsewhere");
      std::lock_guard lock(r->mu);
      if (st) {
        r->renewed = r->saved = Clock::now();
        r->saved_stage = p.stage;
      } else {
        r->dirty = true;
      }
    }
    // Renewals of the leases due, in one transaction.
    std::vector<Lease> due;
    std::vector<std::shared_ptr<Run>> due_runs;
    for (auto& r : runs) {
      std::lock_guard lock(r->mu);
      if (force || now - r->renewed >= renew_every) {
        due.push_back(r->lease);
        due_runs.push_back(r);
      }
    }
    if (!due.empty()) {
      auto checks = jobs_.renew(cfg_.replica_id, due, cfg_.lease_seconds);
      if (checks) {
        auto at = Clock::now();
        for (size_t i = 0; i < checks->size(); ++i) {
          auto& r = *due_runs[i];
          if (!(*checks)[i].held) {
            markLost(r, "the job was re-queued or ended elsewhere");
            continue;
          }
          if ((*checks)[i].cancel_requested) r.cancel = true;
          std::lock_guard lock(r.mu);
          r.renewed = at;
        }
      } else {
        spdlog::warn("cannot renew {} lease(s): {}", due.size(), checks.status().toString());
      }
    }
    // Without the database for longer than the lease, another replica may run the job by now.
    now = Clock::now();
    for (auto& r : runs) {
      Clock::time_point renewed;
      {
        std::lock_guard lock(r->mu);
        renewed = r->renewed;
      }
      if (now - renewed > ms(cfg_.lease_seconds))
        markLost(*r, "no renewal for " + std::to_string(cfg_.lease_seconds) + " s: the store is unreachable");
    }
  }
}

}  // namespace sigparam::server
