// writeGlbWithScene: a result written back into the node hierarchy of its input (gltf_io.h).
#include <Eigen/Geometry>
#include <cmath>
#include <unordered_map>

#include "glb_writer.h"

namespace sigparam {
namespace {

using gltf::json;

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
  auto const tangent = out.attributes.find("TANGENT");
  auto const normal = out.attributes.find("NORMAL");
  if (tangent != out.attributes.end() && tangent->second.cols() == 4 && normal != out.attributes.end()) {
    // loadGltf mapped tangents by a; back by its inverse, kept orthogonal to the normal and unit;
    // w is kept (docs/FORMAT.md §7.1).
    for (Eigen::Index v = 0; v < nv; ++v) {
      Eigen::Vector3d const n = normal->second.row(v).transpose();
      Eigen::Vector3d t = a_inv * tangent->second.row(v).head<3>().transpose();
      t -= n * n.dot(t);
      double const len = t.norm();
      if (len > 0 && std::isfinite(len)) tangent->second.row(v).head<3>() = (t / len).transpose();
    }
  }
  return out;
}

// Sets obj["extras"] to the parsed extras_json when there is one (sceneProblem has checked that
// every one parses).
void putExtras(json& obj, std::string const& extras_json) {
  if (!extras_json.empty()) obj["extras"] = json::parse(extras_json);
}

}  // namespace

Result<std::string> writeGlbWithScene(Mesh const& mesh, LoadedMesh const& source,
                                      GltfWriteOptions const& options, std::string* fallback) {
  json extras;
  if (Status s = gltf::checkWrite(mesh, options, extras); !s) return s;
  std::string const why = sceneProblem(mesh, source);
  if (fallback) *fallback = why;
  if (!why.empty()) {
    // One primitive: the input's material when all its primitives had the same one.
    int material = source.primitives.empty() ? -1 : source.primitives[0].material;
    bool differ = false;
    for (GltfPrimitiveSource const& p : source.primitives) differ |= p.material != material;
    if (differ && !options.material_textures.empty())
      return invalidArgument("writeGlb: one atlas per material needs the input's node hierarchy, and it cannot be "
                             "written (" + why + ")");
    if (differ) {
      material = -1;
      if (fallback && !options.input_materials.empty())
        *fallback += "; its primitives' different materials became one default material";
    }
    return gltf::writeSingleNode(mesh, extras, options, material);
  }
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

  gltf::GlbBuilder builder;
  json meshes = json::array();
  std::vector<int> uses(scene.meshes.size(), 0);  // output meshes made of each input mesh so far
  for (auto const& instances : mesh_instances) {
    GltfPrimitiveSource const& first = source.primitives[size_t(instances[0])];
    json primitives = json::array();
    for (int p : instances) {
      Mesh const local = primitiveInNodeFrame(mesh, faces[size_t(p)], source.primitives[size_t(p)].world);
      Result<json> primitive = builder.addPrimitive(local);
      if (!primitive) return primitive.status();
      if (int const material = source.primitives[size_t(p)].material; material >= 0) (*primitive)["material"] = material;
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
