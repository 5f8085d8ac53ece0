// SHA-256 (OpenSSL EVP) as lowercase hex: the content address of a blob (sigparam.v1.UploadHeader
// .sha256, blob_id), computed by the server and by the client SDK with this one implementation.
#pragma once

#include <string>
#include <string_view>

#include "sigparam/util/status.h"

namespace sigparam::wire {

// The 64 lowercase hex characters of the SHA-256 of `bytes`.
std::string sha256Hex(std::string_view bytes);
// The same of a whole file, read in 1 MiB pieces; NOT_FOUND when it cannot be opened, INTERNAL on a
// read error.
Result<std::string> sha256HexOfFile(std::string const& path);
// True for 64 lowercase hex characters (the form of a blob id).
bool isSha256Hex(std::string_view s);

}  // namespace sigparam::wire
