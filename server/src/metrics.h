// Prometheus metrics (prometheus-cpp), served on --metrics-port when > 0, on the host of --listen
// unless --metrics-address says otherwise.
#pragma once

#include <memory>
#include <string>

namespace sigparam::server {

class Metrics {
 public:
  // listen_address e.g. "127.0.0.1:9090"; empty = collect but do not serve.
  explicit Metrics(std::string const& listen_address);
  ~Metrics();
  void setQueueDepth(double n);
  void setRunningJobs(double n);
  void jobSubmitted();
  // outcome: "succeeded", "failed", "cancelled"
  void jobFinished(std::string const& outcome, double seconds);
  void stageFinished(std::string const& stage, double seconds);
  // code: StatusCode name
  void jobFailed(std::string const& code);
  void rpcRefused(std::string const& code);
  // 1 while readiness is SERVING.
  void setReady(bool ready);
  void leasesExpired(double n);
  void collected(double bytes);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sigparam::server
