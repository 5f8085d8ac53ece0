// libFuzzer target: the Draco decoder of KHR_draco_mesh_compression (core/src/mesh/gltf_draco.cpp) on
// arbitrary bytes. The first byte chooses the component types asked of attributes 0 to 3; the rest
// is the bitstream, held to 65,536 triangles and vertices (as a primitive's accessors would bound it,
// dracoHeaderProblem). Any crash, leak, sanitizer report or broken invariant is a bug: a decoded mesh
// has every index below its point count and every attribute exactly points × components values.
#include <tiny_gltf.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "mesh/gltf_accessors.h"
#include "mesh/gltf_draco.h"

extern "C" int LLVMFuzzerTestOneInput(uint8_t const* data, size_t size) {
  using namespace sigparam::gltf;
  if (size < 1) return 0;
  static int const kTypes[] = {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                               TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_COMPONENT_TYPE_BYTE};
  std::vector<DracoRequest> requests;
  for (uint32_t id = 0; id < 4; ++id)
    requests.push_back({id, kTypes[(data[0] >> (2 * id)) & 3], int(id % 3) + 2});
  std::string_view const bitstream(reinterpret_cast<char const*>(data) + 1, size - 1);
  DracoDecoded out;
  std::string why;
  // Asked for fewer attributes (ids 0..k) so that a bitstream with only some of them decodes too.
  for (size_t k = 1; k <= requests.size(); ++k) {
    std::vector<DracoRequest> const wanted(requests.begin(), requests.begin() + std::ptrdiff_t(k));
    if (!decodeDraco(bitstream, wanted, {1u << 16, 1u << 16}, out, why)) {
      if (why.empty()) std::abort();
      break;
    }
    if (out.indices.size() % 3 != 0 || out.attributes.size() != k) std::abort();
    for (uint32_t i : out.indices)
      if (i >= out.points) std::abort();
    for (size_t r = 0; r < k; ++r)
      if (out.attributes[r].size() !=
          size_t(out.points) * size_t(wanted[r].components) * size_t(componentSize(wanted[r].component_type)))
        std::abort();
  }
  return 0;
}
