// consumer SERVER LOW HIGH OUTDIR: one-call remote bake through the installed SDK (LOW and HIGH
// may be .gltf files with their buffers and images beside them).
#include <fstream>
#include <iostream>
#include <sstream>

#include <sigparam/client/client.h>

static std::string slurp(char const* p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: consumer SERVER LOW HIGH OUTDIR\n";
    return 2;
  }
  sigparam::client::ClientOptions o;
  o.server = argv[1];
  auto c = sigparam::client::Client::connect(o);
  if (!c) return 1;
  auto health = (*c)->healthServing();
  if (!health || !*health) {
    std::cerr << "server not SERVING\n";
    return 1;
  }
  // LOW is read as it is, with its folder: the SDK packs a .gltf and its files before the upload.
  // HIGH goes through packMeshFile (the same packing, for callers that upload themselves).
  std::string const low = argv[2];
  sigparam::BakeInputs in;
  in.mesh_bytes = slurp(argv[2]);
  in.mesh_name = low.substr(low.rfind('/') + 1);
  in.mesh_dir = low.find('/') == std::string::npos ? "." : low.substr(0, low.rfind('/'));
  auto high = sigparam::client::packMeshFile(argv[3]);
  if (!high) {
    std::cerr << high.status().toString() << "\n";
    return 1;
  }
  in.signal_bytes = *high;
  in.signal_name = "high.glb";
  sigparam::BakeOptions opt;
  opt.size = 64;
  std::string id;
  auto out = (*c)->bake(in, opt, [](sigparam::Progress const& p) { return true; }, &id);
  if (!out) {
    std::cerr << out.status().toString() << "\n";
    return 1;
  }
  std::string dir = argv[4];
  std::system(("mkdir -p " + dir).c_str());
  for (sigparam::BakeArtifact const& a : out->artifacts)
    std::ofstream(dir + "/" + a.name, std::ios::binary) << a.bytes;
  std::string const* glb = out->find("result.glb");
  if (!glb) {
    std::cerr << "no result.glb among the artifacts\n";
    return 1;
  }
  std::cout << "job " << id << ": " << glb->size() << " bytes of GLB\n";
  return 0;
}
