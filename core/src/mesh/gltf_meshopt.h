// Internal: EXT_meshopt_compression (docs/FORMAT.md §1). A compressed buffer view names, in its
// extension, the bytes of another buffer that hold its data encoded by meshoptimizer; its own
// buffer is usually a "fallback" buffer without data (extensions.EXT_meshopt_compression.fallback).
// The views are decoded with meshoptimizer 0.18's decoders (vertex codec, index codecs, the
// OCTAHEDRAL / QUATERNION / EXPONENTIAL filters) into buffers of their own, before any accessor is
// read, so that the rest of the reader sees plain buffer views. KHR_meshopt_compression (the newer
// codec, which 0.18 cannot decode) is refused by name by the JSON pre-pass.
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <string>
#include <vector>

#include "gltf_document.h"
#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

enum class MeshoptMode { kAttributes, kTriangles, kIndices };
enum class MeshoptFilter { kNone, kOctahedral, kQuaternion, kExponential };

// The extension object of one compressed buffer view.
struct MeshoptView {
  int view = -1;          // the compressed buffer view
  int buffer = -1;        // the buffer holding the encoded bytes
  size_t offset = 0;      // their place in it
  size_t length = 0;
  size_t stride = 0;      // bytes per element of the decoded data
  size_t count = 0;       // elements
  MeshoptMode mode = MeshoptMode::kAttributes;
  MeshoptFilter filter = MeshoptFilter::kNone;
};

// Why the shape of v (stride for its mode and filter: ATTRIBUTES a multiple of 4 up to 256,
// OCTAHEDRAL 4 or 8, QUATERNION 8; TRIANGLES and INDICES 2 or 4 without filter, TRIANGLES a count
// that is a multiple of 3) is not one meshoptimizer decodes, or "".
std::string meshoptShapeProblem(MeshoptView const& v);

// The compressed buffer views of the prevalidated document, each checked: fields present and of
// their types, mode and filter known, stride allowed for them (ATTRIBUTES: a multiple of 4 up to
// 256; TRIANGLES and INDICES: 2 or 4; TRIANGLES: count a multiple of 3), the decoded size
// count × stride equal to the view's byteLength, count within the loader's limits
// (RESOURCE_EXHAUSTED).
Status readMeshoptViews(json const& root, GltfLoadOptions const& o, Errors const& e,
                        std::vector<MeshoptView>& out);

// Decodes `v` from the `size` encoded bytes at `src` into out (count × stride bytes). False with
// the reason in `why` when v's shape is not one meshoptimizer decodes (meshoptShapeProblem) or the
// bytes are not a valid encoding of that many elements.
bool decodeMeshopt(unsigned char const* src, size_t size, MeshoptView const& v,
                   std::vector<unsigned char>& out, std::string& why);

// Decodes every compressed view of `model` (its buffers loaded) into a buffer appended to
// model.buffers, and points the view at it. INVALID_ARGUMENT "mesh M primitive P: NAME accessor A:
// bufferView N: EXT_meshopt_compression: <reason>" (the first primitive of `root` that reads the
// view) for encoded bytes outside their buffer or that do not decode.
Status decodeMeshoptViews(std::vector<MeshoptView> const& views, json const& root, tinygltf::Model& model,
                          Errors const& e);

}  // namespace sigparam::gltf
