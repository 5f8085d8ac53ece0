// glTF 2.0 (.gltf JSON or .glb binary) reading and GLB writing, following docs/FORMAT.md §1.
// A result can be written as one mesh in one node (writeGlb) or back into the loaded input's node
// hierarchy (writeGlbWithScene).
//
// Reading works on bytes in memory. Every accessor, buffer view, buffer, index and GLB chunk is
// checked against the given bytes before any data is read; errors are INVALID_ARGUMENT with a
// message "<name>: mesh M primitive P: <what> accessor A: <reason>" (or RESOURCE_EXHAUSTED for the
// size limits). External files are never opened unless GltfLoadOptions::base_dir is set.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/repair.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct GltfLoadOptions {
  // Directory that relative external URIs (buffers, images) are resolved in, and confined to.
  // Default "" = every URI that is not a data: URI is refused. Absolute paths, URIs with a scheme
  // or a drive letter, ".." segments (also percent-encoded) and symbolic links that lead out of the
  // directory are always refused, the message naming the URI (docs/FORMAT.md §1).
  std::string base_dir;
  // Bring positions (and normals, with the inverse transpose) into world coordinates through the
  // node hierarchy of the scene; a mesh instanced by several nodes contributes once per instance.
  // false: every mesh once, in its own coordinates. Default true.
  bool apply_node_transforms = true;
  // Limits on the loaded surface (counted before any allocation): RESOURCE_EXHAUSTED beyond them.
  int max_faces = 2'000'000;     // default 2,000,000 triangles
  int max_vertices = 6'000'000;  // default 6,000,000 vertices
  // Return the raw (undecoded) bytes of the images in LoadedMesh::images. Default false: images are
  // listed by URI only and never read. Images are never decoded.
  bool load_images = false;
};

// Where a block of faces came from: one entry per primitive instance, in load order.
struct GltfPrimitiveSource {
  int mesh = -1;       // index in the file's meshes
  int primitive = -1;  // index in that mesh's primitives
  int node = -1;       // instancing node, -1 when loaded without node transforms
  int material = -1;   // the primitive's material or -1
  int mode = 4;        // 4 triangles, 5 strip, 6 fan (a Draco primitive is decoded to triangles: 4)
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();  // transform applied to the positions
  // The KHR_texture_transform applied to this primitive's TEXCOORD_0 (the dequantization of an
  // integer TEXCOORD_0 under KHR_mesh_quantization, docs/FORMAT.md §1): uv = T·(u, v, 1).
  // Identity when TEXCOORD_0 is absent, float, or the file has no KHR_mesh_quantization: then a
  // texture's own transform is not applied, a sampler must apply it.
  Eigen::Matrix3d texcoord_transform = Eigen::Matrix3d::Identity();
};

// The file's materials, textures and samplers, as given (each the JSON array, "" when absent), for
// the stages that sample a source's textures; GltfPrimitiveSource::material indexes `materials`,
// LoadedMesh::images the textures' sources.
struct GltfMaterials {
  std::string materials_json;
  std::string textures_json;
  std::string samplers_json;
};

struct GltfImageInfo {
  std::string uri;        // "" for an image stored in a buffer view
  std::string mime_type;  // as declared ("" when absent)
  std::string bytes;      // encoded bytes when GltfLoadOptions::load_images, else empty
};

// One entry of the file's `nodes`, as given (docs/FORMAT.md §1: a result keeps the input's node
// hierarchy). Transform fields hold exactly the numbers of the file; the ones absent are empty.
struct GltfNodeInfo {
  std::string name;                  // node.name, "" when absent
  std::vector<double> matrix;        // 16 numbers, column-major as in glTF; empty when absent
                                     // (a transform field of the wrong length counts as absent)
  std::vector<double> translation;   // 3 numbers or empty
  std::vector<double> rotation;      // 4 numbers (x, y, z, w quaternion) or empty
  std::vector<double> scale;         // 3 numbers or empty
  std::vector<int> children;         // node indices, in file order
  int mesh = -1;                     // index in the file's meshes, -1 when the node has none
  std::string extras_json;           // node.extras serialized as JSON, "" when absent
};

// One entry of the file's `scenes`.
struct GltfSceneEntry {
  std::string name;                  // scene.name, "" when absent
  std::vector<int> nodes;            // root node indices, in file order
  std::string extras_json;           // scene.extras serialized as JSON, "" when absent
};

