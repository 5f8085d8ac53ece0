#include "metrics.h"

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>


namespace sigparam::server {

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  std::unique_ptr<prometheus::Exposer> exposer;
  prometheus::Family<prometheus::Gauge>* queue_depth = nullptr;
  prometheus::Family<prometheus::Gauge>* running = nullptr;
  prometheus::Family<prometheus::Counter>* submitted = nullptr;
  prometheus::Family<prometheus::Histogram>* job_duration = nullptr;
  prometheus::Family<prometheus::Histogram>* stage_duration = nullptr;
  prometheus::Family<prometheus::Counter>* failures = nullptr;
  prometheus::Family<prometheus::Counter>* refused = nullptr;
  prometheus::Family<prometheus::Gauge>* ready = nullptr;
  prometheus::Family<prometheus::Counter>* expired = nullptr;
  prometheus::Family<prometheus::Counter>* collected = nullptr;
};

namespace {
prometheus::Histogram::BucketBoundaries durationBuckets() {
  return {0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800};
}
}  // namespace

Metrics::Metrics(std::string const& listen_address) : impl_(std::make_unique<Impl>()) {
  auto& r = *impl_->registry;
  impl_->queue_depth = &prometheus::BuildGauge().Name("sigparam_queue_depth")
                            .Help("Jobs waiting in the queue (of the whole store: every replica reports the same)").Register(r);
  impl_->running = &prometheus::BuildGauge().Name("sigparam_running_jobs")
                        .Help("Jobs running on this replica's workers").Register(r);
  impl_->submitted = &prometheus::BuildCounter().Name("sigparam_jobs_submitted_total")
                          .Help("Jobs accepted by SubmitJob").Register(r);
  impl_->job_duration = &prometheus::BuildHistogram().Name("sigparam_job_duration_seconds")
                             .Help("Wall time of a job run, by outcome").Register(r);
  impl_->stage_duration = &prometheus::BuildHistogram().Name("sigparam_stage_duration_seconds")
                               .Help("Wall time of a pipeline stage").Register(r);
  impl_->failures = &prometheus::BuildCounter().Name("sigparam_job_failures_total")
                         .Help("Jobs that ended FAILED, by status code").Register(r);
  impl_->refused = &prometheus::BuildCounter().Name("sigparam_rpc_errors_total")
                        .Help("RPCs answered with an error, by status code").Register(r);
  impl_->ready = &prometheus::BuildGauge().Name("sigparam_ready")
                     .Help("1 while readiness is SERVING (the store answers, no drain)").Register(r);
  impl_->expired = &prometheus::BuildCounter().Name("sigparam_leases_expired_total")
                       .Help("Expired leases this replica's reaper re-queued or failed").Register(r);
  impl_->collected = &prometheus::BuildCounter().Name("sigparam_collected_bytes_total")
                         .Help("Bytes of blobs and partial uploads this replica's collector deleted").Register(r);
  impl_->ready->Add({});
  impl_->expired->Add({});
  impl_->collected->Add({});
  impl_->queue_depth->Add({});
  impl_->running->Add({});
  impl_->submitted->Add({});
  if (!listen_address.empty()) {
    impl_->exposer = std::make_unique<prometheus::Exposer>(listen_address);
    impl_->exposer->RegisterCollectable(impl_->registry);
  }
}

Metrics::~Metrics() = default;

void Metrics::setQueueDepth(double n) { impl_->queue_depth->Add({}).Set(n); }
void Metrics::setRunningJobs(double n) { impl_->running->Add({}).Set(n); }
void Metrics::jobSubmitted() { impl_->submitted->Add({}).Increment(); }
void Metrics::jobFinished(std::string const& outcome, double seconds) {
  impl_->job_duration->Add({{"outcome", outcome}}, durationBuckets()).Observe(seconds);
}
void Metrics::stageFinished(std::string const& stage, double seconds) {
  impl_->stage_duration->Add({{"stage", stage}}, durationBuckets()).Observe(seconds);
}
void Metrics::jobFailed(std::string const& code) { impl_->failures->Add({{"code", code}}).Increment(); }
void Metrics::rpcRefused(std::string const& code) { impl_->refused->Add({{"code", code}}).Increment(); }
void Metrics::setReady(bool ready) { impl_->ready->Add({}).Set(ready ? 1 : 0); }
void Metrics::leasesExpired(double n) { impl_->expired->Add({}).Increment(n); }
void Metrics::collected(double bytes) { impl_->collected->Add({}).Increment(bytes); }

}  // namespace sigparam::server
