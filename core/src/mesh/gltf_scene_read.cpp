#include "gltf_scene_read.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "gltf_json_checks.h"

namespace sigparam::gltf {
namespace {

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

}  // namespace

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

std::string extrasOf(json const& obj) {
  auto it = obj.find("extras");
  if (it == obj.end()) return "";
  return it->dump(-1, ' ', false, json::error_handler_t::replace);
}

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

}  // namespace sigparam::gltf