// Name and extras of one entry of the file's `meshes` (its geometry is in LoadedMesh::mesh).
struct GltfMeshInfo {
  std::string name;                  // mesh.name, "" when absent
  std::string extras_json;           // mesh.extras serialized as JSON, "" when absent
};

// The node hierarchy of a glTF file, kept so that writeGlbWithScene() can write a result with the
// same nodes, scenes and mesh names. Filled by loadGltf only when it applied node transforms
// (GltfLoadOptions::apply_node_transforms) and every primitive instance comes from a node of the
// default scene; empty (no nodes) otherwise, and for OFF / OBJ / PLY input. Also empty, with a
// warning, when the hierarchy could not be written as valid glTF: an index out of range, a node
// with two parents, a cycle (outside the default scene; inside it they are load errors).
// Cameras, skins, morph weights, animations and node/scene extensions are not recorded.
struct GltfSceneInfo {
  std::vector<GltfNodeInfo> nodes;    // all of the file's nodes, in file order
  std::vector<GltfSceneEntry> scenes; // all of the file's scenes, in file order (may be empty)
  int default_scene = -1;             // the root "scene" index, -1 when absent
  std::vector<GltfMeshInfo> meshes;   // one per entry of the file's meshes, in file order
  bool empty() const { return nodes.empty(); }
};

struct LoadedMesh {
  // The one surface. face_primitive[f] indexes `primitives`.
  Mesh mesh;
  std::vector<std::string> warnings;  // everything ignored or repaired, human readable
  RepairReport repair;                // counts of the repairs made (zero when not repaired)
  std::vector<GltfPrimitiveSource> primitives;
  std::string asset_extras_json;      // asset.extras serialized as JSON, "" when absent
  std::string generator;              // asset.generator, "" when absent
  std::vector<GltfImageInfo> images;  // the file's images, in order
  GltfMaterials materials;            // the file's materials, textures, samplers
  GltfSceneInfo scene;                // the node hierarchy (see GltfSceneInfo), or empty
};

// Loads a .gltf (JSON text) or .glb (detected by the magic "glTF") from memory. `name` is used in
// messages only. Triangle primitives (mode 4 or absent, strips 5 and fans 6 converted) of all
// meshes form the surface in file order; points and lines are ignored with a warning. POSITION
// (float VEC3) is required; NORMAL (float VEC3), COLOR_0 (VEC3/VEC4, float or normalized
// ubyte/ushort), TEXCOORD_0 (-> Mesh::UV; float or normalized ubyte/ushort) and attributes whose
// name starts with '_' (any component type, normalized honoured) are kept when every triangle
// primitive has them. Sparse accessors and byteStride are supported, and so are
// KHR_draco_mesh_compression, EXT_meshopt_compression and KHR_mesh_quantization (integer POSITION,
// NORMAL and TEXCOORD_0; the texcoords dequantized by their material's KHR_texture_transform, see
// GltfPrimitiveSource::texcoord_transform); KHR_meshopt_compression is refused. The node hierarchy is
// recorded in LoadedMesh::scene (see GltfSceneInfo) for writeGlbWithScene(). The surface is
// checked with validateMesh() but not repaired: loadMeshBytes and loadMeshFile (mesh_io.h) load
// every format and repair it in one place (repairLoadedMesh, repair.h).
Result<LoadedMesh> loadGltf(std::string_view bytes, std::string_view name,
                            GltfLoadOptions const& options = {});

