#include "gltf_draco.h"

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "gltf_accessors.h"
#include "gltf_json_checks.h"

namespace sigparam::gltf {
namespace {

char const* const kExt = "KHR_draco_mesh_compression";

// The values of one point as `components` values of type T, appended to out.
template <typename T>
bool appendValue(draco::PointAttribute const& a, draco::AttributeValueIndex v, int components,
                 std::vector<unsigned char>& out) {
  T value[4] = {};
  if (!a.ConvertValue<T>(v, int8_t(components), value)) return false;
  size_t const at = out.size();
  out.resize(at + sizeof(T) * size_t(components));
  std::memcpy(out.data() + at, value, sizeof(T) * size_t(components));
  return true;
}

bool appendValueOfType(draco::PointAttribute const& a, draco::AttributeValueIndex v, int ct, int components,
                       std::vector<unsigned char>& out) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return appendValue<int8_t>(a, v, components, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return appendValue<uint8_t>(a, v, components, out);
    case TINYGLTF_COMPONENT_TYPE_SHORT: return appendValue<int16_t>(a, v, components, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return appendValue<uint16_t>(a, v, components, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return appendValue<uint32_t>(a, v, components, out);
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return appendValue<float>(a, v, components, out);
    default: return false;
  }
}

// A buffer holding `bytes`, a view over all of it and an accessor like `like` over the view.
int addAccessor(tinygltf::Model& model, std::vector<unsigned char> bytes, tinygltf::Accessor like) {
  tinygltf::Buffer buffer;
  buffer.data = std::move(bytes);
  tinygltf::BufferView view;
  view.buffer = static_cast<int>(model.buffers.size());
  view.byteOffset = 0;
  view.byteLength = buffer.data.size();
  model.buffers.push_back(std::move(buffer));
  model.bufferViews.push_back(view);
  like.bufferView = static_cast<int>(model.bufferViews.size() - 1);
  like.byteOffset = 0;
  like.sparse.isSparse = false;  // the decoded values are all there
  model.accessors.push_back(std::move(like));
  return static_cast<int>(model.accessors.size() - 1);
}

// Reads the fields of a Draco header in order; every read fails past the end.
class HeaderReader {
 public:
  explicit HeaderReader(std::string_view b) : b_(b) {}
  bool u8(uint32_t& v) {
    if (at_ >= b_.size()) return false;
    v = static_cast<unsigned char>(b_[at_++]);
    return true;
  }
  bool u16(uint32_t& v) {
    uint32_t lo = 0, hi = 0;
    if (!u8(lo) || !u8(hi)) return false;
    v = lo | (hi << 8);
    return true;
  }
  bool u32(uint32_t& v) {
    uint32_t lo = 0, hi = 0;
    if (!u16(lo) || !u16(hi)) return false;
    v = lo | (hi << 16);
    return true;
  }
  // LEB128, at most 5 bytes for a 32-bit value.
  bool varint(uint32_t& v) {
    uint64_t value = 0;
    for (int i = 0; i < 5; ++i) {
      uint32_t byte = 0;
      if (!u8(byte)) return false;
      value |= uint64_t(byte & 0x7f) << (7 * i);
      if (!(byte & 0x80)) {
        if (value > 0xffffffffu) return false;
        v = static_cast<uint32_t>(value);
        return true;
      }
    }
    return false;
  }
  bool skip(uint32_t n) {
    if (n > b_.size() - at_) return false;
    at_ += n;
    return true;
  }
  // One metadata element (entries, then sub-metadata, recursively; at most 32 deep).
  bool metadataElement(int depth) {
    uint32_t entries = 0, size = 0, subs = 0;
    if (depth > 32 || !varint(entries)) return false;
    for (uint32_t i = 0; i < entries; ++i)
      if (!u8(size) || !skip(size) || !u8(size) || !skip(size)) return false;
    if (!varint(subs)) return false;
    for (uint32_t i = 0; i < subs; ++i)
      if (!u8(size) || !skip(size) || !metadataElement(depth + 1)) return false;
    return true;
  }

 private:
  std::string_view b_;
  size_t at_ = 0;
};

}  // namespace

namespace {

// The connectivity counts that follow the header at `r` (faces; vertices with edgebreaker's split
// and new vertices), or an error text.
std::string connectivityCounts(HeaderReader r, uint32_t version, uint32_t method, uint64_t& faces, uint64_t& vertices) {
  bool const varints = version >= 0x0202;  // counts are varints from bitstream 2.2 on, uint32 before
  auto count = [&](uint32_t& v) { return varints ? r.varint(v) : r.u32(v); };
  if (method == 0) {  // sequential: faces, points
    uint32_t f = 0, p = 0;
    if (!count(f) || !count(p)) return "Draco connectivity header truncated";
    faces = f;
    vertices = p;
    return "";
  }
  if (method == 1) {  // edgebreaker: traversal type, [new vertices], vertices, faces, attribute data,
                      // symbols, split symbols
    uint32_t traversal = 0, added = 0, encoded = 0, f = 0, data = 0, symbols = 0, splits = 0;
    if (!r.u8(traversal) || (!varints && !r.u32(added)) || !count(encoded) || !count(f) || !r.u8(data) ||
        !count(symbols) || !count(splits))
      return "Draco connectivity header truncated";
    faces = std::max<uint64_t>(f, symbols);
    vertices = uint64_t(encoded) + splits + added;
    return "";
  }
  return "unknown Draco encoder method " + std::to_string(method);
}

}  // namespace

std::string dracoHeaderProblem(std::string_view bitstream, DracoLimits const& limits) {
  if (bitstream.substr(0, 5) != "DRACO") return "not a Draco bitstream (no DRACO header)";
  HeaderReader r(bitstream.substr(5));
  uint32_t major = 0, minor = 0, type = 0, method = 0, flags = 0;
  if (!r.u8(major) || !r.u8(minor) || !r.u8(type) || !r.u8(method) || !r.u16(flags)) return "Draco header truncated";
  if (type != 1) return "the Draco bitstream is not a triangular mesh (encoder type " + std::to_string(type) + ")";
  uint32_t const version = (major << 8) | minor;
  // The counts as read with and without the metadata section: whether a decoder reads metadata may
  // depend on the bitstream version, so every reading that parses is held to the limits.
  std::vector<HeaderReader> readings{r};
  if (flags & 0x8000) {  // metadata: per-attribute elements, then the file's
    HeaderReader m = r;
    uint32_t attributes = 0, id = 0;
    bool ok = m.varint(attributes);
    for (uint32_t i = 0; ok && i < attributes; ++i) ok = m.varint(id) && m.metadataElement(0);
    if (ok && m.metadataElement(0)) readings.push_back(m);
  }
  std::string last;
  bool any = false;
  for (HeaderReader const& reading : readings) {
    uint64_t faces = 0, vertices = 0;
    std::string const why = connectivityCounts(reading, version, method, faces, vertices);
    if (!why.empty()) {
      last = why;
      continue;
    }
    any = true;
    if (faces > limits.faces)
      return "the Draco header declares " + std::to_string(faces) + " triangles, more than the " +
             std::to_string(limits.faces) + " of the primitive's accessors";
    // Edgebreaker's corner table counts split vertices too, so vertices may exceed the final points:
    // by at most three per triangle.
    if (vertices > limits.points + 3 * limits.faces)
      return "the Draco header declares " + std::to_string(vertices) + " vertices, more than the " +
             std::to_string(limits.points) + " of the primitive's accessors (and three per triangle)";
  }
  return any ? "" : last;
}

bool decodeDraco(std::string_view bitstream, std::vector<DracoRequest> const& requests, DracoLimits const& limits,
                 DracoDecoded& out, std::string& why) {
  why = dracoHeaderProblem(bitstream, limits);
  if (!why.empty()) return false;
  draco::DecoderBuffer buffer;
  buffer.Init(bitstream.data(), bitstream.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) {
    why = "Draco: " + decoded.status().error_msg_string();
    return false;
  }
  draco::Mesh const& mesh = *decoded.value();
  out.points = mesh.num_points();
  out.indices.clear();
  out.indices.reserve(size_t(mesh.num_faces()) * 3);
  for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t const p = mesh.face(f)[k].value();
      if (p >= out.points) {
        why = "face " + std::to_string(f.value()) + " names point " + std::to_string(p) + " of " +
              std::to_string(out.points);
        return false;
      }
      out.indices.push_back(p);
    }
  out.attributes.assign(requests.size(), {});
  for (size_t r = 0; r < requests.size(); ++r) {
    DracoRequest const& q = requests[r];
    draco::PointAttribute const* a = mesh.GetAttributeByUniqueId(q.id);
    if (!a) {
      why = "no attribute of Draco id " + std::to_string(q.id);
      return false;
    }
    size_t const mapped = a->is_mapping_identity() ? size_t(out.points) : a->indices_map_size();
    if (mapped < out.points) {
      why = "attribute of Draco id " + std::to_string(q.id) + " maps " + std::to_string(mapped) + " of " +
            std::to_string(out.points) + " points";
      return false;
    }
    std::vector<unsigned char>& values = out.attributes[r];
    values.reserve(size_t(out.points) * size_t(q.components) * 4);
    for (uint32_t p = 0; p < out.points; ++p) {
      draco::AttributeValueIndex const v = a->mapped_index(draco::PointIndex(p));
      if (v.value() >= a->size() ||
          !appendValueOfType(*a, v, q.component_type, q.components, values)) {
        why = "attribute of Draco id " + std::to_string(q.id) + ": the value of point " + std::to_string(p) +
              " cannot be read as component type " + std::to_string(q.component_type);
        return false;
      }
    }
  }
  return true;
}

Status readDracoPrimitives(json& root, Errors const& e, std::vector<DracoPrimitive>& out) {
  if (!root.contains("meshes")) return Status::ok();
  size_t const nv = arrayOrEmpty(root, "bufferViews").size();
  json& meshes = root["meshes"];
  for (size_t m = 0; m < meshes.size(); ++m) {
    json& prims = meshes[m]["primitives"];
    for (size_t p = 0; p < prims.size(); ++p) {
      json& prim = prims[p];
      auto ext = prim.find("extensions");
      if (ext == prim.end() || !ext->is_object() || !ext->contains(kExt)) continue;
      int const mode = prim.value("mode", 4);
      if (mode < 4) continue;  // points and lines are not read
      std::string const where = primitiveContext(int(m), int(p)) + ": " + kExt;
      json const& d = (*ext)[kExt];
      if (!d.is_object()) return e.invalid(where + " is not an object");
      if (Status s = checkInt(d, "bufferView", where, e, true); !s) return s;
      DracoPrimitive dp;
      dp.mesh = int(m);
      dp.primitive = int(p);
      dp.view = d["bufferView"].get<int>();
      if (size_t(dp.view) >= nv)
        return e.invalid(where + ": missing bufferView " + std::to_string(dp.view) + " (the file has " +
                         std::to_string(nv) + ")");
      auto ids = d.find("attributes");
      if (ids == d.end() || !ids->is_object()) return e.invalid(where + ": 'attributes' object missing");
      json const& attributes = prim["attributes"];
      for (auto it = ids->begin(); it != ids->end(); ++it) {
        if (Status s = checkInt(*ids, it.key().c_str(), where + " attributes", e, true); !s) return s;
        if (!attributes.contains(it.key()))
          return e.invalid(where + ": attribute " + it.key() + " is not one of the primitive's");
        dp.ids[it.key()] = it->get<uint32_t>();
      }
      if (auto ix = prim.find("indices"); ix != prim.end()) {
        dp.indices = ix->get<int>();  // prevalidateJson: an accessor index
        prim.erase("indices");
      }
      out.push_back(std::move(dp));
    }
  }
  return Status::ok();
}

Status decodeDracoPrimitives(std::vector<DracoPrimitive> const& prims, GltfLoadOptions const& o,
                             tinygltf::Model& model, Errors const& e) {
  for (DracoPrimitive const& dp : prims) {
    tinygltf::Primitive& prim = model.meshes[size_t(dp.mesh)].primitives[size_t(dp.primitive)];
    std::string const where =
        primitiveContext(dp.mesh, dp.primitive) + ": " + kExt + " bufferView " + std::to_string(dp.view);
    // The declared counts, against the limits, before Draco allocates anything.
    std::vector<std::pair<std::string, int>> wanted;  // attribute name -> accessor
    for (auto const& [name, id] : dp.ids) {
      int const acc = prim.attributes.at(name);
      if (acc < 0 || size_t(acc) >= model.accessors.size()) continue;  // the reader names it
      if (model.accessors[size_t(acc)].count > size_t(std::max(o.max_vertices, 0)))
        return e.exhausted(where + ": " + name + " accessor " + std::to_string(acc) + " declares " +
                           std::to_string(model.accessors[size_t(acc)].count) + " vertices, more than max_vertices " +
                           std::to_string(o.max_vertices));
      wanted.emplace_back(name, acc);
    }
    if (dp.indices >= 0 && size_t(dp.indices) < model.accessors.size() &&
        model.accessors[size_t(dp.indices)].count / 3 > size_t(std::max(o.max_faces, 0)))
      return e.exhausted(where + ": indices accessor " + std::to_string(dp.indices) + " declares " +
                         std::to_string(model.accessors[size_t(dp.indices)].count / 3) +
                         " triangles, more than max_faces " + std::to_string(o.max_faces));
    tinygltf::BufferView const& view = model.bufferViews[size_t(dp.view)];
    if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size() ||
        uint64_t(view.byteOffset) + view.byteLength > model.buffers[size_t(view.buffer)].data.size())
      return e.invalid(where + ": the bitstream is outside its buffer " + std::to_string(view.buffer));
    std::vector<DracoRequest> requests;
    for (auto const& [name, acc] : wanted) {
      tinygltf::Accessor const& a = model.accessors[size_t(acc)];
      requests.push_back({dp.ids.at(name), a.componentType, numComponents(a.type)});
      if (requests.back().components == 0 || componentSize(a.componentType) == 0)
        return e.invalid(where + ": " + name + " accessor " + std::to_string(acc) + ": type " +
                         typeName(a.type) + " / component type " + std::to_string(a.componentType) +
                         " cannot hold decoded values");
    }
    auto const& bytes = model.buffers[size_t(view.buffer)].data;
    std::string_view const bitstream(reinterpret_cast<char const*>(bytes.data()) + view.byteOffset, view.byteLength);
    // What the accessors declare bounds what the bitstream may (Draco decodes to exactly that).
    DracoLimits limits{uint64_t(std::max(o.max_faces, 0)), uint64_t(std::max(o.max_vertices, 0))};
    if (dp.indices >= 0 && size_t(dp.indices) < model.accessors.size())
      limits.faces = model.accessors[size_t(dp.indices)].count / 3;
    if (!wanted.empty()) {
      limits.points = 0;
      for (auto const& [name, acc] : wanted) limits.points = std::max<uint64_t>(limits.points, model.accessors[size_t(acc)].count);
    }
    DracoDecoded decoded;
    std::string why;
    if (!decodeDraco(bitstream, requests, limits, decoded, why)) return e.invalid(where + ": " + why);
    for (size_t r = 0; r < wanted.size(); ++r) {
      auto const& [name, acc] = wanted[r];
      tinygltf::Accessor const like = model.accessors[size_t(acc)];
      if (like.count != decoded.points)
        return e.invalid(where + ": decoded " + std::to_string(decoded.points) + " points, but " + name +
                         " accessor " + std::to_string(acc) + " has count " + std::to_string(like.count));
      prim.attributes[name] = addAccessor(model, std::move(decoded.attributes[r]), like);
    }
    if (dp.indices >= 0 && size_t(dp.indices) < model.accessors.size() &&
        model.accessors[size_t(dp.indices)].count != decoded.indices.size())
      return e.invalid(where + ": decoded " + std::to_string(decoded.indices.size() / 3) + " triangles, but indices accessor " +
                       std::to_string(dp.indices) + " has count " +
                       std::to_string(model.accessors[size_t(dp.indices)].count));
    tinygltf::Accessor indices;
    indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    indices.type = TINYGLTF_TYPE_SCALAR;
    indices.count = decoded.indices.size();
    std::vector<unsigned char> raw(decoded.indices.size() * 4);
    std::memcpy(raw.data(), decoded.indices.data(), raw.size());
    prim.indices = addAccessor(model, std::move(raw), indices);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
  }
  return Status::ok();
}

}  // namespace sigparam::gltf
