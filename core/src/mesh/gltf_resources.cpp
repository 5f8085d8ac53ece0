#include "gltf_resources.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <vector>

namespace sigparam::gltf {
namespace {

// A relative path that stays inside its base directory.
bool isSafeRelativeUri(std::string const& uri) {
  std::string const d = percentDecode(uri);
  if (d.empty() || d[0] == '/' || d.find('\\') != std::string::npos ||
      d.find(':') != std::string::npos || d.find('\0') != std::string::npos)
    return false;
  size_t start = 0;
  while (start <= d.size()) {
    size_t end = d.find('/', start);
    if (end == std::string::npos) end = d.size();
    if (d.compare(start, end - start, "..") == 0) return false;
    start = end + 1;
  }
  return true;
}

// path, once symbolic links are resolved, lies inside base_dir (also resolved).
bool insideBase(std::string const& path, std::string const& base_dir) {
  if (base_dir.empty()) return false;
  std::error_code ec;
  auto const base = std::filesystem::weakly_canonical(base_dir, ec);
  if (ec) return false;
  auto const p = std::filesystem::weakly_canonical(path, ec);
  if (ec) return false;
  auto const rel = p.lexically_relative(base);
  return !rel.empty() && rel.native().rfind("..", 0) != 0;
}

bool readConfined(std::vector<unsigned char>* out, std::string* err, std::string const& path,
                  std::string const& base_dir) {
  if (!insideBase(path, base_dir)) {
    if (err) *err += "external file refused: " + path + "\n";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open " + path + "\n";
    return false;
  }
  in.seekg(0, std::ios::end);
  std::streamoff const n = in.tellg();
  if (n < 0 || n > (std::streamoff(1) << 32)) {
    if (err) *err += "file too large: " + path + "\n";
    return false;
  }
  in.seekg(0);
  out->resize(static_cast<size_t>(n));
  if (n > 0) in.read(reinterpret_cast<char*>(out->data()), n);
  return static_cast<bool>(in);
}

bool fsFileExists(std::string const& path, void* user) {
  std::string const& base = *static_cast<std::string const*>(user);
  std::error_code ec;
  return insideBase(path, base) && std::filesystem::is_regular_file(path, ec);
}
std::string fsExpand(std::string const& path, void*) { return path; }
bool fsRead(std::vector<unsigned char>* out, std::string* err, std::string const& path, void* user) {
  return readConfined(out, err, path, *static_cast<std::string const*>(user));
}
bool fsWrite(std::string* err, std::string const&, std::vector<unsigned char> const&, void*) {
  if (err) *err += "writing refused\n";
  return false;
}
bool refuseImage(tinygltf::Image*, int, std::string* err, std::string*, int, int,
                 unsigned char const*, int, void*) {
  if (err) *err += "image decoding is disabled\n";
  return false;
}

}  // namespace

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

Status checkExternalUri(std::string const& uri, std::string const& where, GltfLoadOptions const& o,
                        Errors const& e) {
  if (o.base_dir.empty())
    return e.invalid(where + ": external URI '" + shorten(uri, 80) +
                     "' refused (only data: URIs are allowed without a base directory)");
  if (!isSafeRelativeUri(uri))
    return e.invalid(where + ": URI '" + shorten(uri, 80) +
                     "' refused (absolute, with a scheme, or leaving the base directory)");
  return Status::ok();
}

bool decodeDataUri(std::string const& uri, std::string& out) {
  std::vector<unsigned char> data;
  std::string mime;
  if (!tinygltf::DecodeDataURI(&data, mime, uri, 0, false)) return false;
  out.assign(data.begin(), data.end());
  return true;
}

bool readExternal(std::string const& uri, GltfLoadOptions const& o, std::string& out, std::string& err) {
  std::vector<unsigned char> data;
  std::string const path = (std::filesystem::path(o.base_dir) / percentDecode(uri)).string();
  if (!readConfined(&data, &err, path, o.base_dir)) return false;
  out.assign(data.begin(), data.end());
  return true;
}

void TinyGltfHooks::install(tinygltf::TinyGLTF& loader) {
  tinygltf::FsCallbacks fs{};
  fs.FileExists = &fsFileExists;
  fs.ExpandFilePath = &fsExpand;
  fs.ReadWholeFile = &fsRead;
  fs.WriteWholeFile = &fsWrite;
  fs.user_data = &base_dir_;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(&refuseImage, nullptr);
}

}  // namespace sigparam::gltf
