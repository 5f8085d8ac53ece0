// glTF / GLB loading and GLB writing. See gltf_io.h and docs/FORMAT.md §1.
//
// Reading is defensive in layers:
//  1. the GLB container (header, chunk lengths) is checked here, tinygltf never sees a bad one;
//  2. the JSON is parsed with nlohmann first: nesting depth, the integer fields tinygltf stores in
//     int/size_t (range), buffer byteLength, external URIs (refused unless base_dir) — images are
//     removed before tinygltf so it never loads or decodes one;
//  3. tinygltf parses the checked document (filesystem callbacks confined to base_dir);
//  4. every buffer view / accessor / index is checked against the loaded buffer sizes before a byte
//     is read.
#include "sigparam/mesh/gltf_io.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <unordered_map>

namespace sigparam {
namespace {

using nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;
constexpr int kMaxJsonDepth = 64;
constexpr int64_t kMaxIndexField = std::numeric_limits<int32_t>::max();

uint32_t readU32(char const* p) {
  unsigned char const* u = reinterpret_cast<unsigned char const*>(p);
  return uint32_t(u[0]) | (uint32_t(u[1]) << 8) | (uint32_t(u[2]) << 16) | (uint32_t(u[3]) << 24);
}
void appendU32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

std::string shorten(std::string s, size_t n = 300) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  if (s.size() > n) s = s.substr(0, n) + "...";
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s;
}

class Errors {
 public:
  explicit Errors(std::string_view name) : name_(name) {}
  Status invalid(std::string const& msg) const { return invalidArgument(name_ + ": " + msg); }
  Status exhausted(std::string const& msg) const { return resourceExhausted(name_ + ": " + msg); }
  std::string const& name() const { return name_; }

 private:
  std::string name_;
};

// ------------------------------------------------------------------------------------- GLB

struct GlbParts {
  std::string_view json;
  std::string_view bin;
  bool has_bin = false;
};

Status parseGlb(std::string_view bytes, Errors const& e, GlbParts& out,
                std::vector<std::string>& warnings) {
  size_t const size = bytes.size();
  if (size < 12)
    return e.invalid("truncated GLB: " + std::to_string(size) + " bytes, the header needs 12");
  uint32_t const version = readU32(bytes.data() + 4);
  uint32_t const length = readU32(bytes.data() + 8);
  if (version != 2)
    return e.invalid("unsupported GLB version " + std::to_string(version) + " (expected 2)");
  if (length > size)
    return e.invalid("truncated GLB: header declares total length " + std::to_string(length) +
                     " but only " + std::to_string(size) + " bytes were given");
  if (length < size)
    return e.invalid("bad GLB total length: header declares " + std::to_string(length) +
                     " bytes but " + std::to_string(size) + " bytes were given");
  size_t offset = 12;
  int chunk = 0;
  bool has_json = false;
  while (offset < length) {
    size_t const left = length - offset;
    if (left < 8)
      return e.invalid("bad GLB chunk " + std::to_string(chunk) + ": header at offset " +
                       std::to_string(offset) + " needs 8 bytes, " + std::to_string(left) +
                       " left");
    uint32_t const clen = readU32(bytes.data() + offset);
    uint32_t const ctype = readU32(bytes.data() + offset + 4);
    if (clen > left - 8)
      return e.invalid("bad GLB chunk length: chunk " + std::to_string(chunk) + " declares " +
                       std::to_string(clen) + " bytes but only " + std::to_string(left - 8) +
                       " remain");
    std::string_view const data = bytes.substr(offset + 8, clen);
    if (chunk == 0) {
      if (ctype != kChunkJson) return e.invalid("bad GLB: the first chunk is not JSON");
      out.json = data;
      has_json = true;
    } else if (ctype == kChunkBin) {
      if (chunk != 1) return e.invalid("bad GLB: the BIN chunk must be the second chunk");
      out.bin = data;
      out.has_bin = true;
    } else if (ctype == kChunkJson) {
      return e.invalid("bad GLB: more than one JSON chunk");
    } else {
      warnings.push_back("GLB chunk " + std::to_string(chunk) + " of unknown type ignored");
    }
    if (clen % 4 != 0)
      warnings.push_back("GLB chunk " + std::to_string(chunk) + " length " + std::to_string(clen) +
                         " is not a multiple of 4");
    offset += 8 + size_t(clen);
    ++chunk;
  }
  if (!has_json) return e.invalid("bad GLB: no JSON chunk");
  return Status::ok();
}

// ------------------------------------------------------------------------------------- JSON checks

Status checkJsonDepth(std::string_view text, Errors const& e) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    char const c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      if (++depth > kMaxJsonDepth)
        return e.invalid("JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return Status::ok();
}

// Integer property check: absent (unless required) or an integer in [lo, hi].
Status checkInt(json const& obj, char const* key, std::string const& where, Errors const& e,
                bool required, int64_t lo = 0, int64_t hi = kMaxIndexField) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) return e.invalid(where + ": required property '" + key + "' missing");
    return Status::ok();
  }
  bool ok = false;
  if (it->is_number_unsigned()) {
    uint64_t v = it->get<uint64_t>();
    ok = v <= uint64_t(hi) && int64_t(v) >= lo;
  } else if (it->is_number_integer()) {
    int64_t v = it->get<int64_t>();
    ok = v >= lo && v <= hi;
  }
  if (!ok)
    return e.invalid(where + ": '" + key + "' must be an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got " + shorten(it->dump(), 40));
  return Status::ok();
}

Status checkIntArray(json const& obj, char const* key, std::string const& where, Errors const& e) {
  auto it = obj.find(key);
  if (it == obj.end()) return Status::ok();
  if (!it->is_array()) return e.invalid(where + ": '" + key + "' must be an array");
  for (auto const& v : *it) {
    bool ok = (v.is_number_unsigned() && v.get<uint64_t>() <= uint64_t(kMaxIndexField)) ||
              (v.is_number_integer() && v.get<int64_t>() >= 0 && v.get<int64_t>() <= kMaxIndexField);
    if (!ok)
      return e.invalid(where + ": '" + key + "' must hold integers in [0, " +
                       std::to_string(kMaxIndexField) + "], got " + shorten(v.dump(), 40));
  }
  return Status::ok();
}

// Object array: absent, or an array of objects.
Status checkObjectArray(json const& root, char const* key, Errors const& e) {
  auto it = root.find(key);
  if (it == root.end()) return Status::ok();
  if (!it->is_array()) return e.invalid(std::string("'") + key + "' must be an array");
  for (size_t i = 0; i < it->size(); ++i)
    if (!(*it)[i].is_object())
      return e.invalid(std::string(key) + "[" + std::to_string(i) + "] is not an object");
  return Status::ok();
}

json const& arrayOrEmpty(json const& root, char const* key) {
  static json const empty = json::array();
  auto it = root.find(key);
  return (it != root.end() && it->is_array()) ? *it : empty;
}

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

Status checkExternalUri(std::string const& uri, std::string const& where,
                        GltfLoadOptions const& o, Errors const& e) {
  if (o.base_dir.empty())
    return e.invalid(where + ": external URI '" + shorten(uri, 80) +
                     "' refused (only data: URIs are allowed without a base directory)");
  if (!isSafeRelativeUri(uri))
    return e.invalid(where + ": URI '" + shorten(uri, 80) +
                     "' refused (absolute, with a scheme, or leaving the base directory)");
  return Status::ok();
}