struct GltfWriteOptions {
  // JSON object placed in asset.extras (e.g. {"signal": {...}}, docs/FORMAT.md §4).
  // Default "" = no extras. Invalid JSON or a non-object is INVALID_ARGUMENT.
  std::string asset_extras_json;
  // The slot of the material that the baked texture fills (docs/FORMAT.md §7.1): none, or the
  // texture texture_uri (or the embedded PNG below), sampled linearly with clamp to edge, as
  //  - kBaseColor: pbrMetallicRoughness.baseColorTexture (baseColorFactor removed: the texture is
  //    the whole base colour);
  //  - kNormal: a tangent-space normalTexture (scale 1);
  //  - kOcclusion: occlusionTexture (R; strength 1);
  //  - kMetallicRoughness: pbrMetallicRoughness.metallicRoughnessTexture (G roughness, B
  //    metallic; both factors 1);
  //  - kOrm: both of the last two from the one texture (R occlusion, G roughness, B metallic);
  //  - kEmissive: emissiveTexture (emissiveFactor [1, 1, 1]).
  // Default kNone.
  enum class Material { kNone, kBaseColor, kNormal, kOcclusion, kMetallicRoughness, kOrm, kEmissive };
  Material material = Material::kNone;
  std::string texture_uri = "texture.png";  // default "texture.png" (relative to the .glb)
  // When non-empty, these PNG bytes are embedded in the GLB (a buffer view, image/png) instead of
  // referencing texture_uri.
  std::string embedded_png;  // default empty
  // Further baked textures (several maps in one atlas, BakeOptions::maps), textures 1, 2, ... in
  // order, each in its own slot as above (no two the same slot but kNone, which only stores the
  // image). Each embedded when its PNG is non-empty, else referenced by its uri. Default none.
  struct Texture {
    Material slot = Material::kNone;
    std::string uri;
    std::string embedded_png;
  };
  std::vector<Texture> more_textures;
  // One atlas per material (BakeOptions::atlas_per "material"): the baked textures of the
  // primitives whose input material is `material` (an index of input_materials; -1: the primitives
  // without one), in their slots as above. They are the file's textures after the shared ones
  // (material, more_textures), and they fill those primitives' output material instead. Default none.
  struct MaterialTextures {
    int material = -1;
    std::vector<Texture> textures;
  };
  std::vector<MaterialTextures> material_textures;
  // The input's own textures that kept materials still name (--uv keep, keptMaterials with
  // KeptTextures): each written after the baked ones with its sampler (JSON object; "" = none, glTF's
  // default) and its image embedded (bytes and MIME type). input_materials name them by `input`, the
  // input's texture index, which the writer renumbers; only those an output material names are
  // written. Default none.
  struct CarriedTexture {
    int input = -1;
    int image = -1;  // the input's image: textures of one image embed it once (-1: its own)
    std::string sampler_json;
    std::string image_bytes;
    std::string mime_type;
  };
  std::vector<CarriedTexture> carried_textures;
  std::string generator = "sigparam";  // asset.generator, default "sigparam"
  // The input's materials as the result keeps them (keptMaterials below), indexed like
  // GltfPrimitiveSource::material. writeGlbWithScene gives each primitive the kept form of its
  // input primitive's material with the baked slot set; writeGlb (and the fallback to it) the
  // material of the first primitive when every primitive had the same one. A primitive without
  // input material (and every primitive when this is empty) gets the default one: metallic 0,
  // roughness 1, or none at all with kNone. Output materials are numbered in order of first use;
  // the names of the extensions they carry go into extensionsUsed. Default empty.
  std::vector<std::string> input_materials;
};

// The input's materials (GltfMaterials::materials_json, a JSON array; "" = none) as a result keeps
// them (docs/FORMAT.md §7.1): every property but the textures, which map the input's UVs the
// atlas replaces: name, extras, the factors, alphaMode, alphaCutoff, doubleSided, and the material
// extensions that name no texture. `warnings` says what each material lost. Entries that are not
// JSON objects are kept as empty materials.
struct KeptMaterials {
  std::vector<std::string> materials;  // one JSON object per input material, in order
  std::vector<std::string> warnings;
  std::vector<int> textures;  // with KeptTextures: the input texture indices the materials still name
};
// Under --uv keep the result's TEXCOORD_0 is the input's, so the input's textures that the bake does
// not replace still fit, and a result can carry them (GltfWriteOptions::carried_textures):
// `carriable[t]` says whether input texture t can be carried (its image's bytes at hand, PNG or
// JPEG). `applied[m]`: the KHR_texture_transform the loader applied to the TEXCOORD_0 of material
// m's primitives (quantized UVs, GltfPrimitiveSource::texcoord_transform; identity for float UVs),
// which the kept UVs then carry: a textureInfo of that material is kept without its own transform
// when that is the one applied, and dropped when it is another or when the material's primitives
// disagree (`mixed`). A material past the end of `applied` has float UVs.
struct KeptTextures {
  std::vector<char> carriable;
  struct Applied {
    bool mixed = false;
    Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();
  };
  std::vector<Applied> applied;
};
// What of a loaded file's textures a result with its TEXCOORD_0 (--uv keep) can carry: a texture
// whose image is PNG or JPEG bytes at hand (GltfLoadOptions::load_images), and per material the
// transform the loader applied to its primitives' TEXCOORD_0.
KeptTextures keptTextures(LoadedMesh const& file);
// The input textures `textures` (KeptMaterials::textures of keptMaterials with keptTextures(file))
// as the result carries them: each its image's bytes and MIME type and its sampler's fields glTF
// defines, in their valid values.
std::vector<GltfWriteOptions::CarriedTexture> carriedTextures(LoadedMesh const& file, std::vector<int> const& textures);
// `filled`: the slots the bake fills (GltfWriteOptions::material): their textures are replaced, not
// lost, and not warned about. `uvs_kept`: the result keeps the input's TEXCOORD_0 (--uv keep), so
// the dropped textures would still fit; without KeptTextures the warning says so (the result then
// does not carry the input's images).
KeptMaterials keptMaterials(std::string const& materials_json,
                            GltfWriteOptions::Material filled = GltfWriteOptions::Material::kNone,
                            bool uvs_kept = false);
