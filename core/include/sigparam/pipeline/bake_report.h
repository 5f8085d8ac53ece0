// What a bake measured and decided, as a typed value: bake() fills it stage by stage and writes
// report.json from it (docs/FORMAT.md §7 lists the fields and their units).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sigparam {

struct BakeReport {
  int charts = 0;
  std::string uv = "optimize";  // BakeOptions::uv: where the UVs came from
  int size = 0;              // texture width = height
  std::string metric;        // "linear", "constant" or "stretch"
  std::string signal;        // kind string, e.g. "normal"
  int bits = 8;
  int gutter = 0;
  std::string gutter_rule = "bilinear";  // "bilinear" or "footprint": BakeOptions::gutter_rule resolved
  std::string texels = "point";          // "point" or "lsq": BakeOptions::texels resolved at the size
  int faces = 0;             // faces of the target mesh
  int64_t source_faces = 0;  // faces of the signal mesh (0 without one)
  int64_t memory_estimate_bytes = 0;  // pipeline/memory_estimate.h at the final size
  int vertices = 0;          // vertices of result.glb's mesh (seams duplicate vertices)
  double energy = 0;         // the optimized metric's energy of the atlas
  std::map<std::string, double> energies;  // the energy of every metric on the same atlas

  struct Sae {
    double predicted = 0;             // the fitted model's prediction (RMS, metric/energy.h modelledSae)
    double predicted_taylor = 0;      // the paper's Taylor prediction alone (RMS)
    double predicted_with_kinks = 0;  // the Taylor prediction plus the edge-kink term
    // The model's terms, integrated squared errors (metric/energy.h SaePrediction): "taylor",
    // "kink", "hot", "border", "quantization" (the rounding noise of the stored bits, Σ_c step_c²/12
    // times the area, before the model's factor), and "area".
    std::map<std::string, double> terms;
    double measured = 0;              // RMS over `samples` points, the stored PNG decoded
    double max = 0;
    int64_t samples = 0;
    std::optional<double> target;     // with BakeOptions::target_sae
    std::vector<int> baked_sizes;     // with target_sae: every size baked, in order
  } sae;

  double utilization = 0;
  double coverage = 0;
  double stretch = 0;
  int64_t flipped_triangles = 0;
  int64_t overlapping_texels = 0;
  double stretch_fraction = 0;  // λ used
  int supersample = 1;          // the box filter of the (first map's) covered texels, s × s

  // BakeOptions::chart_count "budget": every chart count tried, the default segmentation's first.
  struct ChartBudgetTry {
    int max_charts = 0;   // SegmentOptions::max_charts
    int charts = 0;       // charts after disk splitting and merging
    double predicted = 0; // predicted SAE at the bake's size (infinity when it could not be packed)
    std::string error;    // why it could not be segmented, parameterized or packed, "" otherwise
    bool chosen = false;
  };
  std::vector<ChartBudgetTry> chart_budget;

  struct TuneTry {
    double stretch_fraction = 0;
    std::optional<double> sae;  // empty when the try failed
    std::string error;          // why it failed, "" otherwise
  };
  bool tuned = false;                 // BakeOptions::tune_stretch_fraction
  int64_t tune_samples = 0;
  std::vector<TuneTry> tune_tries;

  struct Chart {
    int faces = 0;
    double energy = 0;
    double weight = 0;
    int iterations = 0;
    int rotation_degrees = 0;
  };
  std::vector<Chart> chart_details;
  // With a signal mesh: how the target and it pair up (signal/normal_shooting.h shotStatistics).
  struct Pairing {
    std::string option;       // BakeOptions::max_distance as given
    double max_distance = 0;  // D, in the meshes' units
    int64_t points = 0;
    double missed_share = 0;  // of the points, no hit within D (the closest point taken)
    std::vector<double> distance_quantiles;  // at kShotQuantiles
  };
  std::optional<Pairing> pairing;
  // With BakeOptions::maps: one entry per map, in the order given (the top-level sae is the first's).
  struct Map {
    std::string signal;   // kind string
    std::string texture;  // its artifact, texture-KIND.png
    std::string slot;     // the material slot it fills ("none": the artifact only)
    double energy = 0;    // E_m: its energy at the isometric map (the optimized metric's)
    double weight = 0;    // its weight in the sum (mean E over E_m; 0 for a map without energy)
    int supersample = 1;  // its texels' box filter (BakeOptions::supersample)
    Sae sae;              // predicted from its own tensors, measured from its stored texture
  };
  std::vector<Map> maps;
  // With BakeOptions::atlas_per "material" (and more than one material): one entry per atlas, in
  // increasing material index (the faces without a material last).
  struct Atlas {
    int material = -1;                  // the input's material index, -1: none
    int faces = 0;
    std::vector<std::string> textures;  // per map, its artifact (texture[-KIND]-material<M>.png)
    int charts = 0;
    int size = 0;
    Sae sae;                            // the first map's, measured on this atlas's faces alone
    double utilization = 0;
    double coverage = 0;
    double stretch = 0;
    double stretch_fraction = 0;        // λ used (each atlas tunes its own)
    bool tuned = false;
    int64_t tune_samples = 0;
    std::vector<TuneTry> tune_tries;
    std::vector<ChartBudgetTry> chart_budget;
    std::vector<Map> maps;              // with several maps: each map's figures on this atlas
  };
  std::vector<Atlas> atlases;
  double area = 0;  // the surface area of the atlas's faces (not written)
  std::vector<std::string> warnings;
  // Seconds per stage ("load", "signal", "charts", "tensors", "param", "pack", "tune", "bake",
  // "eval", "write") and "total".
  std::map<std::string, double> seconds;
};

// report.json: the report as an indented JSON object with a trailing newline.
std::string reportJson(BakeReport const& report);

}  // namespace sigparam
