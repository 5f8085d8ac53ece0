// Packing a glTF and the files it names into one self-contained GLB (docs/FORMAT.md §1): the form
// in which a .gltf with external buffers and images goes to a server, which reads only the bytes
// it is given. The SDK packs with it before an upload (BakeInputs::mesh_dir, signal_dir).
#pragma once

#include <string>
#include <string_view>

#include "sigparam/util/status.h"

namespace sigparam {

// `bytes` is a .gltf (JSON) or a .glb whose relative URIs name files in the folder base_dir, read
// with the rules of GltfLoadOptions::base_dir: absolute paths, URIs with a scheme, ".." segments
// and symbolic links that leave the folder are refused, the message naming the URI. The result is
// a GLB holding every buffer and image that named a file: buffer 0 is the BIN chunk (the input's
// BIN chunk, then each external buffer at a 4-byte aligned offset; the buffer views, also those of
// EXT_meshopt_compression, moved with them), an image file becomes a buffer view (mimeType from
// the file's signature, else its extension). data: URIs and the fallback buffers of
// EXT_meshopt_compression stay (a fallback's uri is dropped, never read); every other property,
// extension and index (buffer views, accessors, meshes, nodes, ...) is kept, so the packed file
// loads to the same surface and hierarchy. Bytes that name no file are returned unchanged.
// `name` is used in messages. Errors: INVALID_ARGUMENT (a malformed file, a refused URI), NOT_FOUND
// (a named file that cannot be read), RESOURCE_EXHAUSTED (a GLB over 4 GiB).
Result<std::string> packGltf(std::string_view bytes, std::string const& base_dir, std::string_view name);

}  // namespace sigparam
