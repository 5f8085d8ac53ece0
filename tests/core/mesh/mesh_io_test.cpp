#include "sigparam/mesh/mesh_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "gltf_test_util.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

using testing::expectError;

// A unit cube as 6 quads: fan-triangulated into 12 triangles.
std::string const kCubeOff =
    "OFF\n# a cube\n8 6 0\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
std::string const kCubeObj =
    "# cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
std::string const kCubePly =
    "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 6\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";

void expectCube(Result<LoadedMesh> const& r) {
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Mesh const& m = r->mesh;
  EXPECT_EQ(m.numVertices(), 8);
  EXPECT_EQ(m.numFaces(), 12);
  EXPECT_NEAR(surfaceArea(m), 6.0, 1e-12);
  FaceAdjacency adj = faceAdjacency(m);
  EXPECT_EQ(adj.boundary_edges, 0);
  EXPECT_EQ(adj.non_manifold_edges, 0);
  // Outward orientation kept: positive signed volume 1.
  double vol = 0;
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    vol += a.dot(b.cross(c)) / 6;
  }
  EXPECT_NEAR(vol, 1.0, 1e-12);
  bool fanned = false;
  for (auto const& w : r->warnings) fanned |= w.find("fan-triangulated") != std::string::npos;
  EXPECT_TRUE(fanned);
}

TEST(MeshIo, FormatFromName) {
  EXPECT_EQ(meshFormatFromName("a/b/Model.GLB"), "glb");
  EXPECT_EQ(meshFormatFromName("x.gltf"), "gltf");
  EXPECT_EQ(meshFormatFromName("x.off"), "off");
  EXPECT_EQ(meshFormatFromName("x.stl"), "");
  EXPECT_EQ(meshFormatFromName("noext"), "");
}

TEST(MeshIo, OffObjPlyCubes) {
  expectCube(loadMeshBytes(kCubeOff, "cube.off"));
  expectCube(loadMeshBytes(kCubeObj, "cube.obj"));
  expectCube(loadMeshBytes(kCubePly, "cube.ply"));
}

TEST(MeshIo, LoadsFilesByPath) {
  std::string const path = ::testing::TempDir() + "/sigparam_mesh_cube.obj";
  {
    std::ofstream out(path);
    out << kCubeObj;
  }
  expectCube(loadMeshFile(path));
  Result<LoadedMesh> missing = loadMeshFile(::testing::TempDir() + "/does-not-exist.off");
  expectError(missing, StatusCode::kNotFound, {"does-not-exist.off"});
}

TEST(MeshIo, NefertitiOff) {
  Result<LoadedMesh> r = loadMeshFile(testing::dataPath("nefertiti.off"));
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->mesh.numVertices(), 299);
  EXPECT_EQ(r->mesh.numFaces(), 562);
  EXPECT_EQ(faceAdjacency(r->mesh).boundary_edges, 34);
  // Same surface as the GLB made from it (positions rounded to float32 there).
  Result<LoadedMesh> g = loadMeshFile(testing::dataPath("nefertiti-low.glb"));
  ASSERT_TRUE(g.isOk()) << g.status().toString();
  ASSERT_EQ(g->mesh.numVertices(), 299);
  EXPECT_LT((g->mesh.V - r->mesh.V).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_TRUE(g->mesh.F == r->mesh.F);
}

TEST(MeshIo, MalformedSoups) {
  expectError(loadMeshBytes("", "x.off"), StatusCode::kInvalidArgument, {"x.off", "empty"});
  // CGAL's readers refuse an out-of-range index themselves (the loader checks again after them).
  expectError(loadMeshBytes("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "bad.off"),
              StatusCode::kInvalidArgument, {"bad.off", "not a valid off file"});
  expectError(loadMeshBytes("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 8\n", "bad.obj"),
              StatusCode::kInvalidArgument, {"bad.obj", "not a valid obj file"});
  expectError(loadMeshBytes("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "none.off"),
              StatusCode::kInvalidArgument, {"no triangles"});
  expectError(loadMeshBytes("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n", "flat.off"),
              StatusCode::kInvalidArgument, {"no triangles left"});
  expectError(loadMeshBytes("OFF\n2000000000 1 0\n0 0 0\n", "huge.off"),
              StatusCode::kResourceExhausted, {"max_vertices"});
  expectError(loadMeshBytes("OFF\n100000 1 0\n0 0 0\n", "short.off"), StatusCode::kInvalidArgument,
              {"more than the"});
  expectError(loadMeshBytes("garbage", "x.stl"), StatusCode::kInvalidArgument, {"unknown mesh format"});
  expectError(loadMeshBytes("this is not an off file", "x.off"), StatusCode::kInvalidArgument, {"x.off"});
  MeshLoadOptions o;
  o.gltf.max_faces = 11;
  expectError(loadMeshBytes(kCubeOff, "cube.off", o), StatusCode::kResourceExhausted, {"max_faces"});
}

TEST(MeshIo, NonFiniteCoordinatesInObj) {
  Result<LoadedMesh> r = loadMeshBytes("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "nan.obj");
  // Either CGAL refuses the number or the loader sees the NaN: both are INVALID_ARGUMENT.
  expectError(r, StatusCode::kInvalidArgument, {"nan.obj"});
}

}  // namespace
}  // namespace sigparam
