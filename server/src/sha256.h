// SHA-256 of byte strings and files (OpenSSL EVP), as lowercase hex.
#pragma once

#include <string>
#include <string_view>

#include "sigparam/util/status.h"

namespace sigparam::server {

std::string sha256Hex(std::string_view bytes);
// Hashes a whole file by streaming it; NOT_FOUND / INTERNAL on I/O errors.
Result<std::string> sha256HexOfFile(std::string const& path);
// True for 64 lowercase hex characters.
bool isSha256Hex(std::string_view s);

}  // namespace sigparam::server
