// A .gltf's external buffers and images (docs/FORMAT.md §1): read relative to the file's folder and
// confined to it, by the loader (GltfLoadOptions::base_dir, loadMeshFile) and by the packer
// (packGltf) alike. Each way of escaping the folder is refused with a message naming the URI.
#include <gtest/gtest.h>

#include <filesystem>

#include "gltf_test_util.h"
#include "sigparam/mesh/gltf_pack.h"
#include "sigparam/mesh/mesh_io.h"

namespace sigparam {
namespace {

namespace fs = std::filesystem;
using testing::assetPath;
using testing::expectError;
using testing::json;
using testing::readFile;

constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;

void writeFile(fs::path const& p, std::string const& bytes) {
  std::ofstream out(p, std::ios::binary);
  out << bytes;
}

// A folder `model/` holding scene.gltf's buffer and image, beside a folder `outside/` holding
// copies that no URI of model/ may reach.
class LocalFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::path(::testing::TempDir()) / ("sigparam_local_files_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(model() / "textures");
    fs::create_directories(outside());
    for (fs::path const& dir : {model(), outside()}) {
      fs::copy_file(assetPath("scene.bin"), dir / "scene.bin");
      fs::copy_file(assetPath("scene.png"), dir / "scene.png");
    }
    fs::copy_file(assetPath("scene.png"), model() / "textures" / "scene.png");
    doc_ = json::parse(readFile(assetPath("scene.gltf")));
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path model() const { return root_ / "model"; }
  fs::path outside() const { return root_ / "outside"; }

  // scene.gltf with its buffer's (or image's) URI replaced, written to model/scene.gltf.
  std::string withUri(std::string const& uri, bool image) {
    json d = doc_;
    (image ? d["images"][0] : d["buffers"][0])["uri"] = uri;
    std::string const text = d.dump();
    writeFile(model() / "scene.gltf", text);
    return text;
  }
  Result<LoadedMesh> loadModel() {
    MeshLoadOptions o;
    o.gltf.load_images = true;
    return loadMeshFile((model() / "scene.gltf").string(), o);
  }

  fs::path root_;
  json doc_;
};

TEST_F(LocalFiles, ExternalBufferAndImageAreReadFromTheFilesFolder) {
  MeshLoadOptions o;
  o.gltf.load_images = true;
  Result<LoadedMesh> gltf = loadMeshFile(assetPath("scene.gltf"), o);
  ASSERT_TRUE(gltf.isOk()) << gltf.status().toString();
  ASSERT_EQ(gltf->images.size(), 1u);
  EXPECT_EQ(gltf->images[0].uri, "scene.png");
  EXPECT_EQ(gltf->images[0].bytes, readFile(assetPath("scene.png")));
  // The same scene from the GLB and with data: URIs: the same surface, value for value.
  for (char const* other : {"scene.glb", "scene-embedded.gltf"}) {
    Result<LoadedMesh> r = loadMeshFile(assetPath(other), o);
    ASSERT_TRUE(r.isOk()) << other << ": " << r.status().toString();
    EXPECT_EQ(r->mesh.V, gltf->mesh.V) << other;
    EXPECT_EQ(r->mesh.F, gltf->mesh.F) << other;
    EXPECT_EQ(r->mesh.UV, gltf->mesh.UV) << other;
    EXPECT_EQ(r->mesh.attributes.at("NORMAL"), gltf->mesh.attributes.at("NORMAL")) << other;
    ASSERT_EQ(r->images.size(), 1u);
    EXPECT_EQ(r->images[0].bytes, gltf->images[0].bytes) << other;
    EXPECT_EQ(r->images[0].mime_type, "image/png") << other;
  }
  // 2 mushrooms and one Nefertiti, in world coordinates; every primitive keeps its material.
  EXPECT_EQ(gltf->mesh.numFaces(), 2 * 934 + 562);
  ASSERT_EQ(gltf->primitives.size(), 3u);
  EXPECT_EQ(gltf->primitives[0].material, 0);
  EXPECT_EQ(gltf->primitives[2].material, 1);
  EXPECT_EQ(gltf->scene.nodes.size(), 4u);
}

TEST_F(LocalFiles, SubfoldersAndLinksInsideTheFolderAreRead) {
  fs::create_symlink(model() / "scene.bin", model() / "link.bin");
  withUri("link.bin", false);
  ASSERT_TRUE(loadModel().isOk()) << loadModel().status().toString();
  withUri("textures/scene.png", true);
  Result<LoadedMesh> r = loadModel();
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->images[0].bytes, readFile(assetPath("scene.png")));
  // Any '..' is refused, also one that would come back inside (%2F is a '/': textures/../scene.png).
  withUri("textures/..%2Fscene.png", true);
  expectError(loadModel(), kInvalid, {"image 0: URI 'textures/..%2Fscene.png' refused", "'..'"});
  withUri("scene%20copy.png", true);  // percent-decoded: "scene copy.png"
  fs::copy_file(model() / "scene.png", model() / "scene copy.png");
  EXPECT_TRUE(loadModel().isOk());
}

// Every way out of the folder, for the buffer and for the image, refused by the loader and by the
// packer with the URI and the reason in the message.
TEST_F(LocalFiles, EscapesAreRefusedNamingTheUri) {
  fs::create_symlink(outside() / "scene.bin", model() / "out.bin");
  fs::create_symlink(outside() / "scene.png", model() / "out.png");
  fs::create_symlink(outside(), model() / "elsewhere");
  std::string const abs_bin = (outside() / "scene.bin").string();
  std::string const abs_png = (outside() / "scene.png").string();
  struct Escape {
    std::string uri;
    char const* reason;
  };
  for (bool image : {false, true}) {
    std::string const file = image ? "scene.png" : "scene.bin";
    std::vector<Escape> const escapes = {
        {image ? abs_png : abs_bin, "absolute path"},
        {"../outside/" + file, "'..' segment"},
        {"textures/../../outside/" + file, "'..' segment"},
        {"%2E%2E/outside/" + file, "'..' segment"},
        {"..\\outside\\" + file, "backslash"},
        {std::string(image ? "out.png" : "out.bin"), "outside the folder"},
        {"elsewhere/" + file, "outside the folder"},
        {"file://" + (image ? abs_png : abs_bin), "scheme ('file:')"},
        {"https://example.com/" + file, "scheme ('https:')"},
        {"C:/outside/" + file, "drive letter ('C:')"},
    };
    char const* what = image ? "image 0" : "buffer 0";
    for (Escape const& x : escapes) {
      SCOPED_TRACE(x.uri);
      std::string const text = withUri(x.uri, image);
      std::string const message = std::string(what) + ": URI '" + x.uri + "' refused";
      expectError(loadModel(), kInvalid, {"scene.gltf", message, x.reason});
      expectError(packGltf(text, model().string(), "scene.gltf"), kInvalid, {"scene.gltf", message, x.reason});
    }
  }
}

TEST_F(LocalFiles, WithoutAFolderOnlySelfContainedBytesLoad) {
  std::string const text = readFile(assetPath("scene.gltf"));
  expectError(loadMeshBytes(text, "scene.gltf"), kInvalid,
              {"scene.gltf: buffer 0: external URI 'scene.bin' refused", "without a base directory"});
  MeshLoadOptions o;
  o.gltf.base_dir = assetPath("");
  EXPECT_TRUE(loadMeshBytes(text, "scene.gltf", o).isOk());
  // A missing file is NOT_FOUND naming the URI and the path tried; a short one INVALID_ARGUMENT.
  withUri("missing.bin", false);
  expectError(loadModel(), StatusCode::kNotFound, {"buffer 0: URI 'missing.bin'", "missing.bin"});
  writeFile(model() / "short.bin", "0123");
  withUri("short.bin", false);
  expectError(loadModel(), kInvalid, {"buffer 0: URI 'short.bin' holds 4 bytes, fewer than its byteLength"});
  // An image that cannot be read is a warning, not an error (the surface does not need it).
  withUri("missing.png", true);
  Result<LoadedMesh> r = loadModel();
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  bool warned = false;
  for (auto const& w : r->warnings) warned |= w.find("image 0: could not read 'missing.png'") != std::string::npos;
  EXPECT_TRUE(warned);
}

}  // namespace
}  // namespace sigparam
