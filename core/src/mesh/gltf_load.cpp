// loadGltf: a .gltf or .glb in memory to one surface (gltf_io.h, docs/FORMAT.md §1).
//
// Reading is defensive in layers:
//  1. the GLB container (header, chunk lengths) is checked and the JSON parsed with nlohmann
//     (gltf_document), tinygltf never sees a bad container;
//  2. the JSON is checked (gltf_json_checks): the integer fields tinygltf stores in int/size_t,
//     buffer byteLength; the buffers' bytes are resolved (gltf_resources: the BIN chunk, data:
//     URIs, files confined to base_dir by gltf_uri);
//  3. tinygltf parses the checked document without its buffers and images (it reads no file and
//     decodes no image);
//  4. every buffer view / accessor / index is checked against the loaded buffer sizes before a byte
//     is read (gltf_accessors); the node hierarchy gives each mesh instance its world matrix
//     (gltf_scene_read).
// The surface is validated (validateMesh) but not repaired: loadMeshBytes (mesh_io.h) repairs every
// format in one place.
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "gltf_accessors.h"
#include "gltf_document.h"
#include "gltf_draco.h"
#include "gltf_errors.h"
#include "gltf_json_checks.h"
#include "gltf_meshopt.h"
#include "gltf_quantization.h"
#include "gltf_resources.h"
#include "gltf_scene_read.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam {
namespace {

using gltf::Errors;
using gltf::json;

// The checked document: its JSON (without buffers and images), the images' JSON, and tinygltf's
// model with the buffers loaded.
struct Document {
  gltf::GltfDocument file;
  json images = json::array();
  tinygltf::Model model;
  bool quantized = false;  // KHR_mesh_quantization
};

// Layers 1–3 of the file comment.
Status parseDocument(std::string_view bytes, Errors const& e, GltfLoadOptions const& options,
                     LoadedMesh& out, Document& doc) {
  if (Status s = gltf::readGltfDocument(bytes, e, out.warnings, doc.file); !s) return s;
  if (Status s = gltf::prevalidateJson(doc.file, e); !s) return s;
  json& root = doc.file.root;
  std::vector<gltf::MeshoptView> meshopt;
  if (Status s = gltf::readMeshoptViews(root, options, e, meshopt); !s) return s;
  std::vector<gltf::DracoPrimitive> draco;
  if (Status s = gltf::readDracoPrimitives(root, e, draco); !s) return s;
  doc.quantized = gltf::usesMeshQuantization(root);
  std::vector<tinygltf::Buffer> buffers;
  if (Status s = gltf::loadBuffers(doc.file, options, e, buffers); !s) return s;

  // Metadata, materials and images from the checked JSON; neither images nor buffers reach tinygltf.
  if (auto a = root.find("asset"); a != root.end()) {
    out.asset_extras_json = gltf::extrasOf(*a);
    if (auto g = a->find("generator"); g != a->end() && g->is_string())
      out.generator = g->get<std::string>();
  }
  for (auto [key, dst] : {std::pair{"materials", &out.materials.materials_json},
                          std::pair{"textures", &out.materials.textures_json},
                          std::pair{"samplers", &out.materials.samplers_json}})
    if (auto it = root.find(key); it != root.end()) *dst = it->dump(-1, ' ', false, json::error_handler_t::replace);
  if (auto it = root.find("images"); it != root.end()) {
    doc.images = std::move(*it);
    root.erase("images");
  }
  root.erase("buffers");

  tinygltf::TinyGLTF loader;
  gltf::disableTinyGltfIo(loader);
  std::string const text = root.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string err, warn;
  bool ok = false;
  try {
    ok = loader.LoadASCIIFromString(&doc.model, &err, &warn, text.data(),
                                    static_cast<unsigned int>(text.size()), "");
  } catch (std::exception const& ex) {
    return e.invalid(std::string("glTF parse error: ") + gltf::shorten(ex.what()));
  }
  if (!ok) return e.invalid("glTF parse error: " + gltf::shorten(err.empty() ? warn : err));
  if (!warn.empty()) out.warnings.push_back("tinygltf: " + gltf::shorten(warn));
  doc.model.buffers = std::move(buffers);
  // Compressed data into plain buffers, before any accessor is read.
  if (Status s = gltf::decodeMeshoptViews(meshopt, root, doc.model, e); !s) return s;
  return gltf::decodeDracoPrimitives(draco, options, doc.model, e);
}

int modeOf(tinygltf::Primitive const& p) { return p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode; }

size_t triangleCount(int mode, size_t n) {
  if (mode == TINYGLTF_MODE_TRIANGLES) return n / 3;
  return n >= 3 ? n - 2 : 0;
}

// The attributes kept (name -> column count): those every distinct triangle primitive has, of one
// width (COLOR_0: the widest), with warnings for the others. Checks each accessor's type.
Status planAttributes(tinygltf::Model const& model, bool quantized, gltf::AccessorReader const& reader,
                      Errors const& e, std::vector<std::string>& warnings, std::map<std::string, int>& kept) {
  std::set<std::string> ignored_attrs;
  std::set<std::string> malformed_sets;  // further TEXCOORD_n sets glTF does not allow: left out
  std::map<std::string, int> attr_count;
  std::map<std::string, std::set<int>> attr_widths;
  int triangle_prims = 0;
  for (size_t mi = 0; mi < model.meshes.size(); ++mi) {
    auto const& mesh = model.meshes[mi];
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      auto const& p = mesh.primitives[pi];
      if (modeOf(p) < TINYGLTF_MODE_TRIANGLES) continue;
      ++triangle_prims;
      std::string const ctx = gltf::primitiveContext(int(mi), int(pi));
      for (auto const& [an, ai] : p.attributes) {
        if (!gltf::isKeptAttribute(an)) {
          ignored_attrs.insert(an);
          continue;
        }
        int nc = 0;
        size_t cnt = 0;
        Status checked = reader.check(ai, gltf::specFor(an, quantized), ctx, &nc, &cnt);
        if (checked && gltf::isFurtherTexcoord(an)) {
          // Everything readContribution would refuse, checked here where the set can still be left out.
          auto const pos = p.attributes.find("POSITION");
          if (pos != p.attributes.end() && pos->second >= 0 && size_t(pos->second) < model.accessors.size() &&
              model.accessors[size_t(pos->second)].count != cnt) {
            checked = e.invalid(ctx + ": " + an + " accessor " + std::to_string(ai) + ": count " + std::to_string(cnt) +
                                " differs from the POSITION count");
          } else {
            std::vector<double> values;
            reader.read(ai, values);
            if (!std::all_of(values.begin(), values.end(), [](double x) { return std::isfinite(x); }))
              checked = e.invalid(ctx + ": " + an + " accessor " + std::to_string(ai) + ": non-finite value (NaN/Inf)");
          }
        }
        if (!checked && gltf::isFurtherTexcoord(an)) {
          // A further UV set only matters to a texture that samples it: one that glTF does not allow
          // (or that cannot be read) is left out, with a warning, not the whole file.
          if (malformed_sets.insert(an).second)
            warnings.push_back("attribute " + an + " ignored: " + checked.message());
          continue;
        }
        if (!checked) return checked;
        ++attr_count[an];
        attr_widths[an].insert(nc);
      }
      if (!p.attributes.count("POSITION")) return e.invalid(ctx + ": POSITION attribute missing");
    }
  }
  for (auto const& [an, cnt] : attr_count) {
    if (an == "POSITION" || malformed_sets.count(an)) continue;
    if (cnt != triangle_prims) {
      warnings.push_back("attribute " + an + " ignored: present on " + std::to_string(cnt) + " of " +
                         std::to_string(triangle_prims) + " triangle primitives");
      continue;
    }
    auto const& w = attr_widths[an];
    if (an == "COLOR_0") {
      kept[an] = *w.rbegin();
    } else if (w.size() != 1) {
      warnings.push_back("attribute " + an + " ignored: its type differs between primitives");
    } else {
      kept[an] = *w.begin();
    }
  }
  if (!ignored_attrs.empty()) {
    std::string list;
    for (auto const& a : ignored_attrs) list += (list.empty() ? "" : ", ") + a;
    warnings.push_back("attributes not kept: " + list);
  }
  return Status::ok();
}