Status prevalidateJson(json const& root, bool is_glb, GlbParts const& glb,
                       GltfLoadOptions const& o, Errors const& e) {
  if (!root.is_object()) return e.invalid("the glTF JSON is not an object");
  for (char const* key : {"accessors", "bufferViews", "buffers", "meshes", "nodes", "scenes",
                          "images", "materials", "textures", "samplers"})
    if (Status s = checkObjectArray(root, key, e); !s) return s;
  if (auto it = root.find("asset"); it == root.end() || !it->is_object())
    return e.invalid("'asset' object missing (not a glTF 2.0 file)");
  for (auto const& ext : arrayOrEmpty(root, "extensionsRequired")) {
    if (!ext.is_string()) continue;
    std::string const name = ext.get<std::string>();
    if (name == "KHR_draco_mesh_compression" || name == "KHR_mesh_quantization" ||
        name == "EXT_meshopt_compression")
      return e.invalid("requires unsupported extension " + name);
  }
  if (Status s = checkInt(root, "scene", "root", e, false); !s) return s;

  json const& buffers = arrayOrEmpty(root, "buffers");
  for (size_t i = 0; i < buffers.size(); ++i) {
    json const& b = buffers[i];
    std::string const where = "buffer " + std::to_string(i);
    if (Status s = checkInt(b, "byteLength", where, e, true, 1, std::numeric_limits<uint32_t>::max());
        !s)
      return s;
    auto uri = b.find("uri");
    if (uri != b.end()) {
      if (!uri->is_string()) return e.invalid(where + ": 'uri' is not a string");
      std::string const u = uri->get<std::string>();
      if (!isDataUri(u))
        if (Status s = checkExternalUri(u, where, o, e); !s) return s;
    } else if (!is_glb) {
      return e.invalid(where + ": missing buffer data (no 'uri' in a .gltf file)");
    } else if (i != 0) {
      return e.invalid(where + ": missing buffer data (only buffer 0 may use the GLB BIN chunk)");
    } else {
      if (!glb.has_bin) return e.invalid(where + ": missing buffer (the GLB has no BIN chunk)");
      uint64_t const len = b["byteLength"].get<uint64_t>();
      if (len > glb.bin.size())
        return e.invalid(where + ": byteLength " + std::to_string(len) +
                         " exceeds the GLB BIN chunk (" + std::to_string(glb.bin.size()) +
                         " bytes)");
    }
  }
  json const& views = arrayOrEmpty(root, "bufferViews");
  for (size_t i = 0; i < views.size(); ++i) {
    std::string const where = "bufferView " + std::to_string(i);
    json const& v = views[i];
    if (Status s = checkInt(v, "buffer", where, e, true); !s) return s;
    if (Status s = checkInt(v, "byteOffset", where, e, false); !s) return s;
    if (Status s = checkInt(v, "byteLength", where, e, true, 1); !s) return s;
    if (Status s = checkInt(v, "byteStride", where, e, false, 4, 252); !s) return s;
  }
  json const& accessors = arrayOrEmpty(root, "accessors");
  for (size_t i = 0; i < accessors.size(); ++i) {
    std::string const where = "accessor " + std::to_string(i);
    json const& a = accessors[i];
    if (Status s = checkInt(a, "bufferView", where, e, false); !s) return s;
    if (Status s = checkInt(a, "byteOffset", where, e, false); !s) return s;
    if (Status s = checkInt(a, "componentType", where, e, true); !s) return s;
    if (Status s = checkInt(a, "count", where, e, true, 1); !s) return s;
    auto sp = a.find("sparse");
    if (sp != a.end()) {
      if (!sp->is_object()) return e.invalid(where + ": 'sparse' is not an object");
      if (Status s = checkInt(*sp, "count", where + " sparse", e, true, 1); !s) return s;
      for (char const* part : {"indices", "values"}) {
        auto p = sp->find(part);
        std::string const w = where + " sparse " + part;
        if (p == sp->end() || !p->is_object()) return e.invalid(w + ": missing");
        if (Status s = checkInt(*p, "bufferView", w, e, true); !s) return s;
        if (Status s = checkInt(*p, "byteOffset", w, e, false); !s) return s;
        if (std::string(part) == "indices")
          if (Status s = checkInt(*p, "componentType", w, e, true); !s) return s;
      }
    }
  }
  json const& meshes = arrayOrEmpty(root, "meshes");
  for (size_t m = 0; m < meshes.size(); ++m) {
    auto prims = meshes[m].find("primitives");
    std::string const wm = "mesh " + std::to_string(m);
    if (prims == meshes[m].end() || !prims->is_array())
      return e.invalid(wm + ": 'primitives' array missing");
    for (size_t p = 0; p < prims->size(); ++p) {
      json const& pr = (*prims)[p];
      std::string const where = wm + " primitive " + std::to_string(p);
      if (!pr.is_object()) return e.invalid(where + ": not an object");
      if (Status s = checkInt(pr, "indices", where, e, false); !s) return s;
      size_t const na = accessors.size();
      if (auto ix = pr.find("indices"); ix != pr.end() && ix->get<uint64_t>() >= na)
        return e.invalid(where + ": indices accessor " + std::to_string(ix->get<uint64_t>()) +
                         " missing (the file has " + std::to_string(na) + " accessors)");
      if (Status s = checkInt(pr, "material", where, e, false); !s) return s;
      if (Status s = checkInt(pr, "mode", where, e, false, 0, 6); !s) return s;
      auto at = pr.find("attributes");
      if (at == pr.end() || !at->is_object())
        return e.invalid(where + ": 'attributes' object missing");
      for (auto it = at->begin(); it != at->end(); ++it)
      {
        if (Status s = checkInt(*at, it.key().c_str(), where + " attributes", e, true); !s)
          return s;
        if (it->get<uint64_t>() >= na)
          return e.invalid(where + ": " + it.key() + " accessor " +
                           std::to_string(it->get<uint64_t>()) + " missing (the file has " +
                           std::to_string(na) + " accessors)");
      }
    }
  }
  json const& nodes = arrayOrEmpty(root, "nodes");
  for (size_t n = 0; n < nodes.size(); ++n) {
    std::string const where = "node " + std::to_string(n);
    if (Status s = checkInt(nodes[n], "mesh", where, e, false); !s) return s;
    if (Status s = checkIntArray(nodes[n], "children", where, e); !s) return s;
    for (char const* key : {"matrix", "translation", "rotation", "scale"}) {
      auto it = nodes[n].find(key);
      if (it == nodes[n].end()) continue;
      if (!it->is_array()) return e.invalid(where + ": '" + key + "' is not an array");
      for (auto const& x : *it)
        if (!x.is_number()) return e.invalid(where + ": '" + key + "' holds a non-number");
    }
  }
  json const& scenes = arrayOrEmpty(root, "scenes");
  for (size_t s = 0; s < scenes.size(); ++s)
    if (Status st = checkIntArray(scenes[s], "nodes", "scene " + std::to_string(s), e); !st)
      return st;
  json const& images = arrayOrEmpty(root, "images");
  for (size_t i = 0; i < images.size(); ++i) {
    std::string const where = "image " + std::to_string(i);
    if (Status s = checkInt(images[i], "bufferView", where, e, false); !s) return s;
    for (char const* key : {"uri", "mimeType"}) {
      auto it = images[i].find(key);
      if (it != images[i].end() && !it->is_string())
        return e.invalid(where + ": '" + key + "' is not a string");
    }
  }
  return Status::ok();
}

// ------------------------------------------------------------------------------------- tinygltf hooks

struct FsContext {
  std::string base_dir;  // "" = refuse everything
};

bool insideBase(std::string const& path, FsContext const* ctx) {
  if (!ctx || ctx->base_dir.empty()) return false;
  std::error_code ec;
  auto const base = std::filesystem::weakly_canonical(ctx->base_dir, ec);
  if (ec) return false;
  auto const p = std::filesystem::weakly_canonical(path, ec);
  if (ec) return false;
  auto const rel = p.lexically_relative(base);
  return !rel.empty() && rel.native().rfind("..", 0) != 0;
}

bool fsFileExists(std::string const& path, void* user) {
  auto const* ctx = static_cast<FsContext const*>(user);
  std::error_code ec;
  return insideBase(path, ctx) && std::filesystem::is_regular_file(path, ec);
}
std::string fsExpand(std::string const& path, void*) { return path; }
bool fsRead(std::vector<unsigned char>* out, std::string* err, std::string const& path, void* user) {
  auto const* ctx = static_cast<FsContext const*>(user);
  if (!insideBase(path, ctx)) {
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
bool fsWrite(std::string* err, std::string const&, std::vector<unsigned char> const&, void*) {
  if (err) *err += "writing refused\n";
  return false;
}
bool refuseImage(tinygltf::Image*, int, std::string* err, std::string*, int, int,
                 unsigned char const*, int, void*) {
  if (err) *err += "image decoding is disabled\n";
  return false;
}

// ------------------------------------------------------------------------------------- accessors

int componentSize(int ct) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}
int numComponents(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;  // matrices are not vertex attributes we keep
  }
}
char const* typeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "?";
  }
}

// The little-endian value of type T at p (glTF buffers are little-endian, as is every target).
template <typename T>
T loadAs(unsigned char const* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

double decodeComponent(unsigned char const* p, int ct, bool normalized) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      double const v = loadAs<int8_t>(p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      double const v = loadAs<uint8_t>(p);
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      double const v = loadAs<int16_t>(p);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      double const v = loadAs<uint16_t>(p);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      double const v = loadAs<uint32_t>(p);
      return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return loadAs<float>(p);
    default: return 0;
  }
}

// What a use of an accessor accepts.
struct AccessorSpec {
  char const* role;           // "POSITION", "indices", ...
  std::vector<int> types;     // allowed TINYGLTF_TYPE_*
  bool allow_float = true;
  bool allow_norm_u8_u16 = false;  // normalized unsigned byte / short
  bool allow_any = false;          // any component type, normalized as declared
  bool indices = false;            // unsigned byte / short / int, not normalized
};

class GltfReader {
 public:
  GltfReader(tinygltf::Model const& model, Errors const& e) : m_(model), e_(e) {}

