// Internal: decoding glTF accessors (docs/FORMAT.md §1). Every buffer view, accessor (strided,
// sparse) and component type is checked against the loaded buffers before a byte is read.
#pragma once

#include <tiny_gltf.h>

#include <string>
#include <vector>

#include "gltf_errors.h"

namespace sigparam::gltf {

// Bytes of one component of type ct (TINYGLTF_COMPONENT_TYPE_*), 0 for an unknown type.
int componentSize(int ct);
// Components of an accessor type (SCALAR 1 .. VEC4 4), 0 for matrices and unknown types.
int numComponents(int type);
// "SCALAR", "VEC2", ... for messages.
char const* typeName(int type);
// The component of type ct at p, as a double; normalized integers mapped to [0, 1] or [-1, 1].
double decodeComponent(unsigned char const* p, int ct, bool normalized);

// What a use of an accessor accepts.
struct AccessorSpec {
  char const* role;           // "POSITION", "indices", ...
  std::vector<int> types;     // allowed TINYGLTF_TYPE_*
  bool allow_float = true;
  bool allow_norm_u8_u16 = false;  // normalized unsigned byte / short
  bool allow_any = false;          // any component type, normalized as declared
  bool indices = false;            // unsigned byte / short / int, not normalized
  bool allow_snorm = false;        // normalized signed byte / short (KHR_mesh_quantization NORMAL)
  bool allow_small_ints = false;   // byte / short, signed or not, normalized or not (KHR_mesh_quantization)
  bool quantizable = false;        // KHR_mesh_quantization widens what this role accepts
};

// The vertex attributes the reader keeps: POSITION, NORMAL, TANGENT, COLOR_0, TEXCOORD_0, the further
// UV sets TEXCOORD_1, TEXCOORD_2, ... (as attributes of that name, 2 columns, as stored: a quantized
// one is dequantized by its textureInfo's KHR_texture_transform when it is sampled) and '_' names.
bool isKeptAttribute(std::string const& name);
// TEXCOORD_1, TEXCOORD_2, ... (not TEXCOORD_0).
bool isFurtherTexcoord(std::string const& name);
// The spec of a kept attribute; `quantized`: the file uses KHR_mesh_quantization (POSITION and
// TEXCOORD_0 may then be 8/16-bit integers, NORMAL and TANGENT normalized signed 8/16-bit integers).
AccessorSpec specFor(std::string const& name, bool quantized = false);
// The spec of a primitive's indices.
AccessorSpec indicesSpec();

// Checks and reads the accessors of a parsed model whose buffers are loaded.
class AccessorReader {
 public:
  AccessorReader(tinygltf::Model const& model, Errors const& e) : m_(model), e_(e) {}

  // Every buffer view inside its buffer.
  Status checkBufferViews() const;

  // Validates accessor `index` for `spec` (type, component type, ranges, sparse indices) and
  // returns its shape; ctx ("mesh M primitive P") starts the message.
  Status check(int index, AccessorSpec const& spec, std::string const& ctx, int* ncomp,
               size_t* count) const;

  // Reads a checked accessor into count x ncomp doubles (row-major), normalized as declared.
  void read(int index, std::vector<double>& out) const;

 private:
  unsigned char const* viewData(int view) const;
  tinygltf::Model const& m_;
  Errors const& e_;
};

}  // namespace sigparam::gltf
