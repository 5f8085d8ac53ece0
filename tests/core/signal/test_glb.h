// Test helpers: load a bundled GLB through the library's loader (mesh/gltf_io.h).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh.h"

namespace sigparam::test {

inline std::string testDataPath(std::string const& name) {
  return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name;
}

// Reads the file and loads it with loadGltf (no repair: the bundled files are clean). False and a
// message on failure.
inline bool loadTestGlb(std::string const& path, Mesh* mesh, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = "cannot open " + path;
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  Result<LoadedMesh> loaded = loadGltf(ss.str(), path);
  if (!loaded.isOk()) {
    *error = loaded.status().toString();
    return false;
  }
  *mesh = std::move(loaded.value().mesh);
  return true;
}

}  // namespace sigparam::test