  Status checkBufferViews() const {
    for (size_t i = 0; i < m_.bufferViews.size(); ++i) {
      auto const& v = m_.bufferViews[i];
      std::string const where = "bufferView " + std::to_string(i);
      if (v.buffer < 0 || size_t(v.buffer) >= m_.buffers.size())
        return e_.invalid(where + ": missing buffer " + std::to_string(v.buffer) + " (the file has " +
                          std::to_string(m_.buffers.size()) + " buffers)");
      uint64_t const size = m_.buffers[size_t(v.buffer)].data.size();
      if (uint64_t(v.byteOffset) + uint64_t(v.byteLength) > size)
        return e_.invalid(where + ": byteOffset " + std::to_string(v.byteOffset) + " + byteLength " +
                          std::to_string(v.byteLength) + " is past the end of buffer " +
                          std::to_string(v.buffer) + " (" + std::to_string(size) + " bytes)");
    }
    return Status::ok();
  }

  // Validates accessor `index` for `spec` (type, component type, ranges) and returns its shape.
  Status check(int index, AccessorSpec const& spec, std::string const& ctx, int* ncomp,
               size_t* count) const {
    std::string const where = ctx + ": " + spec.role + " accessor " + std::to_string(index);
    if (index < 0 || size_t(index) >= m_.accessors.size())
      return e_.invalid(ctx + ": " + spec.role + " accessor " + std::to_string(index) +
                        " missing (the file has " + std::to_string(m_.accessors.size()) +
                        " accessors)");
    auto const& a = m_.accessors[size_t(index)];
    if (std::find(spec.types.begin(), spec.types.end(), a.type) == spec.types.end())
      return e_.invalid(where + ": type " + typeName(a.type) + " not allowed");
    int const ct = a.componentType;
    int const cs = componentSize(ct);
    bool ok = false;
    if (cs == 0) ok = false;
    else if (spec.indices)
      ok = !a.normalized && (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                             ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
                             ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
    else if (spec.allow_any) ok = true;
    else if (ct == TINYGLTF_COMPONENT_TYPE_FLOAT) ok = spec.allow_float;
    else if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE || ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
      ok = spec.allow_norm_u8_u16 && a.normalized;
    if (!ok)
      return e_.invalid(where + ": component type " + std::to_string(ct) +
                        (a.normalized ? " (normalized)" : "") + " not allowed for " + spec.role);
    int const nc = numComponents(a.type);
    size_t const elem = size_t(cs) * size_t(nc);
    if (a.bufferView >= 0) {
      if (size_t(a.bufferView) >= m_.bufferViews.size())
        return e_.invalid(where + ": missing bufferView " + std::to_string(a.bufferView) +
                          " (the file has " + std::to_string(m_.bufferViews.size()) + ")");
      auto const& v = m_.bufferViews[size_t(a.bufferView)];
      size_t const stride = v.byteStride ? v.byteStride : elem;
      if (stride < elem)
        return e_.invalid(where + ": byteStride " + std::to_string(stride) +
                          " is smaller than the element size " + std::to_string(elem));
      uint64_t const end = uint64_t(a.byteOffset) + uint64_t(a.count - 1) * stride + elem;
      if (a.count > 0 && end > v.byteLength)
        return e_.invalid(where + ": byteOffset " + std::to_string(a.byteOffset) + " + " +
                          std::to_string(a.count) + " elements of stride " + std::to_string(stride) +
                          " is past the end of bufferView " + std::to_string(a.bufferView) + " (" +
                          std::to_string(v.byteLength) + " bytes)");
    }
    if (a.sparse.isSparse) {
      auto const& sp = a.sparse;
      std::string const ws = where + ": sparse";
      if (sp.count < 1 || size_t(sp.count) > a.count)
        return e_.invalid(ws + " count " + std::to_string(sp.count) + " not in [1, " +
                          std::to_string(a.count) + "]");
      int const ics = componentSize(sp.indices.componentType);
      if (!(sp.indices.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
            sp.indices.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
            sp.indices.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
        return e_.invalid(ws + " indices component type " +
                          std::to_string(sp.indices.componentType) + " not allowed");
      struct Part {
        char const* what;
        int view;
        int offset;
        size_t bytes;
      } parts[2] = {{"indices", sp.indices.bufferView, sp.indices.byteOffset,
                     size_t(sp.count) * size_t(ics)},
                    {"values", sp.values.bufferView, sp.values.byteOffset,
                     size_t(sp.count) * elem}};
      for (Part const& p : parts) {
        if (p.view < 0 || size_t(p.view) >= m_.bufferViews.size())
          return e_.invalid(ws + " " + p.what + ": missing bufferView " + std::to_string(p.view));
        auto const& v = m_.bufferViews[size_t(p.view)];
        if (p.offset < 0 || uint64_t(p.offset) + p.bytes > v.byteLength)
          return e_.invalid(ws + " " + p.what + ": byteOffset " + std::to_string(p.offset) + " + " +
                            std::to_string(p.bytes) + " bytes is past the end of bufferView " +
                            std::to_string(p.view) + " (" + std::to_string(v.byteLength) +
                            " bytes)");
      }
      // Indices strictly increasing and below count.
      unsigned char const* ip = viewData(sp.indices.bufferView) + sp.indices.byteOffset;
      uint64_t prev = 0;
      for (int k = 0; k < sp.count; ++k) {
        uint64_t const idx =
            uint64_t(decodeComponent(ip + size_t(k) * ics, sp.indices.componentType, false));
        if (idx >= a.count)
          return e_.invalid(ws + " index " + std::to_string(idx) + " out of range (count " +
                            std::to_string(a.count) + ")");
        if (k > 0 && idx <= prev)
          return e_.invalid(ws + " indices are not strictly increasing");
        prev = idx;
      }
    }
    *ncomp = nc;
    *count = a.count;
    return Status::ok();
  }

  // Reads a checked accessor into count x ncomp doubles (row-major), normalized as declared.
  void read(int index, std::vector<double>& out) const {
    auto const& a = m_.accessors[size_t(index)];
    int const ct = a.componentType;
    int const cs = componentSize(ct);
    int const nc = numComponents(a.type);
    size_t const elem = size_t(cs) * size_t(nc);
    out.assign(a.count * size_t(nc), 0.0);
    if (a.bufferView >= 0) {
      auto const& v = m_.bufferViews[size_t(a.bufferView)];
      size_t const stride = v.byteStride ? v.byteStride : elem;
      unsigned char const* base = viewData(a.bufferView) + a.byteOffset;
      for (size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < nc; ++c)
          out[i * nc + c] = decodeComponent(base + i * stride + size_t(c) * cs, ct, a.normalized);
    }
    if (a.sparse.isSparse) {
      auto const& sp = a.sparse;
      int const ics = componentSize(sp.indices.componentType);
      unsigned char const* ip = viewData(sp.indices.bufferView) + sp.indices.byteOffset;
      unsigned char const* vp = viewData(sp.values.bufferView) + sp.values.byteOffset;
      for (int k = 0; k < sp.count; ++k) {
        size_t const idx =
            size_t(decodeComponent(ip + size_t(k) * ics, sp.indices.componentType, false));
        for (int c = 0; c < nc; ++c)
          out[idx * nc + c] = decodeComponent(vp + size_t(k) * elem + size_t(c) * cs, ct, a.normalized);
      }
    }
  }

  tinygltf::Model const& model() const { return m_; }

 private:
  unsigned char const* viewData(int view) const {
    auto const& v = m_.bufferViews[size_t(view)];
    return m_.buffers[size_t(v.buffer)].data.data() + v.byteOffset;
  }
  tinygltf::Model const& m_;
  Errors const& e_;
};

// ------------------------------------------------------------------------------------- nodes

Status localMatrix(tinygltf::Node const& n, int index, Errors const& e, Eigen::Matrix4d& out) {
  std::string const where = "node " + std::to_string(index);
  auto finite = [](std::vector<double> const& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  };
  if (!finite(n.matrix) || !finite(n.translation) || !finite(n.rotation) || !finite(n.scale))
    return e.invalid(where + ": non-finite transform");
  out.setIdentity();
  if (!n.matrix.empty()) {
    if (n.matrix.size() != 16)
      return e.invalid(where + ": matrix has " + std::to_string(n.matrix.size()) +
                       " numbers (expected 16)");
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) out(r, c) = n.matrix[size_t(c * 4 + r)];
    return Status::ok();
  }
  if (!n.translation.empty() && n.translation.size() != 3)
    return e.invalid(where + ": translation must have 3 numbers");
  if (!n.rotation.empty() && n.rotation.size() != 4)
    return e.invalid(where + ": rotation must have 4 numbers");
  if (!n.scale.empty() && n.scale.size() != 3) return e.invalid(where + ": scale must have 3 numbers");
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (!n.rotation.empty()) {
    Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
    double const norm = q.norm();
    if (!(norm > 1e-12) || !std::isfinite(norm))
      return e.invalid(where + ": rotation quaternion has zero length");
    r = q.normalized().toRotationMatrix();
  }
  Eigen::Vector3d s(1, 1, 1);
  if (!n.scale.empty()) s = Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]);
  out.topLeftCorner<3, 3>() = r * s.asDiagonal();
  if (!n.translation.empty())
    out.topRightCorner<3, 1>() = Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
  return Status::ok();
}

