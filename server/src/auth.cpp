#include "auth.h"

#include <fstream>

#include "sigparam/wire/sha256.h"

namespace sigparam::server {

Result<TokenAuth> TokenAuth::fromFile(std::string const& path) {
  std::ifstream in(path);
  if (!in) return invalidArgument("--auth-tokens-file: cannot read " + path);
  TokenAuth a;
  a.enabled_ = true;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
      line.pop_back();
    size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    a.tokens_.insert(line.substr(b));
  }
  if (a.tokens_.empty()) return invalidArgument("--auth-tokens-file: no tokens in " + path);
  return a;
}

Result<std::string> TokenAuth::authenticate(std::optional<std::string> const& header,
                                            std::string const& peer_ip) const {
  if (!enabled_) return "ip:" + peer_ip;
  static constexpr std::string_view kPrefix = "Bearer ";
  if (!header || header->size() <= kPrefix.size() || header->compare(0, kPrefix.size(), kPrefix) != 0)
    return Status(StatusCode::kUnauthenticated,
                  "missing credentials: send metadata 'authorization: Bearer <token>'");
  std::string token = header->substr(kPrefix.size());
  if (!tokens_.count(token)) return Status(StatusCode::kPermissionDenied, "unknown bearer token");
  return "token:" + wire::sha256Hex(token).substr(0, 12);
}

}  // namespace sigparam::server
