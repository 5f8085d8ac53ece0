// Automatic segmentation of a mesh into disk-shaped charts that follow sharp creases and signal
// discontinuities.
//
// Algorithm: variational shape approximation (Cohen-Steiner, Alliez, Desbrun 2004, "Variational Shape
// Approximation"), Lloyd iterations over region proxies on the face graph, with the L2,1 normal metric
// extended by the signal: each face has a feature vector (its unit normal and, when a signal is given,
// signal_weight times its signal value at the centroid divided by the signal's per-channel range), a
// proxy is the area-weighted mean feature of its region, and regions are grown from their best face by
// a priority queue on area·|feature − proxy|². New proxies are inserted at the worst face while some
// face deviates more than max_normal_angle_deg from its chart's mean normal (so each chart is close to a
// height field and flattens with low distortion) and the chart count is below max_charts. Charts that
// are not topological disks are then split (makeDisks), and charts with fewer than min_chart_faces faces
// are merged into the neighbour they share the most edges with when the union is still a disk.
// Finally charts elongated beyond max_elongation (principal extents of their face centroids) are cut
// at the median of their main axis, repeatedly, so that no chart is a long strip.
#pragma once

#include <vector>

#include "sigparam/charts/chart.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct SegmentOptions {
  int max_charts = 64;               // upper bound on charts before disk splitting (default 64)
  double max_normal_angle_deg = 40;  // split while a face normal deviates more from its proxy (40°)
  double signal_weight = 0.5;        // weight of the normalized signal in the feature (0.5)
  int lloyd_iterations = 6;          // Lloyd iterations after each insertion round (6)
  int min_chart_faces = 12;          // merge smaller charts into a neighbour when possible (12)
  // Split charts whose face centroids spread more than this ratio between their first and second
  // principal axes (long strips pack badly: one of them can bound the whole atlas's scale) at the
  // median of the first axis. 0 disables. Default 3.
  double max_elongation = 3;
  // Last step: a face with two or three edge neighbours in one other chart joins that chart (when
  // both stay disks), repeated until nothing moves (at most 8 passes). Such one-face notches can be closed by the
  // parameterization to less than a texel, and bilinear filtering then mixes the texels of distant
  // surface points across them. Default true.
  bool fill_notches = true;
};

// The notch filling of SegmentOptions::fill_notches on any chart set (charts must be disks; faces
// move only when both charts stay disks). Faces are visited in index order, up to 8 passes.
// Deterministic. Returns the charts renumbered by compactCharts (the input unchanged when it does
// not have one label per face).
ChartSet fillChartNotches(Mesh const& mesh, ChartSet const& charts);

// signal may be null (geometry only). Deterministic. Meshes with more than 16,384 faces run VSA on
// clusters of faces (grown across edges, never across a 30° crease) and refine the regions with two
// Lloyd iterations at full resolution, so that the stage stays near O(#F log #F). Progress: stage
// "charts", at least every 50 ms of work; CANCELLED when the callback returns false.
Result<ChartSet> segmentCharts(Mesh const& mesh, Signal const* signal, SegmentOptions const& options = {},
                               ProgressCallback const& progress = {});

}  // namespace sigparam
