// The bundled low/high pairs as bake inputs, for the pipeline tests.
#pragma once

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

}  // namespace sigparam::testing