struct Instance {
  int mesh;
  int node;
  Eigen::Matrix4d world;
};

Status collectInstances(tinygltf::Model const& m, Errors const& e,
                        std::vector<std::string>& warnings, std::vector<Instance>& out) {
  int const nn = static_cast<int>(m.nodes.size());
  std::vector<int> roots;
  if (!m.scenes.empty()) {
    int scene = m.defaultScene;
    if (scene < 0) scene = 0;
    if (size_t(scene) >= m.scenes.size())
      return e.invalid("scene " + std::to_string(scene) + " missing (the file has " +
                       std::to_string(m.scenes.size()) + " scenes)");
    roots = m.scenes[size_t(scene)].nodes;
  } else {
    std::vector<char> is_child(size_t(nn), 0);
    for (auto const& n : m.nodes)
      for (int c : n.children)
        if (c >= 0 && c < nn) is_child[size_t(c)] = 1;
    for (int i = 0; i < nn; ++i)
      if (!is_child[size_t(i)]) roots.push_back(i);
  }
  std::vector<char> visited(size_t(nn), 0);
  struct Item {
    int node;
    Eigen::Matrix4d parent;
  };
  std::vector<Item> stack;
  for (auto it = roots.rbegin(); it != roots.rend(); ++it)
    stack.push_back({*it, Eigen::Matrix4d::Identity()});
  while (!stack.empty()) {
    Item item = stack.back();
    stack.pop_back();
    if (item.node < 0 || item.node >= nn)
      return e.invalid("node " + std::to_string(item.node) + " missing (the file has " +
                       std::to_string(nn) + " nodes)");
    if (visited[size_t(item.node)])
      return e.invalid("node " + std::to_string(item.node) +
                       " is reached twice in the scene (the node hierarchy must be a forest)");
    visited[size_t(item.node)] = 1;
    tinygltf::Node const& n = m.nodes[size_t(item.node)];
    Eigen::Matrix4d local;
    if (Status s = localMatrix(n, item.node, e, local); !s) return s;
    Eigen::Matrix4d const world = item.parent * local;
    if (n.mesh >= 0) {
      if (size_t(n.mesh) >= m.meshes.size())
        return e.invalid("node " + std::to_string(item.node) + ": mesh " + std::to_string(n.mesh) +
                         " missing (the file has " + std::to_string(m.meshes.size()) + " meshes)");
      out.push_back({n.mesh, item.node, world});
    }
    for (auto it = n.children.rbegin(); it != n.children.rend(); ++it) stack.push_back({*it, world});
  }
  if (!m.nodes.empty() && out.empty() && !m.meshes.empty()) {
    warnings.push_back("no node of the scene instances a mesh: meshes taken in their own coordinates");
    for (int i = 0; i < static_cast<int>(m.meshes.size()); ++i)
      out.push_back({i, -1, Eigen::Matrix4d::Identity()});
    return Status::ok();
  }
  // File order of meshes; instances of one mesh in scene traversal order.
  std::stable_sort(out.begin(), out.end(),
                   [](Instance const& a, Instance const& b) { return a.mesh < b.mesh; });
  std::vector<char> used(m.meshes.size(), 0);
  for (auto const& i : out) used[size_t(i.mesh)] = 1;
  int unused = 0;
  for (char u : used) unused += !u;
  if (unused > 0)
    warnings.push_back(std::to_string(unused) +
                       " meshes are not instanced by any node of the scene and were ignored");
  return Status::ok();
}

// ------------------------------------------------------------------------------------- scene info

std::string extrasOf(json const& obj) {
  auto it = obj.find("extras");
  if (it == obj.end()) return "";
  return it->dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string nameOf(json const& obj) {
  auto it = obj.find("name");
  return it != obj.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// The numbers of obj[key] when it is an array of `size` finite numbers (prevalidateJson checked
// that it holds numbers only); empty otherwise.
std::vector<double> numbersOf(json const& obj, char const* key, size_t size) {
  auto it = obj.find(key);
  if (it == obj.end() || it->size() != size) return {};
  std::vector<double> out;
  for (auto const& x : *it) {
    double const v = x.get<double>();
    if (!std::isfinite(v)) return {};
    out.push_back(v);
  }
  return out;
}

// The hierarchy of the prevalidated document `root`, for writing it back. Returns "" and fills
// `out`, or the reason it cannot be kept (indices out of range, a node with two parents, a cycle):
// such a hierarchy could not be written as valid glTF.
std::string readSceneInfo(json const& root, GltfSceneInfo& out) {
  json const& nodes = arrayOrEmpty(root, "nodes");
  int const nn = static_cast<int>(nodes.size());
  std::vector<int> parent(size_t(nn), -1);
  for (int i = 0; i < nn; ++i) {
    json const& n = nodes[size_t(i)];
    GltfNodeInfo info;
    info.name = nameOf(n);
    info.matrix = numbersOf(n, "matrix", 16);
    if (info.matrix.empty()) {
      info.translation = numbersOf(n, "translation", 3);
      info.rotation = numbersOf(n, "rotation", 4);
      info.scale = numbersOf(n, "scale", 3);
    }
    if (auto it = n.find("mesh"); it != n.end()) info.mesh = it->get<int>();
    for (auto const& c : arrayOrEmpty(n, "children")) {
      int const ci = c.get<int>();
      if (ci >= nn) return "node " + std::to_string(i) + ": child " + std::to_string(ci) + " missing";
      if (parent[size_t(ci)] >= 0) return "node " + std::to_string(ci) + " has two parents";
      parent[size_t(ci)] = i;
      info.children.push_back(ci);
    }
    info.extras_json = extrasOf(n);
    out.nodes.push_back(std::move(info));
  }
  // No cycle: walking up from any node ends at a root (state 1 = on the current walk, 2 = done).
  std::vector<char> state(size_t(nn), 0);
  std::vector<int> walk;
  for (int i = 0; i < nn; ++i) {
    walk.clear();
    int v = i;
    while (v >= 0 && state[size_t(v)] == 0) {
      state[size_t(v)] = 1;
      walk.push_back(v);
      v = parent[size_t(v)];
    }
    if (v >= 0 && state[size_t(v)] == 1) return "node " + std::to_string(v) + " is its own ancestor";
    for (int w : walk) state[size_t(w)] = 2;
  }
  json const& scenes = arrayOrEmpty(root, "scenes");
  for (size_t s = 0; s < scenes.size(); ++s) {
    GltfSceneEntry entry;
    entry.name = nameOf(scenes[s]);
    std::vector<char> listed(size_t(nn), 0);
    for (auto const& r : arrayOrEmpty(scenes[s], "nodes")) {
      int const ri = r.get<int>();
      std::string const where = "scene " + std::to_string(s) + ": node " + std::to_string(ri);
      if (ri >= nn) return where + " missing";
      if (parent[size_t(ri)] >= 0) return where + " is not a root (its parent is node " +
                                          std::to_string(parent[size_t(ri)]) + ")";
      if (listed[size_t(ri)]) return where + " listed twice";
      listed[size_t(ri)] = 1;
      entry.nodes.push_back(ri);
    }
    entry.extras_json = extrasOf(scenes[s]);
    out.scenes.push_back(std::move(entry));
  }
  if (auto it = root.find("scene"); it != root.end()) {
    out.default_scene = it->get<int>();
    if (size_t(out.default_scene) >= out.scenes.size())
      return "scene " + std::to_string(out.default_scene) + " missing";
  }
  for (auto const& m : arrayOrEmpty(root, "meshes")) out.meshes.push_back({nameOf(m), extrasOf(m)});
  return "";
}

// ------------------------------------------------------------------------------------- base64

bool decodeBase64(std::string_view in, std::string& out) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+' || c == '-') return 62;
    if (c == '/' || c == '_') return 63;
    return -1;
  };
  out.clear();
  uint32_t acc = 0;
  int bitsn = 0;
  for (char c : in) {
    if (c == '=') break;
    int v = val(c);
    if (v < 0) return false;
    acc = (acc << 6) | uint32_t(v);
    bitsn += 6;
    if (bitsn >= 8) {
      bitsn -= 8;
      out.push_back(static_cast<char>((acc >> bitsn) & 0xFF));
    }
  }
  return true;
}

bool isKeptAttribute(std::string const& name) {
  return name == "POSITION" || name == "NORMAL" || name == "COLOR_0" || name == "TEXCOORD_0" ||
         (!name.empty() && name[0] == '_');
}

