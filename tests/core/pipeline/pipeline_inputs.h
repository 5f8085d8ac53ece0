// The bundled low/high pairs as bake inputs, for the pipeline tests.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "sigparam/pipeline/bake_types.h"

namespace sigparam::testing {

inline std::string readFile(std::string const& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::string readData(std::string const& name) { return readFile(std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name); }

// MODEL-low.glb as the target with the normals of MODEL-high.glb.
inline BakeInputs bundledPair(std::string const& model) {
  BakeInputs in;
  in.mesh_bytes = readData(model + "-low.glb");
  in.mesh_name = model + "-low.glb";
  in.signal_bytes = readData(model + "-high.glb");
  in.signal_name = model + "-high.glb";
  return in;
}

// The JSON chunk of a GLB, and the bytes of the buffer view image `image` lives in.
inline nlohmann::json glbJson(std::string const& glb) {
  uint32_t length = 0;
  std::memcpy(&length, glb.data() + 12, 4);
  return nlohmann::json::parse(glb.substr(20, length));
}
inline std::string glbImageBytes(std::string const& glb, nlohmann::json const& doc, int image) {
  uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  size_t const bin = 20 + json_length + 8;
  nlohmann::json const& view = doc["bufferViews"][doc["images"][image]["bufferView"].get<int>()];
  return glb.substr(bin + view.value("byteOffset", 0), view["byteLength"].get<size_t>());
}

}  // namespace sigparam::testing
