// The whole bake as one call: load the target mesh and the signal source, build charts, compute the
// per-face tensors, parameterize, pack, bake the texture, evaluate, and return the three artifacts.
// The CLI's local `sigparam bake` and the server's workers both call this.
#pragma once

#include <cstdint>
#include <string>

#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct BakeOptions {
  std::string signal_kind = "normal";  // "normal", "color" or "attribute:NAME"
  std::string metric = "linear";       // "linear", "constant" or "stretch"
  std::string charts = "auto";         // "auto", "uv", "components" or "attribute:NAME"
  int size = 0;               // texture width = height in texels; 0 = choose (target_sae or 512)
  double target_sae = 0;      // > 0: smallest power-of-two size whose predicted SAE meets it, then
                              // one size up while the measured SAE misses it (up to max_size, and
                              // only while each doubling lowers it by at least 1.3x); the sizes
                              // tried are report.json's sae.baked_sizes
  int bits = 8;               // 8 or 16 bits per channel
  int gutter = 2;             // gutter width in texels
  double stretch_fraction = -1;  // < 0: the documented default of the metric
  int threads = 1;            // worker threads inside this bake (results do not depend on it)
  uint64_t seed = 1;          // seed of the SAE evaluation's sample points
  int64_t max_faces = 2'000'000;     // refuse meshes with more faces (RESOURCE_EXHAUSTED)
  int max_size = 8192;               // refuse larger textures (RESOURCE_EXHAUSTED)
};

struct BakeInputs {
  std::string mesh_bytes;    // the target mesh (GLB/glTF bytes; OFF/OBJ/PLY by name)
  std::string mesh_name;     // file name, used for error messages and the format
  std::string signal_bytes;  // the high-resolution mesh carrying the signal; empty = target itself
  std::string signal_name;
};

struct BakeOutputs {
  std::string result_glb;   // glTF binary with TEXCOORD_0 and asset.extras.signal
  std::string texture_png;  // the baked texture
  std::string report_json;  // report.json (see README)
};

// Validates options (INVALID_ARGUMENT naming the field), then runs every stage. Progress stages:
// "load", "signal", "charts", "tensors", "param", "pack", "bake", "eval".
Result<BakeOutputs> bake(BakeInputs const& inputs, BakeOptions const& options,
                         ProgressCallback const& progress = {});

}  // namespace sigparam
