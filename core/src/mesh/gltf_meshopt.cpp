#include "gltf_meshopt.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <limits>
#include <tuple>

#include "gltf_json_checks.h"

namespace sigparam::gltf {
namespace {

char const* const kExt = "EXT_meshopt_compression";

// The extension object of obj, or nullptr.
json const* extensionOf(json const& obj, char const* name) {
  auto ext = obj.find("extensions");
  if (ext == obj.end() || !ext->is_object()) return nullptr;
  auto it = ext->find(name);
  return it == ext->end() ? nullptr : &*it;
}

Status readString(json const& obj, char const* key, std::string const& where, Errors const& e,
                  std::string const& absent, std::string& out) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (absent.empty()) return e.invalid(where + ": required property '" + key + "' missing");
    out = absent;
    return Status::ok();
  }
  if (!it->is_string()) return e.invalid(where + ": '" + key + "' is not a string");
  out = it->get<std::string>();
  return Status::ok();
}

// The first use of each buffer view by a primitive, "mesh M primitive P: NAME accessor A", for the
// messages of a view that does not decode.
std::vector<std::string> viewUsers(json const& root) {
  json const& views = arrayOrEmpty(root, "bufferViews");
  json const& accessors = arrayOrEmpty(root, "accessors");
  std::vector<std::string> users(views.size());
  auto note = [&](json const& view, std::string const& who) {
    if (view.is_number_unsigned() && view.get<size_t>() < users.size() && users[view.get<size_t>()].empty())
      users[view.get<size_t>()] = who;
  };
  json const& meshes = arrayOrEmpty(root, "meshes");
  for (size_t m = 0; m < meshes.size(); ++m) {
    json const& prims = arrayOrEmpty(meshes[m], "primitives");
    for (size_t p = 0; p < prims.size(); ++p) {
      std::vector<std::pair<std::string, json>> uses;
      if (auto a = prims[p].find("attributes"); a != prims[p].end() && a->is_object())
        for (auto it = a->begin(); it != a->end(); ++it) uses.emplace_back(it.key(), it.value());
      if (auto i = prims[p].find("indices"); i != prims[p].end()) uses.emplace_back("indices", *i);
      for (auto const& [name, acc] : uses) {
        if (!acc.is_number_unsigned() || acc.get<size_t>() >= accessors.size()) continue;
        json const& a = accessors[acc.get<size_t>()];
        std::string const who = primitiveContext(int(m), int(p)) + ": " + name + " accessor " +
                                std::to_string(acc.get<size_t>());
        if (auto v = a.find("bufferView"); v != a.end()) note(*v, who);
        if (auto sp = a.find("sparse"); sp != a.end() && sp->is_object())
          for (char const* part : {"indices", "values"})
            if (auto q = sp->find(part); q != sp->end() && q->is_object())
              if (auto v = q->find("bufferView"); v != q->end()) note(*v, who);
      }
    }
  }
  return users;
}

}  // namespace

std::string meshoptShapeProblem(MeshoptView const& v) {
  static char const* const kModes[] = {"ATTRIBUTES", "TRIANGLES", "INDICES"};
  static char const* const kFilters[] = {"NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"};
  bool ok = false;
  if (v.mode == MeshoptMode::kAttributes) {
    ok = v.stride > 0 && v.stride % 4 == 0 && v.stride <= 256;
    if (v.filter == MeshoptFilter::kOctahedral) ok = ok && (v.stride == 4 || v.stride == 8);
    if (v.filter == MeshoptFilter::kQuaternion) ok = ok && v.stride == 8;
  } else {
    ok = (v.stride == 2 || v.stride == 4) && v.filter == MeshoptFilter::kNone;
    if (ok && v.mode == MeshoptMode::kTriangles && v.count % 3 != 0)
      return "count " + std::to_string(v.count) + " of TRIANGLES is not a multiple of 3";
  }
  if (ok) return "";
  return "byteStride " + std::to_string(v.stride) + " not allowed with mode " + kModes[int(v.mode)] +
         " and filter " + kFilters[int(v.filter)];
}

