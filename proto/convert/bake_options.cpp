#include "sigparam/wire/bake_options.h"

namespace sigparam::wire {

void toProto(BakeOptions const& o, v1::BakeOptions* out) {
  out->set_signal_kind(o.signal_kind);
  out->set_metric(o.metric);
  out->set_charts(o.charts);
  out->set_size(o.size);
  out->set_target_sae(o.target_sae);
  out->set_bits(o.bits);
  out->set_gutter(o.gutter);
  out->set_stretch_fraction(o.stretch_fraction);
  out->set_threads(o.threads);
  out->set_seed(o.seed);
  out->set_max_faces(o.max_faces);
  out->set_max_size(o.max_size);
  out->set_tune_stretch_fraction(o.tune_stretch_fraction);
  out->set_normal_space(o.normal_space);
  out->set_external_textures(o.external_textures);
  out->set_texels(o.texels);
  out->set_preview(o.preview);
  out->set_material_slot(o.material_slot);
  out->set_max_distance(o.max_distance);
  out->set_uv(o.uv);
  out->set_maps(o.maps);
  out->set_supersample(o.supersample);
  out->set_rounding(o.rounding);
  out->set_atlas_per(o.atlas_per);
  out->set_chart_count(o.chart_count);
  out->set_gutter_rule(o.gutter_rule);
}

BakeOptions fromProto(v1::BakeOptions const& o) {
  BakeOptions b;
  if (o.has_signal_kind()) b.signal_kind = o.signal_kind();
  if (o.has_metric()) b.metric = o.metric();
  if (o.has_charts()) b.charts = o.charts();
  if (o.has_size()) b.size = o.size();
  if (o.has_target_sae()) b.target_sae = o.target_sae();
  if (o.has_bits()) b.bits = o.bits();
  if (o.has_gutter()) b.gutter = o.gutter();
  if (o.has_stretch_fraction()) b.stretch_fraction = o.stretch_fraction();
  if (o.has_threads()) b.threads = o.threads();
  if (o.has_seed()) b.seed = o.seed();
  if (o.has_max_faces()) b.max_faces = o.max_faces();
  if (o.has_max_size()) b.max_size = o.max_size();
  if (o.has_tune_stretch_fraction()) b.tune_stretch_fraction = o.tune_stretch_fraction();
  if (o.has_normal_space()) b.normal_space = o.normal_space();
  if (o.has_external_textures()) b.external_textures = o.external_textures();
  if (o.has_texels()) b.texels = o.texels();
  if (o.has_preview()) b.preview = o.preview();
  if (o.has_material_slot()) b.material_slot = o.material_slot();
  if (o.has_max_distance()) b.max_distance = o.max_distance();
  if (o.has_uv()) b.uv = o.uv();
  if (o.has_maps()) b.maps = o.maps();
  if (o.has_supersample()) b.supersample = o.supersample();
  if (o.has_rounding()) b.rounding = o.rounding();
  if (o.has_atlas_per()) b.atlas_per = o.atlas_per();
  if (o.has_chart_count()) b.chart_count = o.chart_count();
  if (o.has_gutter_rule()) b.gutter_rule = o.gutter_rule();
  return b;
}

}  // namespace sigparam::wire
