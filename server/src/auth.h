// Who is calling: the identity that owns the jobs and blobs it creates (job_store.h's Caller).
// With --auth-tokens-file every RPC of the Sigparam service (not health, not reflection) needs
// metadata `authorization: Bearer <token>`:
//   no such header, or not of the form "Bearer <token>"  -> UNAUTHENTICATED
//   a well-formed token that is not in the file          -> PERMISSION_DENIED
// and the identity is "token:<first 12 hex of sha256(token)>". The file has one token per line,
// optionally followed by the word `admin` (that token sees every identity's jobs and blobs);
// blank lines and lines starting with '#' are ignored.
// Without tokens, a verified client certificate (--tls-client-ca) is the identity
// ("mtls:<certificate subject>"; subjects given with --admin-subject are admins), and without
// either the peer's address ("ip:<address>": every client of one host is one identity).
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>

#include "job_store.h"
#include "sigparam/util/status.h"

namespace sigparam::server {

class Auth {
 public:
  Auth() = default;  // no tokens: every caller is accepted
  static Result<Auth> fromTokensFile(std::string const& path);
  void setAdminSubjects(std::set<std::string> subjects) { admin_subjects_ = std::move(subjects); }
  bool tokensEnabled() const { return !tokens_.empty(); }
  // cert_subject: the verified client certificate's subject, "" without one.
  Result<Caller> authenticate(std::optional<std::string> const& authorization_header, std::string const& peer_ip,
                              std::string const& cert_subject) const;

 private:
  std::map<std::string, bool> tokens_;  // token -> admin
  std::set<std::string> admin_subjects_;
};

}  // namespace sigparam::server
