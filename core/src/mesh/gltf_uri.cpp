#include "gltf_uri.h"

#include <cctype>
#include <filesystem>
#include <fstream>

namespace sigparam::gltf {

namespace fs = std::filesystem;

bool isDataUri(std::string const& uri) { return uri.rfind("data:", 0) == 0; }

std::string percentDecode(std::string const& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

std::string unsafeUriReason(std::string const& uri) {
  std::string const d = percentDecode(uri);
  if (d.empty()) return "it is empty";
  if (d.find('\0') != std::string::npos) return "it holds a NUL character";
  if (d[0] == '/' || d[0] == '\\') return "it is an absolute path";
  if (size_t const colon = d.find(':'); colon != std::string::npos) {
    bool scheme = colon > 0 && std::isalpha(static_cast<unsigned char>(d[0]));
    for (size_t i = 1; i < colon && scheme; ++i)
      scheme = std::isalnum(static_cast<unsigned char>(d[i])) || d[i] == '+' || d[i] == '-' || d[i] == '.';
    if (scheme && colon == 1) return "it starts with a drive letter ('" + d.substr(0, 2) + "')";
    if (scheme) return "it has a scheme ('" + d.substr(0, colon + 1) + "'); only data: URIs and relative paths are read";
    return "it holds a ':'";
  }
  if (d.find('\\') != std::string::npos) return "it holds a backslash";
  size_t start = 0;
  while (start <= d.size()) {
    size_t end = d.find('/', start);
    if (end == std::string::npos) end = d.size();
    if (d.compare(start, end - start, "..") == 0) return "a '..' segment leaves the folder of the file";
    start = end + 1;
  }
  return "";
}

Status readLocalFile(std::string const& base_dir, std::string const& uri, std::string const& where,
                     Errors const& e, std::string& out, uint64_t max_bytes) {
  std::string const shown = "URI '" + shorten(uri, 80) + "'";
  if (base_dir.empty())
    return e.invalid(where + ": external " + shown +
                     " refused (only data: URIs are allowed without a base directory)");
  if (std::string const why = unsafeUriReason(uri); !why.empty())
    return e.invalid(where + ": " + shown + " refused: " + why);
  std::error_code ec;
  fs::path const base = fs::weakly_canonical(fs::path(base_dir), ec);
  if (ec) return notFound(e.name() + ": " + where + ": " + shown + ": folder " + base_dir + ": " + ec.message());
  fs::path const given = base / percentDecode(uri);
  fs::path const real = fs::canonical(given, ec);  // every symbolic link resolved
  if (ec) return notFound(e.name() + ": " + where + ": " + shown + ": cannot read " + given.string() + " (" + ec.message() + ")");
  fs::path const rel = real.lexically_relative(base);
  if (rel.empty() || rel.native().rfind("..", 0) == 0)
    return e.invalid(where + ": " + shown + " refused: it resolves to " + real.string() +
                     ", outside the folder " + base.string() + " (through a symbolic link)");
  if (!fs::is_regular_file(real, ec))
    return notFound(e.name() + ": " + where + ": " + shown + ": " + real.string() + " is not a regular file");
  uint64_t const size = fs::file_size(real, ec);
  if (ec) return notFound(e.name() + ": " + where + ": " + shown + ": " + ec.message());
  if (size > max_bytes)
    return e.exhausted(where + ": " + shown + ": " + std::to_string(size) + " bytes, more than " +
                       std::to_string(max_bytes));
  std::ifstream in(real, std::ios::binary);  // the resolved path: what was checked is what is read
  out.assign(size_t(size), '\0');
  if (!in || (size > 0 && !in.read(out.data(), std::streamsize(size))))
    return notFound(e.name() + ": " + where + ": " + shown + ": cannot read " + real.string());
  return Status::ok();
}

}  // namespace sigparam::gltf
