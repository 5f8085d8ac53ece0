// The server's log lines: "TIME LEVEL [THREAD] MESSAGE", one per line, whatever a client sent. The
// message is escaped as a whole (a client's mesh name, request id, job id or certificate subject
// reaches log lines), so that no byte of it can end a line or start another: \ becomes \\, CR LF
// TAB \r \n \t, other control bytes and DEL \xNN, and the Unicode line breaks U+0085, U+2028, U+2029
// \u0085, \u2028, \u2029.
#pragma once

#include <string>
#include <string_view>

namespace sigparam::server {

std::string escapeForLog(std::string_view s);

// The default logger on stderr at `level` ("info", ...), with the escaped message.
void setupLogging(std::string const& level);

}  // namespace sigparam::server
