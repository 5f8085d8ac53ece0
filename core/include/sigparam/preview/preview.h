// preview.png (docs/FORMAT.md §7.4): a bake's result drawn beside its source from three views by
// sigparam's own software rasterizer (orthographic, z-buffered, 2x2 supersampled). No GPU, no
// browser: every bake, local or on the server, writes one.
#pragma once

#include <Eigen/Core>
#include <functional>

#include "sigparam/image/image.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

// How the values of a surface are turned into a colour.
enum class PreviewShading {
  // Values are object-space normals (3 channels; renormalized): grey diffuse shading under a fixed
  // light above the viewer's left shoulder, plus a little ambient and headlight. What a normal map
  // adds to a low-poly mesh is what this shows.
  kNormal,
  // Values are linear RGB colours (3 channels): the colour lit by the surface's own geometric
  // normal (0.55 ambient + 0.45 diffuse), so that the shape stays readable.
  kColor,
  // Values are normalized channel values c in [0, 1] (docs/FORMAT.md §4): channels 0..2 as R, G, B,
  // a single channel as grey, drawn unlit.
  kValue,
};

// One surface of the preview and the value drawn at each of its points.
struct PreviewSurface {
  Mesh const* mesh = nullptr;
  // Writes `channels` values at the point (face, bary) of mesh: a normal, a colour or channel
  // values, as the shading expects. Called from several threads at once.
  std::function<void(int face, Eigen::Vector3d const& bary, double* out)> value;
  int channels = 3;
};

struct PreviewOptions {
  int view_size = 256;  // pixels of one square view, 16..2048; default 256
  int threads = 1;      // worker threads (the image does not depend on it); default 1
  // Called with the share of the views drawn; returning false stops (CANCELLED). Default none.
  std::function<bool(double)> tick;
};

// The views of the preview: unit directions from the centre of the scene towards the camera, with
// the camera's up vector. Three: the front (+z), the right side (+x) and the diagonal (1, 1, 1),
// from the front right about 35° above the horizon.
struct PreviewView {
  Eigen::Vector3d towards_camera;
  Eigen::Vector3d up;
};
std::vector<PreviewView> previewViews();

// A 3·view_size by 2·view_size RGB image of sRGB-encoded channel values in [0, 1] (encodePng at 8
// bits stores it): the top row is `top` (the source), the bottom row `bottom` (the result), one
// column per view of previewViews(), every view framed on the bounding sphere of both meshes
// together so that the two rows line up; the background is a flat dark grey. Faces are drawn from
// both sides. INVALID_ARGUMENT for a view_size out of range, a null mesh or a surface without
// faces; CANCELLED when tick returns false.
Result<Image> renderPreview(PreviewSurface const& top, PreviewSurface const& bottom, PreviewShading shading,
                            PreviewOptions const& options = {});

}  // namespace sigparam
