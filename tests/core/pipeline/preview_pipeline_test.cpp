// preview.png of a whole bake (BakeOptions::preview, docs/FORMAT.md §7.4): written by default,
// not with preview = false, and its result row shows the stored map: the bottom row (the result
// with its tangent-space normal map) is closer to the top row (the high-resolution source) than
// the same low-poly mesh drawn with its own vertex normals.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline_inputs.h"
#include "sigparam/image/png_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/preview/preview.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/signal/vertex_attribute_signal.h"

namespace sigparam {
namespace {

// Mean absolute grey difference between the top and bottom halves of a preview, over the pixels
// that neither row leaves as background.
double rowDifference(Image const& img) {
  int const h = img.height / 2;
  double sum = 0;
  int64_t count = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < img.width; ++i) {
      double const a = img.at(i, j, 0), b = img.at(i, j + h, 0);
      if (std::abs(a - 0.18) < 1e-3 || std::abs(b - 0.18) < 1e-3) continue;
      sum += std::abs(a - b);
      ++count;
    }
  return count > 1000 ? sum / count : 1e9;
}

TEST(PreviewPipeline, TheResultRowShowsTheMapAndTheOptionTurnsItOff) {
  BakeInputs const in = testing::bundledPair("mushroom");
  BakeOptions o;
  o.size = 256;
  o.threads = 0;
  auto out = bake(in, o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  std::string const* png = out->find("preview.png");
  ASSERT_NE(png, nullptr);
  auto preview = decodePng(*png);
  ASSERT_TRUE(preview.isOk());
  EXPECT_EQ(preview->width, 3 * 256);
  EXPECT_EQ(preview->height, 2 * 256);
  double const with_map = rowDifference(*preview);

  // The same views drawn by hand: the source's normals above the result's own vertex normals.
  MeshLoadOptions lo;
  auto result = loadMeshBytes(*out->find("result.glb"), "result.glb", lo);
  auto high = loadMeshBytes(in.signal_bytes, in.signal_name, lo);
  ASSERT_TRUE(result.isOk() && high.isOk());
  SignalSpec const normal = *parseSignalSpec("normal");
  auto source = makeVertexAttributeSignal(high->mesh, normal);
  auto bare = makeVertexAttributeSignal(result->mesh, normal);
  ASSERT_TRUE(source.isOk() && bare.isOk());
  auto values = [](Signal const& s) {
    return [&s](int f, Eigen::Vector3d const& b, double* out) { s.evaluate({f, b}, out); };
  };
  PreviewOptions po;
  po.threads = 0;
  auto drawn = renderPreview({&high->mesh, values(**source), 3}, {&result->mesh, values(**bare), 3},
                             PreviewShading::kNormal, po);
  ASSERT_TRUE(drawn.isOk());
  double const without_map = rowDifference(*drawn);
  std::printf("mushroom 256: preview rows differ by %.5f with the map, %.5f with the vertex normals\n", with_map,
              without_map);
  EXPECT_LT(with_map, 0.7 * without_map);

  o.preview = false;
  auto none = bake(in, o, {});
  ASSERT_TRUE(none.isOk());
  EXPECT_EQ(none->find("preview.png"), nullptr);
  EXPECT_EQ(*none->find("texture.png"), *out->find("texture.png"));
}

}  // namespace
}  // namespace sigparam
