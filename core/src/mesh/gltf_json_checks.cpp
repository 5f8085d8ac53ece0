#include "gltf_json_checks.h"

namespace sigparam::gltf {
namespace {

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

}  // namespace

Status checkInt(json const& obj, char const* key, std::string const& where, Errors const& e,
                bool required, int64_t lo, int64_t hi) {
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

bool isMeshoptFallback(json const& buffer) {
  auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  auto m = ext->find("EXT_meshopt_compression");
  if (m == ext->end() || !m->is_object()) return false;
  auto f = m->find("fallback");
  return f != m->end() && f->is_boolean() && f->get<bool>();
}

json const& arrayOrEmpty(json const& root, char const* key) {
  static json const empty = json::array();
  auto it = root.find(key);
  return (it != root.end() && it->is_array()) ? *it : empty;
}

Status prevalidateJson(GltfDocument const& doc, Errors const& e) {
  json const& root = doc.root;
  bool const is_glb = doc.is_glb;
  GlbParts const& glb = doc.glb;
  for (char const* key : {"accessors", "bufferViews", "buffers", "meshes", "nodes", "scenes",
                          "images", "materials", "textures", "samplers"})
    if (Status s = checkObjectArray(root, key, e); !s) return s;
  if (auto it = root.find("asset"); it == root.end() || !it->is_object())
    return e.invalid("'asset' object missing (not a glTF 2.0 file)");
  // KHR_meshopt_compression is meshoptimizer's newer codec, which the 0.18 decoders cannot read
  // (EXT_meshopt_compression they do).
  std::string const newer_meshopt = "KHR_meshopt_compression";
  std::string const why_newer = " (meshoptimizer's newer codec: this build decodes EXT_meshopt_compression "
                                "only, with meshoptimizer 0.18)";
  for (auto const& ext : arrayOrEmpty(root, "extensionsRequired"))
    if (ext.is_string() && ext.get<std::string>() == newer_meshopt)
      return e.invalid("requires unsupported extension " + newer_meshopt + why_newer);
  if (Status s = checkInt(root, "scene", "root", e, false); !s) return s;

  json const& buffers = arrayOrEmpty(root, "buffers");
  for (size_t i = 0; i < buffers.size(); ++i) {
    json const& b = buffers[i];
    std::string const where = "buffer " + std::to_string(i);
    if (Status s = checkInt(b, "byteLength", where, e, true, 1, std::numeric_limits<uint32_t>::max());
        !s)
      return s;
    auto uri = b.find("uri");
    if (uri != b.end() && !uri->is_string()) return e.invalid(where + ": 'uri' is not a string");
    if (isMeshoptFallback(b)) {
      // No data needed: the views over it are decoded (a uri there is never read).
    } else if (uri != b.end()) {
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
    if (auto ext = v.find("extensions"); ext != v.end() && ext->is_object() && ext->contains(newer_meshopt))
      return e.invalid(where + ": " + newer_meshopt + " is not supported" + why_newer);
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

}  // namespace sigparam::gltf
