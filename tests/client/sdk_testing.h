// Test helpers shared by the tests that drive servers through the C++ SDK (tests/client,
// tests/server/farm_test.cpp): a client with patient retries, the mushroom pair, a lion-head
// request, and the comparison of report.json files that differ only in their measured durations.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "server/server_process.h"
#include "sigparam/client/client.h"

namespace sigparam::test {

inline std::unique_ptr<client::Client> connectSdk(std::string const& addr, std::string const& token = "") {
  client::ClientOptions o;
  o.server = addr;
  o.token = token;
  o.max_retries = 60;
  o.retry_backoff_seconds = 0.1;
  auto c = client::Client::connect(o);
  EXPECT_TRUE(c.isOk()) << c.status().toString();
  return c ? std::move(*c) : nullptr;
}

// mushroom-low.glb with the signal of mushroom-high.glb.
inline BakeInputs mushroom() {
  BakeInputs in;
  in.mesh_bytes = readAll(dataPath("mushroom-low.glb"));
  in.mesh_name = "mushroom-low.glb";
  in.signal_bytes = readAll(dataPath("mushroom-high.glb"));
  in.signal_name = "mushroom-high.glb";
  return in;
}

// Uploads lion-head-low.glb and lion-head-high.glb through c: a request to bake them at `size`
// (seconds at 1024, for cancel and kill tests).
inline client::SubmitRequest lionHeadRequest(client::Client& c, int size = 1024) {
  auto low = c.upload(readAll(dataPath("lion-head-low.glb")));
  auto high = c.upload(readAll(dataPath("lion-head-high.glb")));
  EXPECT_TRUE(low.isOk() && high.isOk());
  client::SubmitRequest r;
  r.mesh_blob_id = low ? low->blob_id : "";
  r.mesh_name = "lion-head-low.glb";
  r.signal_blob_id = high ? high->blob_id : "";
  r.signal_name = "lion-head-high.glb";
  r.options.size = size;
  return r;
}

// The bytes of one artifact of a bake; a missing artifact fails the test (and compares as empty).
inline std::string const& artifact(BakeOutputs const& out, std::string const& name) {
  static std::string const kNone;
  std::string const* b = out.find(name);
  if (!b) ADD_FAILURE() << "no artifact " << name;
  return b ? *b : kNone;
}

// report.json without its measured stage durations ("seconds").
inline std::string withoutSeconds(std::string const& report) {
  nlohmann::json j = nlohmann::json::parse(report);
  j.erase("seconds");
  return j.dump();
}

}  // namespace sigparam::test
