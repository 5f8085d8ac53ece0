#include "gltf_accessors.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace sigparam::gltf {
namespace {

// The little-endian value of type T at p (glTF buffers are little-endian, as is every target).
template <typename T>
T loadAs(unsigned char const* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

}  // namespace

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

// TEXCOORD_1, TEXCOORD_2, ...: the further UV sets a material's textureInfo may name (texCoord).
bool isFurtherTexcoord(std::string const& name) {
  if (name.size() < 10 || name.compare(0, 9, "TEXCOORD_") != 0 || name == "TEXCOORD_0") return false;
  return name.size() <= 11 && std::all_of(name.begin() + 9, name.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
         name[9] != '0';
}

bool isKeptAttribute(std::string const& name) {
  return name == "POSITION" || name == "NORMAL" || name == "TANGENT" || name == "COLOR_0" || name == "TEXCOORD_0" ||
         isFurtherTexcoord(name) || (!name.empty() && name[0] == '_');
}

AccessorSpec specFor(std::string const& name, bool quantized) {
  using T = std::vector<int>;
  AccessorSpec spec;
  if (name == "POSITION") {
    spec = {"POSITION", T{TINYGLTF_TYPE_VEC3}, true, false, false, false};
    spec.allow_small_ints = quantized;
    spec.quantizable = true;
  } else if (name == "NORMAL") {
    spec = {"NORMAL", T{TINYGLTF_TYPE_VEC3}, true, false, false, false};
    spec.allow_snorm = quantized;
    spec.quantizable = true;
  } else if (name == "TANGENT") {
    spec = {"TANGENT", T{TINYGLTF_TYPE_VEC4}, true, false, false, false};
    spec.allow_snorm = quantized;
    spec.quantizable = true;
  } else if (name == "TEXCOORD_0" || isFurtherTexcoord(name)) {
    spec = {name == "TEXCOORD_0" ? "TEXCOORD_0" : "TEXCOORD_n", T{TINYGLTF_TYPE_VEC2}, true, true, false, false};
    spec.allow_small_ints = quantized;
    spec.quantizable = true;
  } else if (name == "COLOR_0") {
    spec = {"COLOR_0", T{TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, true, true, false, false};
  } else {
    spec = {"attribute", T{TINYGLTF_TYPE_SCALAR, TINYGLTF_TYPE_VEC2, TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4},
            true, true, true, false};
  }
  return spec;
}

AccessorSpec indicesSpec() { return {"indices", {TINYGLTF_TYPE_SCALAR}, false, false, false, true}; }

Status AccessorReader::checkBufferViews() const {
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

Status AccessorReader::check(int index, AccessorSpec const& spec, std::string const& ctx, int* ncomp,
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
  else if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) ok = false;
  else if (spec.allow_small_ints) ok = true;
  else if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE || ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
    ok = spec.allow_norm_u8_u16 && a.normalized;
  else  // signed byte / short
    ok = spec.allow_snorm && a.normalized;
  if (!ok)
    return e_.invalid(where + ": component type " + std::to_string(ct) +
                      (a.normalized ? " (normalized)" : "") + " not allowed for " + spec.role +
                      (spec.quantizable && !spec.allow_small_ints && !spec.allow_snorm &&
                               ct != TINYGLTF_COMPONENT_TYPE_FLOAT && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT
                           ? " (without KHR_mesh_quantization)"
                           : ""));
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

void AccessorReader::read(int index, std::vector<double>& out) const {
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

unsigned char const* AccessorReader::viewData(int view) const {
  auto const& v = m_.bufferViews[size_t(view)];
  return m_.buffers[size_t(v.buffer)].data.data() + v.byteOffset;
}

}  // namespace sigparam::gltf
