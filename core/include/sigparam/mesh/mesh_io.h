// Loading meshes by file name or bytes: glTF/GLB (gltf_io.h) and OFF / OBJ / PLY (CGAL readers).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct MeshLoadOptions {
  // glTF options (limits, node transforms; the limits apply to every format). For loadMeshFile, an
  // empty gltf.base_dir is replaced by the file's directory when allow_external_uris is true.
  GltfLoadOptions gltf;  // default GltfLoadOptions{}
  // Run repairLoadedMesh() (repair.h) on the result, whatever the format (warnings go to
  // LoadedMesh::warnings). Default true; false: the mesh is only validated (validateMesh).
  bool repair = true;
  RepairOptions repair_options;  // default RepairOptions{}
  // loadMeshFile only: let a .gltf read buffers next to it. Default true.
  bool allow_external_uris = true;
  // Maximum size of a file read by loadMeshFile. Default 1 GiB.
  long long max_file_bytes = 1ll << 30;
};

// Format from the file extension (case-insensitive): "glb", "gltf", "off", "obj", "ply", or ""
// when unknown.
std::string meshFormatFromName(std::string_view name);

// Loads bytes whose format is given by the extension of `name` (as meshFormatFromName): glTF by
// loadGltf; OFF, OBJ and PLY polygons with more than 3 vertices are fan-triangulated. Every format
// goes through the same validation (indices, NaN/Inf, no triangles, limits of options.gltf) and
// repair (options.repair).
Result<LoadedMesh> loadMeshBytes(std::string_view bytes, std::string_view name,
                                 MeshLoadOptions const& options = {});

// Reads the file at path and calls loadMeshBytes. NOT_FOUND when it cannot be read.
Result<LoadedMesh> loadMeshFile(std::string const& path, MeshLoadOptions const& options = {});

namespace detail {
// mesh_io_cgal.cpp: CGAL polygon-soup readers. Fills points / polygons or returns an error.
struct PolygonSoup {
  std::vector<std::array<double, 3>> points;
  std::vector<std::vector<std::size_t>> polygons;
};
Status readPolygonSoup(std::string_view bytes, std::string const& format, std::string_view name,
                       PolygonSoup& soup);
}  // namespace detail

}  // namespace sigparam
