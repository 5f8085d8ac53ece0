// --signal-kind normalmap through a whole bake: a source plane whose material's normalTexture tilts
// every normal the same way, a target plane just above it. The baked object-space map holds the
// tilted normal (the source's frame: T = +x, B = −y, N = +z on its UVs (x, y)), not the plane's.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "core/signal/test_meshes.h"
#include "sigparam/image/png_io.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

// The plane z = z0 over [0, 1]² as an n × n grid, UV = (x, y).
Mesh plane(int n, double z0) {
  Mesh m = test::gridMesh(n, n, 0, 1, 0, 1, false, 0, z0);
  m.UV = m.V.leftCols(2);
  return m;
}

TEST(NormalMapSource, TheBakedNormalIsTheMapsNotThePlanes) {
  Eigen::Vector3d const m = Eigen::Vector3d(0.3, -0.2, 1).normalized();  // tangent space
  Image img(8, 8, 3);
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i)
      for (int k = 0; k < 3; ++k) img.at(i, j, k) = 0.5 + 0.5 * m[k];
  GltfWriteOptions wo;
  wo.material = GltfWriteOptions::Material::kNormal;
  wo.embedded_png = *encodePng(img, 16);
  BakeInputs in;
  in.signal_bytes = *writeGlb(plane(8, 0), wo);
  in.signal_name = "source.glb";
  in.mesh_bytes = *writeGlb(plane(4, 0.005));
  in.mesh_name = "target.glb";
  BakeOptions o;
  o.signal_kind = "normalmap";
  o.normal_space = "object";
  o.size = 64;
  o.bits = 16;
  o.preview = false;
  Result<BakeOutputs> out = bake(in, o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  Eigen::Vector3d const expected = Eigen::Vector3d(m.x(), -m.y(), m.z()).normalized();  // T m.x + B m.y + N m.z
  Result<Image> stored = decodePng(*out->find("texture.png"));
  ASSERT_TRUE(stored.isOk());
  // Every texel of the chart (the bake's own UVs) holds the same normal; the centre one is inside.
  int covered = 0;
  double worst = 0;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      Eigen::Vector3d n;
      for (int k = 0; k < 3; ++k) n[k] = 2 * stored->at(i, j, k) - 1;
      if ((n - expected).norm() < 1e-2) ++covered;
      worst = std::max(worst, (n - expected).norm());
    }
  EXPECT_GT(covered, 64 * 64 / 4) << "the chart's texels hold the mapped normal";
  EXPECT_LT(worst, 1e-3) << "and so does every other texel (the gutter continues it)";
  nlohmann::json const r = nlohmann::json::parse(*out->find("report.json"));
  EXPECT_EQ(r["signal"], "normalmap");
  EXPECT_LT(r["sae"]["measured"].get<double>(), 1e-3);
  // The default, tangent space: decoded back through result.glb's frame, the same normal.
  o.normal_space = "tangent";
  Result<BakeOutputs> tangent = bake(in, o, {});
  ASSERT_TRUE(tangent.isOk()) << tangent.status().toString();
  EXPECT_LT(nlohmann::json::parse(*tangent->find("report.json"))["sae"]["measured"].get<double>(), 1e-3);
}

}  // namespace
}  // namespace sigparam
