// Test helpers for BakeOptions (tests/proto and tests/server): options with every field away from
// its default, and a field-by-field comparison.
#pragma once

#include <gtest/gtest.h>

#include "sigparam/pipeline/bake_types.h"

namespace sigparam::test {

// Every option away from its default; the seed and max_faces beyond what a double or an int32
// holds.
inline BakeOptions unusualOptions() {
  BakeOptions o;
  o.signal_kind = "attribute:_ROUGHNESS";
  o.metric = "constant";
  o.charts = "components";
  o.size = 256;
  o.target_sae = 0.004;
  o.bits = 16;
  o.gutter = 4;
  o.stretch_fraction = 0.05;
  o.tune_stretch_fraction = true;
  o.threads = 3;
  o.seed = 18446744073709551557ull;
  o.max_faces = 123456789012;
  o.max_size = 4096;
  o.normal_space = "object";
  o.external_textures = true;
  o.texels = "lsq";
  o.preview = false;
  o.material_slot = "occlusion";
  o.max_distance = "0.02";
  o.uv = "repack";
  o.maps = "normal,basecolor";
  o.supersample = 3;
  o.rounding = "nearest";
  o.atlas_per = "material";
  o.chart_count = "budget";
  o.gutter_rule = "bilinear";
  return o;
}

inline void expectSameOptions(BakeOptions const& a, BakeOptions const& b) {
  EXPECT_EQ(a.signal_kind, b.signal_kind);
  EXPECT_EQ(a.metric, b.metric);
  EXPECT_EQ(a.charts, b.charts);
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.target_sae, b.target_sae);
  EXPECT_EQ(a.bits, b.bits);
  EXPECT_EQ(a.gutter, b.gutter);
  EXPECT_EQ(a.stretch_fraction, b.stretch_fraction);
  EXPECT_EQ(a.tune_stretch_fraction, b.tune_stretch_fraction);
  EXPECT_EQ(a.threads, b.threads);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.max_faces, b.max_faces);
  EXPECT_EQ(a.max_size, b.max_size);
  EXPECT_EQ(a.normal_space, b.normal_space);
  EXPECT_EQ(a.external_textures, b.external_textures);
  EXPECT_EQ(a.texels, b.texels);
  EXPECT_EQ(a.preview, b.preview);
  EXPECT_EQ(a.material_slot, b.material_slot);
  EXPECT_EQ(a.max_distance, b.max_distance);
  EXPECT_EQ(a.uv, b.uv);
  EXPECT_EQ(a.maps, b.maps);
  EXPECT_EQ(a.supersample, b.supersample);
  EXPECT_EQ(a.rounding, b.rounding);
  EXPECT_EQ(a.atlas_per, b.atlas_per);
  EXPECT_EQ(a.chart_count, b.chart_count);
  EXPECT_EQ(a.gutter_rule, b.gutter_rule);
}

}  // namespace sigparam::test