AccessorSpec specFor(std::string const& name) {
  using T = std::vector<int>;
  if (name == "POSITION") return {"POSITION", T{TINYGLTF_TYPE_VEC3}, true, false, false, false};
  if (name == "NORMAL") return {"NORMAL", T{TINYGLTF_TYPE_VEC3}, true, false, false, false};
  if (name == "TEXCOORD_0") return {"TEXCOORD_0", T{TINYGLTF_TYPE_VEC2}, true, true, false, false};
  if (name == "COLOR_0")
    return {"COLOR_0", T{TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, true, true, false, false};
  return {"attribute", T{TINYGLTF_TYPE_SCALAR, TINYGLTF_TYPE_VEC2, TINYGLTF_TYPE_VEC3,
                         TINYGLTF_TYPE_VEC4},
          true, true, true, false};
}

struct Contribution {
  int instance;
  int mesh;
  int primitive;
  size_t vertices;
  size_t faces;
};

size_t triangleCount(int mode, size_t n) {
  if (mode == TINYGLTF_MODE_TRIANGLES) return n / 3;
  return n >= 3 ? n - 2 : 0;
}

}  // namespace

// ===================================================================================== loadGltf

Result<LoadedMesh> loadGltf(std::string_view bytes, std::string_view name,
                            GltfLoadOptions const& options) {
  Errors const e(name.empty() ? std::string_view("gltf") : name);
  LoadedMesh out;
  if (bytes.empty()) return e.invalid("empty input (not glTF)");
  bool const is_glb = bytes.size() >= 4 && readU32(bytes.data()) == kGlbMagic;
  GlbParts glb;
  std::string_view json_text = bytes;
  if (is_glb) {
    if (Status s = parseGlb(bytes, e, glb, out.warnings); !s) return s;
    json_text = glb.json;
  } else {
    size_t i = 0;
    if (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 BOM
    while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    if (i == bytes.size() || bytes[i] != '{')
      return e.invalid("not glTF: neither a GLB (magic 'glTF') nor a JSON object");
  }
  if (json_text.size() > std::numeric_limits<uint32_t>::max() / 2)
    return e.exhausted("glTF JSON too large");
  if (Status s = checkJsonDepth(json_text, e); !s) return s;
  json root;
  try {
    root = json::parse(json_text.begin(), json_text.end());
  } catch (std::exception const& ex) {
    return e.invalid(std::string("not glTF: JSON parse error: ") + shorten(ex.what(), 200));
  }
  if (Status s = prevalidateJson(root, is_glb, glb, options, e); !s) return s;

  // Metadata and images from the checked JSON; images never reach tinygltf.
  if (auto a = root.find("asset"); a != root.end()) {
    out.asset_extras_json = extrasOf(*a);
    if (auto g = a->find("generator"); g != a->end() && g->is_string())
      out.generator = g->get<std::string>();
  }
  json images = json::array();
  if (auto it = root.find("images"); it != root.end()) {
    images = std::move(*it);
    root.erase("images");
  }

  // tinygltf on the checked document.
  tinygltf::Model model;
  {
    tinygltf::TinyGLTF loader;
    FsContext fs_ctx{options.base_dir};
    tinygltf::FsCallbacks fs{};
    fs.FileExists = &fsFileExists;
    fs.ExpandFilePath = &fsExpand;
    fs.ReadWholeFile = &fsRead;
    fs.WriteWholeFile = &fsWrite;
    fs.user_data = &fs_ctx;
    loader.SetFsCallbacks(fs);
    loader.SetImageLoader(&refuseImage, nullptr);
    std::string const text = root.dump(-1, ' ', false, json::error_handler_t::replace);
    std::string err, warn;
    bool ok = false;
    try {
      if (is_glb) {
        std::string g;
        size_t const jl = (text.size() + 3) & ~size_t(3);
        size_t const bl = glb.has_bin ? (glb.bin.size() + 3) & ~size_t(3) : 0;
        size_t const total = 12 + 8 + jl + (glb.has_bin ? 8 + bl : 0);
        if (total > std::numeric_limits<uint32_t>::max()) return e.exhausted("GLB too large");
        g.reserve(total);
        appendU32(g, kGlbMagic);
        appendU32(g, 2);
        appendU32(g, uint32_t(total));
        appendU32(g, uint32_t(jl));
        appendU32(g, kChunkJson);
        g += text;
        g.append(jl - text.size(), ' ');
        if (glb.has_bin) {
          appendU32(g, uint32_t(bl));
          appendU32(g, kChunkBin);
          g.append(glb.bin.data(), glb.bin.size());
          g.append(bl - glb.bin.size(), '\0');
        }
        ok = loader.LoadBinaryFromMemory(&model, &err, &warn,
                                         reinterpret_cast<unsigned char const*>(g.data()),
                                         static_cast<unsigned int>(g.size()), options.base_dir);
      } else {
        ok = loader.LoadASCIIFromString(&model, &err, &warn, text.data(),
                                        static_cast<unsigned int>(text.size()), options.base_dir);
      }
    } catch (std::exception const& ex) {
      return e.invalid(std::string("glTF parse error: ") + shorten(ex.what()));
    }
    if (!ok) return e.invalid("glTF parse error: " + shorten(err.empty() ? warn : err));
    if (!warn.empty()) out.warnings.push_back("tinygltf: " + shorten(warn));
  }

  GltfReader reader(model, e);
  if (Status s = reader.checkBufferViews(); !s) return s;

  // Images: listed always, bytes only when asked.
  for (size_t i = 0; i < images.size(); ++i) {
    json const& im = images[i];
    GltfImageInfo info;
    if (auto u = im.find("uri"); u != im.end()) info.uri = u->get<std::string>();
    if (auto mt = im.find("mimeType"); mt != im.end()) info.mime_type = mt->get<std::string>();
    std::string const where = "image " + std::to_string(i);
    if (options.load_images) {
      if (auto bv = im.find("bufferView"); bv != im.end()) {
        int const v = bv->get<int>();
        if (size_t(v) >= model.bufferViews.size())
          return e.invalid(where + ": missing bufferView " + std::to_string(v));
        auto const& view = model.bufferViews[size_t(v)];
        auto const& buf = model.buffers[size_t(view.buffer)].data;
        info.bytes.assign(reinterpret_cast<char const*>(buf.data()) + view.byteOffset, view.byteLength);
      } else if (isDataUri(info.uri)) {
        size_t const comma = info.uri.find(',');
        if (comma == std::string::npos || info.uri.rfind(";base64", comma) == std::string::npos ||
            !decodeBase64(std::string_view(info.uri).substr(comma + 1), info.bytes))
          return e.invalid(where + ": malformed data URI");
        if (info.mime_type.empty()) info.mime_type = info.uri.substr(5, info.uri.find(';') - 5);
        info.uri.clear();
      } else if (!info.uri.empty()) {
        if (Status s = checkExternalUri(info.uri, where, options, e); !s) return s;
        std::vector<unsigned char> data;
        std::string err;
        FsContext ctx{options.base_dir};
        std::string const path = (std::filesystem::path(options.base_dir) / percentDecode(info.uri)).string();
        if (!fsRead(&data, &err, path, &ctx))
          out.warnings.push_back(where + ": could not read '" + shorten(info.uri, 80) + "'");
        else
          info.bytes.assign(data.begin(), data.end());
      }
    }
    out.images.push_back(std::move(info));
  }

  // ---- plan: instances, triangle primitives, attributes, limits (no data read yet)
  std::vector<Instance> instances;
  if (options.apply_node_transforms && !model.nodes.empty()) {
    if (Status s = collectInstances(model, e, out.warnings, instances); !s) return s;
    bool const from_nodes = std::all_of(instances.begin(), instances.end(),
                                        [](Instance const& i) { return i.node >= 0; });
    if (from_nodes) {
      if (std::string const why = readSceneInfo(root, out.scene); !why.empty()) {
        out.scene = GltfSceneInfo{};
        out.warnings.push_back("node hierarchy not kept for writing: " + why);
      }
    }
  } else {
    for (int i = 0; i < static_cast<int>(model.meshes.size()); ++i)
      instances.push_back({i, -1, Eigen::Matrix4d::Identity()});
  }
  auto ctxOf = [](int mesh, int prim) {
    return "mesh " + std::to_string(mesh) + " primitive " + std::to_string(prim);
  };
  int ignored_prims = 0;
  std::set<std::string> ignored_attrs;
  // Attribute presence over distinct triangle primitives.
  std::map<std::string, int> attr_count;
  std::map<std::string, std::set<int>> attr_widths;
  int triangle_prims = 0;
  for (size_t mi = 0; mi < model.meshes.size(); ++mi) {
    auto const& mesh = model.meshes[mi];
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      auto const& p = mesh.primitives[pi];
      int const mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
      if (mode < TINYGLTF_MODE_TRIANGLES) continue;
      ++triangle_prims;
      std::string const ctx = ctxOf(int(mi), int(pi));
      for (auto const& [an, ai] : p.attributes) {
        if (!isKeptAttribute(an)) {
          ignored_attrs.insert(an);
          continue;
        }
        int nc = 0;
        size_t cnt = 0;
        if (Status s = reader.check(ai, specFor(an), ctx, &nc, &cnt); !s) return s;
        ++attr_count[an];
        attr_widths[an].insert(nc);
      }
      if (!p.attributes.count("POSITION")) return e.invalid(ctx + ": POSITION attribute missing");
    }
  }
  std::map<std::string, int> kept;  // attribute -> column count
  for (auto const& [an, cnt] : attr_count) {
    if (an == "POSITION") continue;
    if (cnt != triangle_prims) {
      out.warnings.push_back("attribute " + an + " ignored: present on " + std::to_string(cnt) +
                             " of " + std::to_string(triangle_prims) + " triangle primitives");
      continue;
    }
    auto const& w = attr_widths[an];
    if (an == "COLOR_0") {
      kept[an] = *w.rbegin();
    } else if (w.size() != 1) {
      out.warnings.push_back("attribute " + an + " ignored: its type differs between primitives");
    } else {
      kept[an] = *w.begin();
    }
  }
  if (!ignored_attrs.empty()) {
    std::string list;
    for (auto const& a : ignored_attrs) list += (list.empty() ? "" : ", ") + a;
    out.warnings.push_back("attributes not kept: " + list);
  }

  std::vector<Contribution> contribs;
  size_t total_v = 0, total_f = 0;
  for (int ii = 0; ii < static_cast<int>(instances.size()); ++ii) {
    int const mi = instances[size_t(ii)].mesh;
    auto const& mesh = model.meshes[size_t(mi)];
    for (int pi = 0; pi < static_cast<int>(mesh.primitives.size()); ++pi) {
      auto const& p = mesh.primitives[size_t(pi)];
      int const mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
      if (mode < TINYGLTF_MODE_TRIANGLES) {
        ++ignored_prims;
        continue;
      }
      std::string const ctx = ctxOf(mi, pi);
      int nc = 0;
      size_t nv = 0, ni = 0;
      if (Status s = reader.check(p.attributes.at("POSITION"), specFor("POSITION"), ctx, &nc, &nv); !s)
        return s;
      if (p.indices >= 0) {
        AccessorSpec const is{"indices", {TINYGLTF_TYPE_SCALAR}, false, false, false, true};
        if (Status s = reader.check(p.indices, is, ctx, &nc, &ni); !s) return s;
      } else {
        ni = nv;
      }
      if (mode == TINYGLTF_MODE_TRIANGLES && ni % 3 != 0)
        out.warnings.push_back(ctx + ": " + std::to_string(ni) +
                               " indices is not a multiple of 3; the last ones are ignored");
      size_t const nf = triangleCount(mode, ni);
      total_v += nv;
      total_f += nf;
      if (total_f > size_t(std::max(options.max_faces, 0)))
        return e.exhausted("more than " + std::to_string(options.max_faces) +
                           " triangles (max_faces)");
      if (total_v > size_t(std::max(options.max_vertices, 0)))
        return e.exhausted("more than " + std::to_string(options.max_vertices) +
                           " vertices (max_vertices)");
      if (contribs.size() >= size_t(std::max(options.max_faces, 1)))
        return e.exhausted("more primitive instances than max_faces");
      contribs.push_back({ii, mi, pi, nv, nf});
    }
  }
  if (ignored_prims > 0)
    out.warnings.push_back(std::to_string(ignored_prims) + " point/line primitives ignored");
  if (total_f == 0)
    return e.invalid(std::string("no triangles: ") +
                     (contribs.empty() ? "the file has no triangle primitive"
                                       : "its triangle primitives have fewer than 3 indices") +
                     (ignored_prims ? " (" + std::to_string(ignored_prims) +
                                          " point/line primitives ignored)"
                                    : std::string()));

  // ---- read
  Mesh& M = out.mesh;
  M.V.resize(Eigen::Index(total_v), 3);
  M.F.resize(Eigen::Index(total_f), 3);
  M.face_primitive.resize(total_f);
  for (auto const& [an, nc] : kept) {
    if (an == "TEXCOORD_0") M.UV.resize(Eigen::Index(total_v), 2);
    else M.attributes[an] = Eigen::MatrixXd(Eigen::Index(total_v), nc);
  }
  size_t voff = 0, foff = 0;
  std::vector<double> buf;
  std::vector<double> ibuf;
  for (size_t ci = 0; ci < contribs.size(); ++ci) {
    Contribution const& c = contribs[ci];
    Instance const& inst = instances[size_t(c.instance)];
    auto const& p = model.meshes[size_t(c.mesh)].primitives[size_t(c.primitive)];
    int const mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    std::string const ctx = ctxOf(c.mesh, c.primitive);
    GltfPrimitiveSource src;
    src.mesh = c.mesh;
    src.primitive = c.primitive;
    src.node = inst.node;
    src.material = p.material;
    src.mode = mode;
    src.world = inst.world;
    out.primitives.push_back(src);

    Eigen::Matrix3d const A = inst.world.topLeftCorner<3, 3>();
    Eigen::Vector3d const t = inst.world.topRightCorner<3, 1>();
    bool const identity = inst.world.isIdentity(0.0);
    double const det = A.determinant();
    // Normal matrix: cofactor matrix (inverse transpose up to a positive scale when det > 0).
    Eigen::Matrix3d cof;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        cof(r, k) = A((r + 1) % 3, (k + 1) % 3) * A((r + 2) % 3, (k + 2) % 3) -
                    A((r + 1) % 3, (k + 2) % 3) * A((r + 2) % 3, (k + 1) % 3);
    if (det < 0) cof = -cof;

    int const pos_acc = p.attributes.at("POSITION");
    reader.read(pos_acc, buf);
    for (size_t v = 0; v < c.vertices; ++v) {
      Eigen::Vector3d x(buf[3 * v], buf[3 * v + 1], buf[3 * v + 2]);
      if (!x.allFinite())
        return e.invalid(ctx + ": POSITION accessor " + std::to_string(pos_acc) + ": vertex " +
                         std::to_string(v) + " has a non-finite coordinate (NaN/Inf)");
      if (!identity) {
        x = A * x + t;
        if (!x.allFinite())
          return e.invalid(ctx + ": node " + std::to_string(inst.node) + ": vertex " +
                           std::to_string(v) + " is not finite after the node transform");
      }
      M.V.row(Eigen::Index(voff + v)) = x.transpose();
    }
    for (auto const& [an, nc] : kept) {
      int const acc = p.attributes.at(an);
      int anc = 0;
      size_t cnt = 0;
      if (Status s = reader.check(acc, specFor(an), ctx, &anc, &cnt); !s) return s;
      if (cnt != c.vertices)
        return e.invalid(ctx + ": " + an + " accessor " + std::to_string(acc) + ": count " +
                         std::to_string(cnt) + " differs from the POSITION count " +
                         std::to_string(c.vertices));
      reader.read(acc, buf);
      for (double x : buf)
        if (!std::isfinite(x))
          return e.invalid(ctx + ": " + an + " accessor " + std::to_string(acc) +
                           ": non-finite value (NaN/Inf)");
      if (an == "TEXCOORD_0") {
        for (size_t v = 0; v < cnt; ++v)
          M.UV.row(Eigen::Index(voff + v)) << buf[2 * v], buf[2 * v + 1];
        continue;
      }
      Eigen::MatrixXd& dst = M.attributes[an];
      for (size_t v = 0; v < cnt; ++v) {
        for (int k = 0; k < nc; ++k)
          dst(Eigen::Index(voff + v), k) = k < anc ? buf[v * anc + k] : 1.0;  // COLOR_0 alpha
        if (an == "NORMAL" && !identity) {
          Eigen::Vector3d n = cof * Eigen::Vector3d(dst.row(Eigen::Index(voff + v)).transpose());
          double const len = n.norm();
          if (len > 0 && std::isfinite(len)) n /= len;
          else n.setZero();
          dst.row(Eigen::Index(voff + v)) = n.transpose();
        }
      }
    }
    // Indices.
    size_t ni = c.vertices;
    if (p.indices >= 0) {
      reader.read(p.indices, ibuf);
      ni = ibuf.size();
      for (size_t k = 0; k < ni; ++k)
        if (ibuf[k] >= double(c.vertices))
          return e.invalid(ctx + ": indices accessor " + std::to_string(p.indices) + ": index " +
                           std::to_string(uint64_t(ibuf[k])) + " out of range (vertex count " +
                           std::to_string(c.vertices) + ")");
    }
    auto idx = [&](size_t k) -> int {
      return static_cast<int>(voff + (p.indices >= 0 ? size_t(ibuf[k]) : k));
    };
    for (size_t f = 0; f < c.faces; ++f) {
      int a, b, d;
      if (mode == TINYGLTF_MODE_TRIANGLES) {
        a = idx(3 * f), b = idx(3 * f + 1), d = idx(3 * f + 2);
      } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        a = idx(f);
        b = idx(f + 1 + f % 2);
        d = idx(f + 2 - f % 2);
      } else {  // fan
        a = idx(f + 1), b = idx(f + 2), d = idx(0);
      }
      if (det < 0) std::swap(b, d);
      M.F.row(Eigen::Index(foff + f)) << a, b, d;
      M.face_primitive[foff + f] = static_cast<int>(ci);
    }
    voff += c.vertices;
    foff += c.faces;
  }
  if (std::any_of(instances.begin(), instances.end(),
                  [](Instance const& i) { return i.world.topLeftCorner<3, 3>().determinant() < 0; }))
    out.warnings.push_back("node transforms with negative determinant: triangle winding flipped");

  if (options.repair) {
    Result<RepairReport> r = repairMesh(M, options.repair_options);
    if (!r) return e.invalid(r.status().message());
    out.repair = std::move(r.value());
    for (auto const& w : out.repair.warnings) out.warnings.push_back(w);
  } else if (Status s = validateMesh(M, e.name()); !s) {
    return s;
  }
  return out;
}

