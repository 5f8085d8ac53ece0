// Internal: the resources a glTF file names by URI (buffers, images). data: URIs are decoded with
// tinygltf's decoder; any other URI is a file relative to GltfLoadOptions::base_dir, refused when
// there is none, and always refused when absolute, with a scheme or leaving the base directory.
// tinygltf gets filesystem callbacks confined to the base directory and an image loader that refuses.
#pragma once

#include <tiny_gltf.h>

#include <string>

#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

// uri starts with "data:".
bool isDataUri(std::string const& uri);
// uri with its %XX escapes decoded.
std::string percentDecode(std::string const& uri);

// OK when uri (not a data: URI) may be read: a base directory is set and uri is a safe relative path.
Status checkExternalUri(std::string const& uri, std::string const& where, GltfLoadOptions const& o,
                        Errors const& e);

// The bytes of a data: URI (base64) in `out`; false when it is not one tinygltf decodes.
bool decodeDataUri(std::string const& uri, std::string& out);

// Reads the external file `uri` (checked by checkExternalUri) below o.base_dir; false and `err`
// when it cannot be read or leaves the base directory.
bool readExternal(std::string const& uri, GltfLoadOptions const& o, std::string& out, std::string& err);

// tinygltf's filesystem callbacks, confined to base_dir (which the object holds, and must outlive
// the loader), and its image loader, which refuses (images never reach tinygltf's decoders).
class TinyGltfHooks {
 public:
  explicit TinyGltfHooks(std::string base_dir) : base_dir_(std::move(base_dir)) {}
  void install(tinygltf::TinyGLTF& loader);

 private:
  std::string base_dir_;
};

}  // namespace sigparam::gltf
