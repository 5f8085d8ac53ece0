// Bearer-token authentication. With --auth-tokens-file every RPC of the Sigparam service (not health,
// not reflection) needs metadata `authorization: Bearer <token>`:
//   no such header, or not of the form "Bearer <token>"  -> UNAUTHENTICATED
//   a well-formed token that is not in the file          -> PERMISSION_DENIED
// The file has one token per line; blank lines and lines starting with '#' are ignored.
#pragma once

#include <optional>
#include <set>
#include <string>

#include "sigparam/util/status.h"

namespace sigparam::server {

class TokenAuth {
 public:
  TokenAuth() = default;  // disabled: every caller is accepted
  static Result<TokenAuth> fromFile(std::string const& path);
  bool enabled() const { return enabled_; }
  // The client id ("token:<first 12 hex of sha256(token)>", or "ip:<peer ip>" without auth), or
  // kUnauthenticated / kPermissionDenied. peer_ip identifies the client when auth is disabled.
  Result<std::string> authenticate(std::optional<std::string> const& authorization_header,
                                   std::string const& peer_ip) const;

 private:
  bool enabled_ = false;
  std::set<std::string> tokens_;
};

}  // namespace sigparam::server
