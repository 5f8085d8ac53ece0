// libFuzzer target: the EXT_meshopt_compression decoders (core/src/mesh/gltf_meshopt.cpp: meshoptimizer
// 0.18's vertex and index codecs and filters) on arbitrary bytes. Bytes 0–2 choose the mode, the
// filter and the stride, bytes 3–4 the element count; the rest is the encoded data. Any crash,
// leak, sanitizer report or broken invariant is a bug: a view whose shape meshoptimizer does not
// decode is refused before its decoders run (they assert on it), and a decoded view holds exactly
// count × stride bytes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "mesh/gltf_meshopt.h"

extern "C" int LLVMFuzzerTestOneInput(uint8_t const* data, size_t size) {
  using namespace sigparam::gltf;
  if (size < 5) return 0;
  MeshoptView v;
  v.mode = MeshoptMode(data[0] % 3);
  v.filter = MeshoptFilter(data[1] % 4);
  v.stride = data[2];
  v.count = size_t(data[3]) | (size_t(data[4]) << 8);
  v.length = size - 5;
  std::vector<unsigned char> out;
  std::string why;
  bool const shape_ok = meshoptShapeProblem(v).empty();
  bool const ok = decodeMeshopt(data + 5, size - 5, v, out, why);
  if (ok && !shape_ok) std::abort();
  if (ok && out.size() != v.count * v.stride) std::abort();
  if (!ok && why.empty()) std::abort();
  return 0;
}