// One triangle primitive of one mesh instance, and the vertices and faces it adds.
struct Contribution {
  int instance;
  int mesh;
  int primitive;
  size_t vertices;
  size_t faces;
};

// The contributions of every triangle primitive of every instance, counted against the limits
// before anything is read.
Status planContributions(tinygltf::Model const& model, bool quantized, std::vector<gltf::Instance> const& instances,
                         gltf::AccessorReader const& reader, Errors const& e,
                         GltfLoadOptions const& options, std::vector<std::string>& warnings,
                         std::vector<Contribution>& contribs, size_t& total_v, size_t& total_f) {
  int ignored_prims = 0;
  total_v = total_f = 0;
  for (int ii = 0; ii < static_cast<int>(instances.size()); ++ii) {
    int const mi = instances[size_t(ii)].mesh;
    auto const& mesh = model.meshes[size_t(mi)];
    for (int pi = 0; pi < static_cast<int>(mesh.primitives.size()); ++pi) {
      auto const& p = mesh.primitives[size_t(pi)];
      int const mode = modeOf(p);
      if (mode < TINYGLTF_MODE_TRIANGLES) {
        ++ignored_prims;
        continue;
      }
      std::string const ctx = gltf::primitiveContext(mi, pi);
      int nc = 0;
      size_t nv = 0, ni = 0;
      if (Status s = reader.check(p.attributes.at("POSITION"), gltf::specFor("POSITION", quantized), ctx, &nc, &nv);
          !s)
        return s;
      if (p.indices >= 0) {
        if (Status s = reader.check(p.indices, gltf::indicesSpec(), ctx, &nc, &ni); !s) return s;
      } else {
        ni = nv;
      }
      if (mode == TINYGLTF_MODE_TRIANGLES && ni % 3 != 0)
        warnings.push_back(ctx + ": " + std::to_string(ni) +
                           " indices is not a multiple of 3; the last ones are ignored");
      size_t const nf = triangleCount(mode, ni);
      total_v += nv;
      total_f += nf;
      if (total_f > size_t(std::max(options.max_faces, 0)))
        return e.exhausted("more than " + std::to_string(options.max_faces) + " triangles (max_faces)");
      if (total_v > size_t(std::max(options.max_vertices, 0)))
        return e.exhausted("more than " + std::to_string(options.max_vertices) +
                           " vertices (max_vertices)");
      if (contribs.size() >= size_t(std::max(options.max_faces, 1)))
        return e.exhausted("more primitive instances than max_faces");
      contribs.push_back({ii, mi, pi, nv, nf});
    }
  }
  if (ignored_prims > 0)
    warnings.push_back(std::to_string(ignored_prims) + " point/line primitives ignored");
  if (total_f == 0)
    return e.invalid(std::string("no triangles: ") +
                     (contribs.empty() ? "the file has no triangle primitive"
                                       : "its triangle primitives have fewer than 3 indices") +
                     (ignored_prims ? " (" + std::to_string(ignored_prims) + " point/line primitives ignored)"
                                    : std::string()));
  return Status::ok();
}