// The same with several filled slots (several maps). With `keep` (and uvs_kept) the textureInfos
// of slots the bake does not fill are kept where they sample TEXCOORD_0 and name a carriable
// texture; the others are dropped with a warning naming why.
KeptMaterials keptMaterials(std::string const& materials_json, std::vector<GltfWriteOptions::Material> const& filled,
                            bool uvs_kept = false, KeptTextures const* keep = nullptr);

// For each primitive instance of a loaded file (LoadedMesh::primitives), the image (an index of
// LoadedMesh::images) that its material's `slot` samples: the textureInfo's texture's source, -1
// when the primitive has no material, the material no texture there, or an index is out of range.
// What a renderer draws each part with, and how `sigparam eval` finds the texture of each atlas of
// a result baked with one atlas per material. INVALID_ARGUMENT when the materials or textures are
// not JSON arrays.
Result<std::vector<int>> slotImages(LoadedMesh const& file, GltfWriteOptions::Material slot);

// KHR_texture_transform's matrix T·R·S (offset, rotation in radians, scale): uv' = M·(u, v, 1).
// The extension's GLSL, mat3(cos, sin, 0, -sin, cos, 0, 0, 0, 1), is column-major: R's first row
// is (cos, −sin).
Eigen::Matrix3d textureTransformMatrix(Eigen::Vector2d const& offset, double rotation, Eigen::Vector2d const& scale);

// Writes mesh as a GLB with one mesh, one primitive, one node: POSITION (float32 with min/max),
// NORMAL if present, TANGENT (4 columns) if present, TEXCOORD_0 if mesh.hasUV(), COLOR_0 and '_' attributes as float32 (1-4
// columns), uint32 indices. Other attribute names are skipped. INVALID_ARGUMENT when the mesh
// fails validateMesh(), has no face, or an attribute has an unsupported column count.
Result<std::string> writeGlb(Mesh const& mesh, GltfWriteOptions const& options = {});

// Writes mesh (e.g. the atlas of a loaded surface: same faces, face_primitive kept) back into the
// node hierarchy of `source`, the LoadedMesh it came from (source.scene and source.primitives; the
// geometry of source.mesh is not used):
//  - nodes and scenes as in source.scene: same order, names, transforms (the numbers as given),
//    children, extras, the same default scene (a node whose mesh is not in `mesh` — outside the
//    default scene, or without triangles — is written without one);
//  - for every node that instanced a mesh with faces left in `mesh`, one output mesh (the input
//    mesh's name and extras; the second and later instances of one input mesh get the name
//    suffixed ".1", ".2", ... since their UVs differ), with one primitive per primitive instance
//    (source.primitives[face_primitive[f]]) in input order, holding that instance's faces in
//    face order;
//  - positions brought back into the node's frame by the inverse of the instance's world matrix,
//    NORMAL by the transpose of its linear part (renormalized), TANGENT's xyz by the inverse of it
//    (made orthogonal to NORMAL and renormalized, w kept: docs/FORMAT.md §7.1), the winding flipped back where the
//    world matrix mirrors; other attributes copied; each primitive has its own vertices (a vertex
//    used by several primitives is duplicated), accessors as writeGlb (POSITION min/max each).
// options as in writeGlb (the material goes on every primitive). When the hierarchy cannot be
// written — source.scene empty, face_primitive not one valid entry per face, an instance without
// node, a singular world matrix — the output is writeGlb(mesh, options) and *fallback (when given)
// says why; *fallback is "" when the hierarchy was written. Errors as writeGlb, and
// INVALID_ARGUMENT when options.material_textures is given, the primitives have different
// materials and the hierarchy cannot be written (one primitive could not keep their textures apart).
Result<std::string> writeGlbWithScene(Mesh const& mesh, LoadedMesh const& source,
                                      GltfWriteOptions const& options = {},
                                      std::string* fallback = nullptr);

}  // namespace sigparam
