// Prometheus metrics (prometheus-cpp), served on --metrics-port when > 0.
#pragma once

#include <memory>
#include <string>

namespace sigparam::server {

class Metrics {
 public:
  // listen_address e.g. "0.0.0.0:9090"; empty = collect but do not serve.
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sigparam::server
