// Internal: the bytes of the buffers and images a glTF names (docs/FORMAT.md §1). They are
// resolved here, before tinygltf parses the document (which then sees neither buffers nor images):
// buffer 0 of a GLB without a uri is its BIN chunk, data: URIs are decoded by tinygltf's decoder,
// other URIs are files below GltfLoadOptions::base_dir read by readLocalFile (gltf_uri.h, which
// refuses what leaves the folder). tinygltf gets filesystem callbacks that read nothing and an
// image loader that refuses.
#pragma once

#include <tiny_gltf.h>

#include <vector>

#include "gltf_document.h"
#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

// The bytes of every buffer of the prevalidated document, in order (a data: URI must hold exactly
// byteLength bytes, a file at least byteLength, of which the first byteLength are taken). A
// fallback buffer of EXT_meshopt_compression gets none: tinygltf 2.7 would fill every URI-less
// buffer from the BIN chunk and fail on the larger fallback, but it never sees the buffers.
Status loadBuffers(GltfDocument const& doc, GltfLoadOptions const& o, Errors const& e,
                   std::vector<tinygltf::Buffer>& buffers);

// The file's images (their JSON, taken out of the document) listed in out.images; their bytes
// only when o.load_images: from a buffer view of `model`, a data: URI or a file (an unsafe URI is
// an error, an unreadable file a warning).
Status loadImages(json const& images, tinygltf::Model const& model, GltfLoadOptions const& o,
                  Errors const& e, LoadedMesh& out);

// Makes `loader` read no file and decode no image.
void disableTinyGltfIo(tinygltf::TinyGLTF& loader);

}  // namespace sigparam::gltf