// Reads contribution `ci` (from `src`) into M at vertex offset voff and face offset foff: positions
// in world coordinates, kept attributes (NORMAL by the inverse transpose, TANGENT's xyz by the
// linear part, TEXCOORD_0 by
// src.texcoord_transform), faces (strips and fans turned into triangles, winding flipped under a
// mirroring transform).
Status readContribution(tinygltf::Model const& model, bool quantized, gltf::AccessorReader const& reader,
                        Errors const& e, Contribution const& c, int ci, gltf::Instance const& inst,
                        GltfPrimitiveSource const& src, std::map<std::string, int> const& kept, size_t voff,
                        size_t foff, Mesh& M) {
  auto const& p = model.meshes[size_t(c.mesh)].primitives[size_t(c.primitive)];
  int const mode = modeOf(p);
  std::string const ctx = gltf::primitiveContext(c.mesh, c.primitive);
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

  std::vector<double> buf;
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
        return e.invalid(ctx + ": node " + std::to_string(inst.node) + ": vertex " + std::to_string(v) +
                         " is not finite after the node transform");
    }
    M.V.row(Eigen::Index(voff + v)) = x.transpose();
  }
  for (auto const& [an, nc] : kept) {
    int const acc = p.attributes.at(an);
    int anc = 0;
    size_t cnt = 0;
    if (Status s = reader.check(acc, gltf::specFor(an, quantized), ctx, &anc, &cnt); !s) return s;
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
      Eigen::Matrix3d const& t = src.texcoord_transform;
      for (size_t v = 0; v < cnt; ++v) {
        double const u = buf[2 * v], w = buf[2 * v + 1];
        M.UV.row(Eigen::Index(voff + v)) << t(0, 0) * u + t(0, 1) * w + t(0, 2), t(1, 0) * u + t(1, 1) * w + t(1, 2);
      }
      continue;
    }
    Eigen::MatrixXd& dst = M.attributes[an];
    for (size_t v = 0; v < cnt; ++v) {
      for (int k = 0; k < nc; ++k)
        dst(Eigen::Index(voff + v), k) = k < anc ? buf[v * anc + k] : 1.0;  // COLOR_0 alpha
      if (an == "TANGENT" && !identity) {
        Eigen::Vector3d t = A * Eigen::Vector3d(dst.row(Eigen::Index(voff + v)).head<3>().transpose());
        double const len = t.norm();
        if (len > 0 && std::isfinite(len)) t /= len;
        else t.setZero();
        dst.row(Eigen::Index(voff + v)).head<3>() = t.transpose();
      }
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
  std::vector<double> ibuf;
  if (p.indices >= 0) {
    reader.read(p.indices, ibuf);
    for (size_t k = 0; k < ibuf.size(); ++k)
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
    M.face_primitive[foff + f] = ci;
  }
  return Status::ok();
}

}  // namespace

