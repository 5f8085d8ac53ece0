#include "sigparam/mesh/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace sigparam {
namespace {

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

// Element counts declared in an OFF or PLY header, checked before CGAL reserves memory for them.
Status checkDeclaredCounts(std::string_view bytes, std::string const& format, std::string const& name,
                           GltfLoadOptions const& o) {
  long long nv = -1, nf = -1;
  std::string head(bytes.substr(0, std::min<size_t>(bytes.size(), 4096)));
  std::istringstream in(head);
  if (format == "off") {
    std::string tok;
    std::vector<long long> nums;
    bool seen_keyword = false;
    while (nums.size() < 2 && in >> tok) {
      if (tok[0] == '#') {
        std::string rest;
        std::getline(in, rest);
        continue;
      }
      if (!seen_keyword && tok.find("OFF") != std::string::npos) {
        seen_keyword = true;
        if (tok.find("BINARY") != std::string::npos) break;
        continue;
      }
      if (tok == "BINARY") break;
      char* end = nullptr;
      long long v = std::strtoll(tok.c_str(), &end, 10);
      if (end == tok.c_str() || *end != '\0') break;
      nums.push_back(v);
    }
    if (nums.size() == 2) nv = nums[0], nf = nums[1];
  } else if (format == "ply") {
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string kw, what;
      long long n = -1;
      ls >> kw >> what >> n;
      if (kw == "element" && what == "vertex") nv = n;
      if (kw == "element" && what == "face") nf = n;
      if (kw == "end_header") break;
    }
  }
  if (nv < -1 || nf < -1) return invalidArgument(name + ": negative element count in the header");
  if (nv > o.max_vertices)
    return resourceExhausted(name + ": header declares " + std::to_string(nv) +
                             " vertices, more than max_vertices " + std::to_string(o.max_vertices));
  if (nf > o.max_faces)
    return resourceExhausted(name + ": header declares " + std::to_string(nf) +
                             " faces, more than max_faces " + std::to_string(o.max_faces));
  // Every element takes at least 2 bytes (one binary byte or digit plus separator).
  if (std::max(nv, 0ll) + std::max(nf, 0ll) > static_cast<long long>(bytes.size()))
    return invalidArgument(name + ": header declares " + std::to_string(nv) + " vertices and " +
                           std::to_string(nf) + " faces, more than the " +
                           std::to_string(bytes.size()) + " bytes can hold");
  return Status::ok();
}

Result<LoadedMesh> loadSoup(std::string_view bytes, std::string const& format, std::string const& name,
                            MeshLoadOptions const& options) {
  GltfLoadOptions const& o = options.gltf;
  if (bytes.empty()) return invalidArgument(name + ": empty input");
  if (Status s = checkDeclaredCounts(bytes, format, name, o); !s) return s;
  detail::PolygonSoup soup;
  if (Status s = detail::readPolygonSoup(bytes, format, name, soup); !s) return s;
  LoadedMesh out;
  if (soup.points.size() > size_t(std::max(o.max_vertices, 0)))
    return resourceExhausted(name + ": " + std::to_string(soup.points.size()) +
                             " vertices, more than max_vertices " + std::to_string(o.max_vertices));
  size_t nf = 0, small = 0;
  for (size_t p = 0; p < soup.polygons.size(); ++p) {
    auto const& poly = soup.polygons[p];
    if (poly.size() < 3) {
      ++small;
      continue;
    }
    for (size_t idx : poly)
      if (idx >= soup.points.size())
        return invalidArgument(name + ": polygon " + std::to_string(p) + ": vertex index " +
                               std::to_string(idx) + " out of range (vertex count " +
                               std::to_string(soup.points.size()) + ")");
    nf += poly.size() - 2;
    if (nf > size_t(std::max(o.max_faces, 0)))
      return resourceExhausted(name + ": more than " + std::to_string(o.max_faces) +
                               " triangles (max_faces)");
  }
  if (small > 0)
    out.warnings.push_back(std::to_string(small) + " polygons with fewer than 3 vertices ignored");
  if (nf == 0) return invalidArgument(name + ": no triangles (no polygon with 3 or more vertices)");
  Mesh& m = out.mesh;
  m.V.resize(Eigen::Index(soup.points.size()), 3);
  for (size_t v = 0; v < soup.points.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      double const x = soup.points[v][size_t(k)];
      if (!std::isfinite(x))
        return invalidArgument(name + ": vertex " + std::to_string(v) +
                               " has a non-finite coordinate (NaN/Inf)");
      m.V(Eigen::Index(v), k) = x;
    }
  }
  m.F.resize(Eigen::Index(nf), 3);
  size_t f = 0, fanned = 0;
  for (auto const& poly : soup.polygons) {
    if (poly.size() < 3) continue;
    if (poly.size() > 3) ++fanned;
    for (size_t k = 1; k + 1 < poly.size(); ++k)
      m.F.row(Eigen::Index(f++)) << int(poly[0]), int(poly[k]), int(poly[k + 1]);
  }
  m.face_primitive.assign(nf, 0);
  if (fanned > 0)
    out.warnings.push_back(std::to_string(fanned) + " polygons with more than 3 vertices fan-triangulated");
  GltfPrimitiveSource src;
  out.primitives.push_back(src);
  if (Status s = validateMesh(m, name); !s) return s;
  return out;
}

}  // namespace

std::string meshFormatFromName(std::string_view name) {
  std::string const n = lower(name);
  size_t const dot = n.rfind('.');
  if (dot == std::string::npos) return "";
  std::string const ext = n.substr(dot + 1);
  for (char const* f : {"glb", "gltf", "off", "obj", "ply"})
    if (ext == f) return ext;
  return "";
}

Result<LoadedMesh> loadMeshBytes(std::string_view bytes, std::string_view name,
                                 MeshLoadOptions const& options) {
  std::string const n(name);
  std::string const format = meshFormatFromName(name);
  if (format.empty())
    return invalidArgument(n + ": unknown mesh format (expected .glb, .gltf, .off, .obj or .ply)");
  Result<LoadedMesh> m = format == "glb" || format == "gltf" ? loadGltf(bytes, name, options.gltf)
                                                              : loadSoup(bytes, format, n, options);
  if (!m) return m;
  if (options.repair)
    if (Status s = repairLoadedMesh(*m, options.repair_options, n); !s) return s;
  return m;
}

Result<LoadedMesh> loadMeshFile(std::string const& path, MeshLoadOptions const& options) {
  std::error_code ec;
  auto const size = std::filesystem::file_size(path, ec);
  if (ec) return notFound(path + ": cannot read (" + ec.message() + ")");
  if (static_cast<long long>(size) > options.max_file_bytes)
    return resourceExhausted(path + ": " + std::to_string(size) + " bytes, more than max_file_bytes " +
                             std::to_string(options.max_file_bytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFound(path + ": cannot open");
  std::string bytes(static_cast<size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), static_cast<std::streamsize>(size)))
    return notFound(path + ": read failed");
  MeshLoadOptions o = options;
  if (o.allow_external_uris && o.gltf.base_dir.empty()) {
    auto dir = std::filesystem::path(path).parent_path();
    o.gltf.base_dir = dir.empty() ? std::string(".") : dir.string();
  }
  std::string const name = std::filesystem::path(path).filename().string();
  return loadMeshBytes(bytes, name, o);
}

}  // namespace sigparam
