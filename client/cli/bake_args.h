// Arguments of `sigparam bake`, shared by the local bake and the remote (--server) bake.
#pragma once

#include <string>

#include "sigparam/pipeline/bake_types.h"

namespace sigparam::cli {

struct BakeCliArgs {
  std::string mesh_path;     // LOW: target mesh (GLB/glTF/OFF/OBJ/PLY)
  std::string signal_path;   // --signal HIGH: mesh carrying the signal; empty = target itself
  std::string out_dir;       // -o OUTDIR: receives result.glb, texture.png, report.json
  BakeOptions options;       // every bake option (signal kind, metric, size, target SAE, bits, ...)
  // Remote bake (empty server = local).
  std::string server;        // --server HOST:PORT
  std::string token;         // --token (bearer) or env SIGPARAM_TOKEN
  std::string tls_ca;        // --tls-ca PEM: enables TLS
  std::string tls_cert;      // --tls-cert PEM client certificate (mTLS)
  std::string tls_key;       // --tls-key PEM client key (mTLS)
  bool quiet = false;        // --quiet: no progress output
};

}  // namespace sigparam::cli