// ===================================================================================== writeGlb

namespace {

// The checks every GLB write starts with; parses options.asset_extras_json into `extras`.
Status checkWrite(Mesh const& mesh, GltfWriteOptions const& options, json& extras) {
  if (Status s = validateMesh(mesh, "writeGlb"); !s) return s;
  if (mesh.numFaces() == 0) return invalidArgument("writeGlb: the mesh has no faces");
  if (!options.asset_extras_json.empty()) {
    try {
      extras = json::parse(options.asset_extras_json);
    } catch (std::exception const& ex) {
      return invalidArgument(std::string("writeGlb: asset_extras_json is not JSON: ") + ex.what());
    }
    if (!extras.is_object()) return invalidArgument("writeGlb: asset_extras_json is not an object");
  }
  if (options.material_texture && !mesh.hasUV())
    return invalidArgument("writeGlb: material_texture needs TEXCOORD_0 (mesh.UV)");
  return Status::ok();
}

// Accumulates the BIN chunk, buffer views and accessors of a GLB, then assembles the file.
class GlbBuilder {
 public:
  // Appends the vertex streams and indices of `mesh` (all its vertices, its faces in order) and
  // returns the primitive's JSON (attributes, indices, mode).
  Result<json> addPrimitive(Mesh const& mesh) {
    std::vector<std::pair<std::string, Eigen::MatrixXd>> streams;
    streams.emplace_back("POSITION", mesh.V);
    if (auto it = mesh.attributes.find("NORMAL"); it != mesh.attributes.end()) {
      if (it->second.cols() != 3) return invalidArgument("writeGlb: NORMAL must have 3 columns");
      streams.emplace_back("NORMAL", it->second);
    }
    if (mesh.hasUV()) streams.emplace_back("TEXCOORD_0", mesh.UV);
    if (auto it = mesh.attributes.find("COLOR_0"); it != mesh.attributes.end()) {
      if (it->second.cols() != 3 && it->second.cols() != 4)
        return invalidArgument("writeGlb: COLOR_0 must have 3 or 4 columns");
      streams.emplace_back("COLOR_0", it->second);
    }
    for (auto const& [an, a] : mesh.attributes) {
      if (an.empty() || an[0] != '_') continue;
      if (a.cols() < 1 || a.cols() > 4)
        return invalidArgument("writeGlb: attribute " + an + " has " + std::to_string(a.cols()) +
                               " columns (1 to 4 supported)");
      streams.emplace_back(an, a);
    }
    static char const* const kTypes[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};
    int const nv = mesh.numVertices();
    json attributes = json::object();
    for (auto const& [an, a] : streams) {
      int const cols = static_cast<int>(a.cols());
      size_t const offset = bin_.size();
      std::vector<float> mn(size_t(cols), std::numeric_limits<float>::infinity());
      std::vector<float> mx(size_t(cols), -std::numeric_limits<float>::infinity());
      for (int v = 0; v < nv; ++v) {
        for (int k = 0; k < cols; ++k) {
          float const f = static_cast<float>(a(v, k));
          if (!std::isfinite(f))
            return invalidArgument("writeGlb: " + an + " of vertex " + std::to_string(v) +
                                   " is not finite in float32");
          mn[size_t(k)] = std::min(mn[size_t(k)], f);
          mx[size_t(k)] = std::max(mx[size_t(k)], f);
          appendRaw(f);
        }
      }
      views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset},
                        {"target", 34962}});
      json acc = {{"bufferView", views_.size() - 1}, {"componentType", 5126}, {"count", nv},
                  {"type", kTypes[cols]}};
      if (an == "POSITION") {
        acc["min"] = json::array();
        acc["max"] = json::array();
        for (int k = 0; k < cols; ++k) {
          acc["min"].push_back(double(mn[size_t(k)]));
          acc["max"].push_back(double(mx[size_t(k)]));
        }
      }
      accessors_.push_back(acc);
      attributes[an] = accessors_.size() - 1;
    }
    size_t const offset = bin_.size();
    for (int f = 0; f < mesh.numFaces(); ++f)
      for (int k = 0; k < 3; ++k) appendRaw(static_cast<uint32_t>(mesh.F(f, k)));
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset},
                      {"target", 34963}});
    accessors_.push_back({{"bufferView", views_.size() - 1}, {"componentType", 5125},
                          {"count", mesh.numFaces() * 3}, {"type", "SCALAR"}});
    return json{{"attributes", attributes}, {"indices", accessors_.size() - 1}, {"mode", 4}};
  }

  // The GLB of `doc` (its meshes, nodes, scenes and scene already set) with the asset, the
  // material (options.material_texture: put on every primitive) and the buffers added.
  Result<std::string> finish(json doc, json const& extras, GltfWriteOptions const& options) {
    doc["asset"] = {{"version", "2.0"}, {"generator", options.generator}};
    if (!extras.is_null()) doc["asset"]["extras"] = extras;
    if (options.material_texture) {
      json image;
      if (!options.embedded_png.empty()) {
        pad4();
        size_t const offset = bin_.size();
        bin_ += options.embedded_png;
        views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset}});
        image = {{"bufferView", views_.size() - 1}, {"mimeType", "image/png"}};
      } else {
        image = {{"uri", options.texture_uri}};
      }
      doc["images"] = json::array({image});
      doc["samplers"] = json::array(
          {{{"magFilter", 9729}, {"minFilter", 9729}, {"wrapS", 33071}, {"wrapT", 33071}}});
      doc["textures"] = json::array({{{"sampler", 0}, {"source", 0}}});
      doc["materials"] = json::array({{{"pbrMetallicRoughness",
                                        {{"baseColorTexture", {{"index", 0}}},
                                         {"metallicFactor", 0.0},
                                         {"roughnessFactor", 1.0}}}}});
      for (auto& m : doc["meshes"])
        for (auto& p : m["primitives"]) p["material"] = 0;
    }
    pad4();
    doc["buffers"] = json::array({{{"byteLength", bin_.size()}}});
    doc["bufferViews"] = views_;
    doc["accessors"] = accessors_;
    std::string text = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    text.append((4 - text.size() % 4) % 4, ' ');
    uint64_t const total = 12 + 8 + text.size() + 8 + bin_.size();
    if (total > std::numeric_limits<uint32_t>::max())
      return resourceExhausted("writeGlb: the GLB would exceed 4 GiB");
    std::string glb;
    glb.reserve(size_t(total));
    appendU32(glb, kGlbMagic);
    appendU32(glb, 2);
    appendU32(glb, uint32_t(total));
    appendU32(glb, uint32_t(text.size()));
    appendU32(glb, kChunkJson);
    glb += text;
    appendU32(glb, uint32_t(bin_.size()));
    appendU32(glb, kChunkBin);
    glb += bin_;
    return glb;
  }

 private:
  template <typename T>
  void appendRaw(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    bin_.append(b, sizeof(T));
  }
  void pad4() { bin_.append((4 - bin_.size() % 4) % 4, '\0'); }

  std::string bin_;
  json views_ = json::array();
  json accessors_ = json::array();
};