Result<LoadedMesh> loadGltf(std::string_view bytes, std::string_view name,
                            GltfLoadOptions const& options) {
  Errors const e(name.empty() ? std::string_view("gltf") : name);
  LoadedMesh out;
  Document doc;
  if (Status s = parseDocument(bytes, e, options, out, doc); !s) return s;
  tinygltf::Model const& model = doc.model;
  gltf::AccessorReader reader(model, e);
  if (Status s = reader.checkBufferViews(); !s) return s;
  if (Status s = gltf::loadImages(doc.images, model, options, e, out); !s) return s;

  // ---- plan: instances, triangle primitives, attributes, limits (no data read yet)
  std::vector<gltf::Instance> instances;
  if (options.apply_node_transforms && !model.nodes.empty()) {
    if (Status s = gltf::collectInstances(model, e, out.warnings, instances); !s) return s;
    bool const from_nodes = std::all_of(instances.begin(), instances.end(),
                                        [](gltf::Instance const& i) { return i.node >= 0; });
    if (from_nodes) {
      if (std::string const why = gltf::readSceneInfo(doc.file.root, out.scene); !why.empty()) {
        out.scene = GltfSceneInfo{};
        out.warnings.push_back("node hierarchy not kept for writing: " + why);
      }
    }
  } else {
    for (int i = 0; i < static_cast<int>(model.meshes.size()); ++i)
      instances.push_back({i, -1, Eigen::Matrix4d::Identity()});
  }
  std::map<std::string, int> kept;  // attribute -> column count
  if (Status s = planAttributes(model, doc.quantized, reader, e, out.warnings, kept); !s) return s;
  std::vector<Contribution> contribs;
  size_t total_v = 0, total_f = 0;
  if (Status s = planContributions(model, doc.quantized, instances, reader, e, options, out.warnings, contribs,
                                   total_v, total_f);
      !s)
    return s;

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
  for (size_t ci = 0; ci < contribs.size(); ++ci) {
    Contribution const& c = contribs[ci];
    gltf::Instance const& inst = instances[size_t(c.instance)];
    auto const& p = model.meshes[size_t(c.mesh)].primitives[size_t(c.primitive)];
    GltfPrimitiveSource src;
    src.mesh = c.mesh;
    src.primitive = c.primitive;
    src.node = inst.node;
    src.material = p.material;
    src.mode = modeOf(p);
    src.world = inst.world;
    if (doc.quantized && kept.count("TEXCOORD_0") &&
        model.accessors[size_t(p.attributes.at("TEXCOORD_0"))].componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
      if (Status s = gltf::texcoordDequantization(doc.file.root, p.material, gltf::primitiveContext(c.mesh, c.primitive),
                                                  e, out.warnings, src.texcoord_transform);
          !s)
        return s;
    out.primitives.push_back(src);
    if (Status s = readContribution(model, doc.quantized, reader, e, c, static_cast<int>(ci), inst, src, kept, voff,
                                    foff, M);
        !s)
      return s;
    voff += c.vertices;
    foff += c.faces;
  }
  if (std::any_of(instances.begin(), instances.end(), [](gltf::Instance const& i) {
        return i.world.topLeftCorner<3, 3>().determinant() < 0;
      }))
    out.warnings.push_back("node transforms with negative determinant: triangle winding flipped");
  if (Status s = validateMesh(M, e.name()); !s) return s;
  return out;
}

}  // namespace sigparam
