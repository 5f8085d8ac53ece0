// Internal: the files a glTF names by URI (docs/FORMAT.md §1). A URI that is not a data: URI is a
// path relative to the folder of the file, read only when it stays inside that folder: absolute
// paths, URIs with a scheme, ".." segments and symbolic links that lead out of the folder are
// refused with a message naming the URI and the reason. Shared by the loader (gltf_resources) and
// the packer (gltf_pack), so both follow the same rules.
#pragma once

#include <cstdint>
#include <string>

#include "gltf_errors.h"
#include "sigparam/util/status.h"

namespace sigparam::gltf {

// uri starts with "data:".
bool isDataUri(std::string const& uri);
// uri with its %XX escapes decoded.
std::string percentDecode(std::string const& uri);

// Why the (not data:) uri is not a safe relative path, or "" when it is one.
std::string unsafeUriReason(std::string const& uri);

// Reads the file that the relative `uri` names inside the folder base_dir into out. `where`
// ("buffer 0", "image 2") starts the message; errors are INVALID_ARGUMENT "<name>: <where>: URI
// '<uri>' refused: <reason>" when base_dir is "" or the URI is not safe (see the file comment),
// NOT_FOUND when the file cannot be read, RESOURCE_EXHAUSTED beyond max_bytes.
Status readLocalFile(std::string const& base_dir, std::string const& uri, std::string const& where,
                     Errors const& e, std::string& out, uint64_t max_bytes = uint64_t(1) << 32);

}  // namespace sigparam::gltf