Status readMeshoptViews(json const& root, GltfLoadOptions const& o, Errors const& e,
                        std::vector<MeshoptView>& out) {
  json const& views = arrayOrEmpty(root, "bufferViews");
  size_t const nb = arrayOrEmpty(root, "buffers").size();
  for (size_t i = 0; i < views.size(); ++i) {
    json const* m = extensionOf(views[i], kExt);
    if (!m) continue;
    std::string const where = "bufferView " + std::to_string(i) + ": " + kExt;
    if (!m->is_object()) return e.invalid(where + " is not an object");
    for (auto [key, lo, required] : {std::tuple{"buffer", 0, true}, std::tuple{"byteOffset", 0, false},
                                     std::tuple{"byteLength", 1, true}, std::tuple{"byteStride", 1, true},
                                     std::tuple{"count", 1, true}})
      if (Status s = checkInt(*m, key, where, e, required, lo, std::numeric_limits<uint32_t>::max()); !s)
        return s;
    MeshoptView v;
    v.view = int(i);
    v.buffer = (*m)["buffer"].get<int>();
    if (size_t(v.buffer) >= nb)
      return e.invalid(where + ": missing buffer " + std::to_string(v.buffer) + " (the file has " +
                       std::to_string(nb) + " buffers)");
    v.offset = m->value("byteOffset", size_t(0));
    v.length = (*m)["byteLength"].get<size_t>();
    v.stride = (*m)["byteStride"].get<size_t>();
    v.count = (*m)["count"].get<size_t>();
    std::string mode, filter;
    if (Status s = readString(*m, "mode", where, e, "", mode); !s) return s;
    if (Status s = readString(*m, "filter", where, e, "NONE", filter); !s) return s;
    if (mode == "ATTRIBUTES") v.mode = MeshoptMode::kAttributes;
    else if (mode == "TRIANGLES") v.mode = MeshoptMode::kTriangles;
    else if (mode == "INDICES") v.mode = MeshoptMode::kIndices;
    else return e.invalid(where + ": unknown mode '" + shorten(mode, 40) + "'");
    if (filter == "NONE") v.filter = MeshoptFilter::kNone;
    else if (filter == "OCTAHEDRAL") v.filter = MeshoptFilter::kOctahedral;
    else if (filter == "QUATERNION") v.filter = MeshoptFilter::kQuaternion;
    else if (filter == "EXPONENTIAL") v.filter = MeshoptFilter::kExponential;
    else return e.invalid(where + ": unknown filter '" + shorten(filter, 40) + "'");
    if (std::string const why = meshoptShapeProblem(v); !why.empty()) return e.invalid(where + ": " + why);
    size_t const limit = v.mode == MeshoptMode::kAttributes ? size_t(std::max(o.max_vertices, 0))
                                                            : 3 * size_t(std::max(o.max_faces, 0));
    if (v.count > limit)
      return e.exhausted(where + ": count " + std::to_string(v.count) + " is more than the limit " +
                         std::to_string(limit) + (v.mode == MeshoptMode::kAttributes ? " (max_vertices)" : " (3 × max_faces)"));
    uint64_t const view_length = views[i].value("byteLength", uint64_t(0));
    if (uint64_t(v.count) * v.stride != view_length)
      return e.invalid(where + ": count " + std::to_string(v.count) + " × byteStride " + std::to_string(v.stride) +
                       " is not the view's byteLength " + std::to_string(view_length));
    out.push_back(v);
  }
  return Status::ok();
}

bool decodeMeshopt(unsigned char const* src, size_t size, MeshoptView const& v, std::vector<unsigned char>& out,
                   std::string& why) {
  why = meshoptShapeProblem(v);  // the decoders assert on these
  if (!why.empty()) return false;
  out.assign(v.count * v.stride, 0);
  int rc = 0;
  switch (v.mode) {
    case MeshoptMode::kAttributes: rc = meshopt_decodeVertexBuffer(out.data(), v.count, v.stride, src, size); break;
    case MeshoptMode::kTriangles: rc = meshopt_decodeIndexBuffer(out.data(), v.count, v.stride, src, size); break;
    case MeshoptMode::kIndices: rc = meshopt_decodeIndexSequence(out.data(), v.count, v.stride, src, size); break;
  }
  if (rc != 0) {
    why = "the " + std::to_string(size) + " encoded bytes do not decode to " + std::to_string(v.count) +
          " elements of " + std::to_string(v.stride) + " bytes (meshoptimizer error " + std::to_string(rc) + ")";
    return false;
  }
  switch (v.filter) {
    case MeshoptFilter::kNone: break;
    case MeshoptFilter::kOctahedral: meshopt_decodeFilterOct(out.data(), v.count, v.stride); break;
    case MeshoptFilter::kQuaternion: meshopt_decodeFilterQuat(out.data(), v.count, v.stride); break;
    case MeshoptFilter::kExponential: meshopt_decodeFilterExp(out.data(), v.count, v.stride); break;
  }
  return true;
}

Status decodeMeshoptViews(std::vector<MeshoptView> const& views, json const& root, tinygltf::Model& model,
                          Errors const& e) {
  if (views.empty()) return Status::ok();
  std::vector<std::string> const users = viewUsers(root);
  for (MeshoptView const& v : views) {
    std::string const user = size_t(v.view) < users.size() && !users[size_t(v.view)].empty()
                                 ? users[size_t(v.view)] + ": "
                                 : std::string();
    std::string const where = user + "bufferView " + std::to_string(v.view) + ": " + kExt;
    auto const& src = model.buffers[size_t(v.buffer)].data;
    if (uint64_t(v.offset) + v.length > src.size())
      return e.invalid(where + ": byteOffset " + std::to_string(v.offset) + " + byteLength " +
                       std::to_string(v.length) + " is past the end of buffer " + std::to_string(v.buffer) +
                       " (" + std::to_string(src.size()) + " bytes)");
    tinygltf::Buffer decoded;
    std::string why;
    if (!decodeMeshopt(src.data() + v.offset, v.length, v, decoded.data, why)) return e.invalid(where + ": " + why);
    model.buffers.push_back(std::move(decoded));
    tinygltf::BufferView& view = model.bufferViews[size_t(v.view)];
    view.buffer = static_cast<int>(model.buffers.size() - 1);
    view.byteOffset = 0;
    view.byteLength = v.count * v.stride;
  }
  return Status::ok();
}

}  // namespace sigparam::gltf
