#include "auth.h"

#include <fstream>
#include <sstream>

#include "sigparam/wire/sha256.h"

namespace sigparam::server {

Result<Auth> Auth::fromTokensFile(std::string const& path) {
  std::ifstream in(path);
  if (!in) return invalidArgument("--auth-tokens-file: cannot read " + path);
  Auth a;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    std::istringstream words(line);
    std::string token, role, extra;
    if (!(words >> token) || token[0] == '#') continue;
    words >> role >> extra;
    if ((!role.empty() && role != "admin") || !extra.empty())
      return invalidArgument("--auth-tokens-file: " + path + " line " + std::to_string(n) +
                             ": expected TOKEN or TOKEN admin");
    a.tokens_[token] = role == "admin";
  }
  if (a.tokens_.empty()) return invalidArgument("--auth-tokens-file: no tokens in " + path);
  return a;
}

Result<Caller> Auth::authenticate(std::optional<std::string> const& header, std::string const& peer_ip,
                                  std::string const& cert_subject) const {
  if (tokens_.empty()) {
    if (!cert_subject.empty()) return Caller{"mtls:" + cert_subject, admin_subjects_.count(cert_subject) > 0};
    return Caller{"ip:" + peer_ip, false};
  }
  static constexpr std::string_view kPrefix = "Bearer ";
  if (!header || header->size() <= kPrefix.size() || header->compare(0, kPrefix.size(), kPrefix) != 0)
    return Status(StatusCode::kUnauthenticated, "missing credentials: send metadata 'authorization: Bearer <token>'");
  auto it = tokens_.find(header->substr(kPrefix.size()));
  if (it == tokens_.end()) return Status(StatusCode::kPermissionDenied, "unknown bearer token");
  return Caller{"token:" + wire::sha256Hex(it->first).substr(0, 12), it->second};
}

}  // namespace sigparam::server