Result<std::string> writeSingleNode(Mesh const& mesh, json const& extras,
                                    GltfWriteOptions const& options) {
  GlbBuilder builder;
  Result<json> primitive = builder.addPrimitive(mesh);
  if (!primitive) return primitive.status();
  json doc;
  doc["meshes"] = json::array({{{"primitives", json::array({*primitive})}}});
  doc["nodes"] = json::array({{{"mesh", 0}}});
  doc["scenes"] = json::array({{{"nodes", json::array({0})}}});
  doc["scene"] = 0;
  return builder.finish(std::move(doc), extras, options);
}

// A world matrix whose linear part can be inverted in double precision without losing the
// positions (relative to its scale).
bool invertible(Eigen::Matrix4d const& world) {
  if (!world.allFinite()) return false;
  Eigen::Matrix3d const a = world.topLeftCorner<3, 3>();
  double const s = a.cwiseAbs().maxCoeff();
  return s > 0 && std::abs(a.determinant()) > 1e-12 * s * s * s;
}

// Why `mesh` cannot be written into the hierarchy of `source`, or "".
std::string sceneProblem(Mesh const& mesh, LoadedMesh const& source) {
  GltfSceneInfo const& scene = source.scene;
  if (scene.empty())
    return "the input has no node hierarchy (no nodes, not glTF, or loaded without node "
           "transforms)";
  if (mesh.face_primitive.size() != size_t(mesh.numFaces()))
    return "face_primitive does not have one entry per face";
  std::vector<char> checked(source.primitives.size(), 0);
  for (int f = 0; f < mesh.numFaces(); ++f) {
    int const p = mesh.face_primitive[size_t(f)];
    if (p < 0 || size_t(p) >= source.primitives.size())
      return "face " + std::to_string(f) + ": face_primitive " + std::to_string(p) +
             " is not a primitive instance of the input";
    if (checked[size_t(p)]) continue;
    checked[size_t(p)] = 1;
    GltfPrimitiveSource const& src = source.primitives[size_t(p)];
    if (src.node < 0 || size_t(src.node) >= scene.nodes.size())
      return "primitive instance " + std::to_string(p) + " has no node";
    if (src.mesh < 0 || size_t(src.mesh) >= scene.meshes.size())
      return "primitive instance " + std::to_string(p) + " has no mesh";
    if (!invertible(src.world))
      return "node " + std::to_string(src.node) + ": singular world matrix";
  }
  // Extras are written back as parsed JSON (putExtras); text that is not JSON cannot be.
  auto badExtras = [](std::string const& x) {
    return !x.empty() && json::parse(x, nullptr, /*allow_exceptions=*/false).is_discarded();
  };
  for (size_t n = 0; n < scene.nodes.size(); ++n)
    if (badExtras(scene.nodes[n].extras_json)) return "node " + std::to_string(n) + ": extras are not JSON";
  for (size_t s = 0; s < scene.scenes.size(); ++s)
    if (badExtras(scene.scenes[s].extras_json)) return "scene " + std::to_string(s) + ": extras are not JSON";
  for (size_t m = 0; m < scene.meshes.size(); ++m)
    if (badExtras(scene.meshes[m].extras_json)) return "mesh " + std::to_string(m) + ": extras are not JSON";
  return "";
}

