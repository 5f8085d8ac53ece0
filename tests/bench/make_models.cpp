// sigparam_bench_models: makes the larger meshes of the scaling benchmark (docs/BENCHMARKS.md) from
// the bundled models, reproducibly and offline.
//
//   sigparam_bench_models loop IN.glb OUT.glb LEVELS
//
// reads IN (any format sigparam loads), applies LEVELS iterations of Loop subdivision (CGAL's
// Subdivision_method_3::Loop_subdivision, with its boundary rule), and writes OUT as a GLB with float32
// POSITION, the angle-weighted unit NORMAL of docs/FORMAT.md §5 and uint32 indices: the same recipe
// as the bundled high-resolution models.
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/subdivision_method_3.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/normals.h"
#include "sigparam/mesh/topology.h"

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

int usage() {
  std::fprintf(stderr, "usage: sigparam_bench_models loop IN OUT.glb LEVELS\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 || std::string(argv[1]) != "loop") return usage();
  int const levels = std::atoi(argv[4]);
  if (levels < 0 || levels > 6) return usage();
  sigparam::MeshLoadOptions lo;
  lo.gltf.max_faces = 50'000'000;
  auto in = sigparam::loadMeshFile(argv[2], lo);
  if (!in.isOk()) {
    std::fprintf(stderr, "%s: %s\n", argv[2], in.status().toString().c_str());
    return 1;
  }
  sigparam::Mesh const& m = in->mesh;
  // The position-welded mesh: Loop subdivision needs the connectivity of the surface.
  std::vector<int> const weld = sigparam::weldByPosition(m);
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vid(static_cast<size_t>(m.numVertices()));
  for (int v = 0; v < m.numVertices(); ++v) {
    if (weld[v] == v) vid[v] = sm.add_vertex(Kernel::Point_3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  }
  for (int f = 0; f < m.numFaces(); ++f) {
    auto fi = sm.add_face(vid[weld[m.F(f, 0)]], vid[weld[m.F(f, 1)]], vid[weld[m.F(f, 2)]]);
    if (fi == SurfaceMesh::null_face()) {
      std::fprintf(stderr, "%s: face %d is not manifold; cannot subdivide\n", argv[2], f);
      return 1;
    }
  }
  CGAL::Subdivision_method_3::Loop_subdivision(sm, CGAL::parameters::number_of_iterations(levels));
  sigparam::Mesh out;
  out.V.resize(static_cast<Eigen::Index>(sm.number_of_vertices()), 3);
  std::vector<int> index(sm.num_vertices(), -1);
  int next = 0;
  for (auto v : sm.vertices()) {
    index[v.idx()] = next;
    Kernel::Point_3 const& p = sm.point(v);
    // float32 positions, as stored in the GLB, so that the normals are those of the file.
    out.V.row(next++) << float(p.x()), float(p.y()), float(p.z());
  }
  out.F.resize(static_cast<Eigen::Index>(sm.number_of_faces()), 3);
  int f = 0;
  for (auto face : sm.faces()) {
    int k = 0;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(face), sm)) out.F(f, k++) = index[v.idx()];
    ++f;
  }
  out.attributes["NORMAL"] = sigparam::angleWeightedVertexNormals(out);
  auto glb = sigparam::writeGlb(out);
  if (!glb.isOk()) {
    std::fprintf(stderr, "%s: %s\n", argv[3], glb.status().toString().c_str());
    return 1;
  }
  std::ofstream(argv[3], std::ios::binary) << *glb;
  std::printf("%s: %d vertices, %d faces (%d Loop levels of %s)\n", argv[3], out.numVertices(),
              out.numFaces(), levels, argv[2]);
  return 0;
}
