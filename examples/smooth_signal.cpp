// Writes a "high-resolution" copy of a mesh that carries a smooth analytic signal, for experiments
// that separate the error of the paper's smooth-signal model from that of the bundled scans' kinked
// normals (docs/RESULTS.md, scripts/error_sources.py).
//
//   sigparam_smooth_signal LOW.glb OUT.glb [--levels N] [--frequency K]
//
// Every triangle of LOW is split into N×N coplanar triangles (default N = 8), so the output has the
// same surface as LOW and normal shooting from LOW hits it at the same point. Its vertex attribute
// _SIGNAL (3 channels in [0, 1]) is a smooth function of the position p:
//   0.5 + 0.5 sin(K (x + 0.3 y)),  0.5 + 0.5 sin(0.7 K (y − 0.5 z) + 1),  0.5 + 0.5 cos(1.3 K z + 0.5 x)
// (default K = 6), linear only inside the N×N triangles, so its kinks are N times finer than LOW's.
// Bake with: sigparam bake LOW.glb --signal OUT.glb --signal-kind attribute:_SIGNAL ...
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "sigparam/mesh/mesh_io.h"

namespace {

int usage() {
  std::fprintf(stderr, "usage: sigparam_smooth_signal LOW.glb OUT.glb [--levels N] [--frequency K]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using sigparam::Mesh;
  if (argc < 3) return usage();
  int n = 8;
  double k = 6.0;
  for (int i = 3; i < argc; ++i) {
    std::string const a = argv[i];
    if (a == "--levels" && i + 1 < argc) {
      n = std::atoi(argv[++i]);
    } else if (a == "--frequency" && i + 1 < argc) {
      k = std::atof(argv[++i]);
    } else {
      return usage();
    }
  }
  if (n < 1 || n > 64 || !(k > 0) || !std::isfinite(k)) {
    std::fprintf(stderr, "--levels must be in 1..64 and --frequency positive\n");
    return 2;
  }
  sigparam::Result<sigparam::LoadedMesh> low = sigparam::loadMeshFile(argv[1]);
  if (!low) {
    std::fprintf(stderr, "%s\n", low.status().toString().c_str());
    return 1;
  }
  Mesh const& m = low->mesh;
  int const per_face_vertices = (n + 1) * (n + 2) / 2;
  if (int64_t(m.numFaces()) * per_face_vertices > 100'000'000) {
    std::fprintf(stderr, "%s: %d faces x %d vertices per face is too large; lower --levels\n", argv[1],
                 m.numFaces(), per_face_vertices);
    return 2;
  }
  Mesh out;
  out.V.resize(Eigen::Index(m.numFaces()) * per_face_vertices, 3);
  out.F.resize(Eigen::Index(m.numFaces()) * n * n, 3);
  Eigen::MatrixXd signal(out.V.rows(), 3);
  Eigen::Index vi = 0, fi = 0;
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d const a = m.V.row(m.F(f, 0)).transpose();
    Eigen::Vector3d const b = m.V.row(m.F(f, 1)).transpose();
    Eigen::Vector3d const c = m.V.row(m.F(f, 2)).transpose();
    Eigen::Index const base = vi;
    // Vertex (i, j) of the face's grid, i rows from edge ab toward c, j along the row.
    auto id = [&](int i, int j) {
      return base + Eigen::Index(i) * (n + 1) - Eigen::Index(i) * (i - 1) / 2 + j;
    };
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n - i; ++j) {
        Eigen::Vector3d const p = a + (b - a) * (double(j) / n) + (c - a) * (double(i) / n);
        out.V.row(vi) = p.transpose();
        signal(vi, 0) = 0.5 + 0.5 * std::sin(k * (p.x() + 0.3 * p.y()));
        signal(vi, 1) = 0.5 + 0.5 * std::sin(0.7 * k * (p.y() - 0.5 * p.z()) + 1.0);
        signal(vi, 2) = 0.5 + 0.5 * std::cos(1.3 * k * p.z() + 0.5 * p.x());
        ++vi;
      }
    }
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n - i; ++j) {
        out.F.row(fi++) << int(id(i, j)), int(id(i, j + 1)), int(id(i + 1, j));
        if (j < n - i - 1) out.F.row(fi++) << int(id(i, j + 1)), int(id(i + 1, j + 1)), int(id(i + 1, j));
      }
    }
  }
  out.attributes["_SIGNAL"] = signal;
  out.face_primitive.assign(size_t(out.numFaces()), 0);
  sigparam::Result<std::string> glb = sigparam::writeGlb(out);
  if (!glb) {
    std::fprintf(stderr, "%s\n", glb.status().toString().c_str());
    return 1;
  }
  std::ofstream out_file(argv[2], std::ios::binary);
  out_file << *glb;
  out_file.close();
  if (!out_file) {
    std::fprintf(stderr, "%s: cannot write\n", argv[2]);
    return 1;
  }
  std::printf("%s: %d faces, %d vertices\n", argv[2], out.numFaces(), out.numVertices());
  return 0;
}