// The faces `faces` of `mesh` as a self-contained mesh in the frame of a node whose world
// matrix is `world` (the inverse of what loadGltf applied).
Mesh primitiveInNodeFrame(Mesh const& mesh, std::vector<int> const& faces,
                          Eigen::Matrix4d const& world) {
  Eigen::Matrix3d const a = world.topLeftCorner<3, 3>();
  Eigen::Vector3d const t = world.topRightCorner<3, 1>();
  Eigen::Matrix3d const a_inv = a.inverse();
  bool const mirror = a.determinant() < 0;
  std::unordered_map<int, int> local;
  std::vector<int> source;  // local vertex -> mesh vertex, in order of first use
  Mesh out;
  out.F.resize(Eigen::Index(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      int const v = mesh.F(faces[i], k);
      auto [it, inserted] = local.emplace(v, static_cast<int>(source.size()));
      if (inserted) source.push_back(v);
      out.F(Eigen::Index(i), k) = it->second;
    }
    if (mirror) std::swap(out.F(Eigen::Index(i), 1), out.F(Eigen::Index(i), 2));
  }
  Eigen::Index const nv = Eigen::Index(source.size());
  out.V.resize(nv, 3);
  for (Eigen::Index v = 0; v < nv; ++v)
    out.V.row(v) = (a_inv * (mesh.V.row(source[size_t(v)]).transpose() - t)).transpose();
  if (mesh.hasUV()) {
    out.UV.resize(nv, 2);
    for (Eigen::Index v = 0; v < nv; ++v) out.UV.row(v) = mesh.UV.row(source[size_t(v)]);
  }
  for (auto const& [name, values] : mesh.attributes) {
    Eigen::MatrixXd x(nv, values.cols());
    for (Eigen::Index v = 0; v < nv; ++v) x.row(v) = values.row(source[size_t(v)]);
    if (name == "NORMAL" && values.cols() == 3) {
      // loadGltf mapped normals by the inverse transpose of a; back by its transpose.
      for (Eigen::Index v = 0; v < nv; ++v) {
        Eigen::Vector3d n = a.transpose() * x.row(v).transpose();
        double const len = n.norm();
        if (len > 0 && std::isfinite(len)) n /= len;
        else n.setZero();
        x.row(v) = n.transpose();
      }
    }
    out.attributes[name] = std::move(x);
  }
  return out;
}

// Sets obj["extras"] to the parsed extras_json when there is one (sceneProblem has checked that
// every one parses).
void putExtras(json& obj, std::string const& extras_json) {
  if (!extras_json.empty()) obj["extras"] = json::parse(extras_json);
}

}  // namespace

Result<std::string> writeGlb(Mesh const& mesh, GltfWriteOptions const& options) {
  json extras;
  if (Status s = checkWrite(mesh, options, extras); !s) return s;
  return writeSingleNode(mesh, extras, options);
}

Result<std::string> writeGlbWithScene(Mesh const& mesh, LoadedMesh const& source,
                                      GltfWriteOptions const& options, std::string* fallback) {
  json extras;
  if (Status s = checkWrite(mesh, options, extras); !s) return s;
  std::string const why = sceneProblem(mesh, source);
  if (fallback) *fallback = why;
  if (!why.empty()) return writeSingleNode(mesh, extras, options);
  GltfSceneInfo const& scene = source.scene;

  // Faces per primitive instance, in face order; instances grouped by node, in instance order.
  std::vector<std::vector<int>> faces(source.primitives.size());
  for (int f = 0; f < mesh.numFaces(); ++f) faces[size_t(mesh.face_primitive[size_t(f)])].push_back(f);
  std::vector<int> node_mesh(scene.nodes.size(), -1);  // node -> output mesh
  std::vector<std::vector<int>> mesh_instances;        // output mesh -> primitive instances
  for (size_t p = 0; p < source.primitives.size(); ++p) {
    if (faces[p].empty()) continue;
    int const node = source.primitives[p].node;
    if (node_mesh[size_t(node)] < 0) {
      node_mesh[size_t(node)] = static_cast<int>(mesh_instances.size());
      mesh_instances.emplace_back();
    }
    mesh_instances[size_t(node_mesh[size_t(node)])].push_back(static_cast<int>(p));
  }

  GlbBuilder builder;
  json meshes = json::array();
  std::vector<int> uses(scene.meshes.size(), 0);  // output meshes made of each input mesh so far
  for (auto const& instances : mesh_instances) {
    GltfPrimitiveSource const& first = source.primitives[size_t(instances[0])];
    json primitives = json::array();
    for (int p : instances) {
      Mesh const local = primitiveInNodeFrame(mesh, faces[size_t(p)], source.primitives[size_t(p)].world);
      Result<json> primitive = builder.addPrimitive(local);
      if (!primitive) return primitive.status();
      primitives.push_back(std::move(primitive).value());
    }
    json m = {{"primitives", std::move(primitives)}};
    GltfMeshInfo const& info = scene.meshes[size_t(first.mesh)];
    int const k = uses[size_t(first.mesh)]++;
    if (!info.name.empty()) m["name"] = k == 0 ? info.name : info.name + "." + std::to_string(k);
    putExtras(m, info.extras_json);
    meshes.push_back(std::move(m));
  }

  json nodes = json::array();
  for (size_t i = 0; i < scene.nodes.size(); ++i) {
    GltfNodeInfo const& n = scene.nodes[i];
    json node = json::object();
    if (!n.name.empty()) node["name"] = n.name;
    if (!n.matrix.empty()) node["matrix"] = n.matrix;
    if (!n.translation.empty()) node["translation"] = n.translation;
    if (!n.rotation.empty()) node["rotation"] = n.rotation;
    if (!n.scale.empty()) node["scale"] = n.scale;
    if (!n.children.empty()) node["children"] = n.children;
    if (node_mesh[i] >= 0) node["mesh"] = node_mesh[i];
    putExtras(node, n.extras_json);
    nodes.push_back(std::move(node));
  }
  json doc;
  doc["meshes"] = std::move(meshes);
  doc["nodes"] = std::move(nodes);
  if (!scene.scenes.empty()) {
    json scenes = json::array();
    for (GltfSceneEntry const& s : scene.scenes) {
      json entry = json::object();
      if (!s.name.empty()) entry["name"] = s.name;
      if (!s.nodes.empty()) entry["nodes"] = s.nodes;
      putExtras(entry, s.extras_json);
      scenes.push_back(std::move(entry));
    }
    doc["scenes"] = std::move(scenes);
  }
  if (scene.default_scene >= 0) doc["scene"] = scene.default_scene;
  return builder.finish(std::move(doc), extras, options);
}

}  // namespace sigparam
