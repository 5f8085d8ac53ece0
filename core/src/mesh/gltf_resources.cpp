#include "gltf_resources.h"

#include "gltf_json_checks.h"
#include "gltf_uri.h"

namespace sigparam::gltf {
namespace {

// The bytes of a data: URI (base64) through tinygltf's decoder; with check_size, exactly `size`.
bool decodeDataUri(std::string const& uri, std::vector<unsigned char>& out, size_t size, bool check_size) {
  std::string mime;
  return tinygltf::DecodeDataURI(&out, mime, uri, size, check_size);
}

bool fsFileExists(std::string const&, void*) { return false; }
std::string fsExpand(std::string const& path, void*) { return path; }
bool fsRead(std::vector<unsigned char>*, std::string* err, std::string const& path, void*) {
  if (err) *err += "external file refused: " + path + "\n";
  return false;
}
bool fsWrite(std::string* err, std::string const&, std::vector<unsigned char> const&, void*) {
  if (err) *err += "writing refused\n";
  return false;
}
bool refuseImage(tinygltf::Image*, int, std::string* err, std::string*, int, int,
                 unsigned char const*, int, void*) {
  if (err) *err += "image decoding is disabled\n";
  return false;
}

}  // namespace

Status loadBuffers(GltfDocument const& doc, GltfLoadOptions const& o, Errors const& e,
                   std::vector<tinygltf::Buffer>& buffers) {
  json const& list = arrayOrEmpty(doc.root, "buffers");
  buffers.assign(list.size(), tinygltf::Buffer{});
  for (size_t i = 0; i < list.size(); ++i) {
    json const& b = list[i];
    std::string const where = "buffer " + std::to_string(i);
    size_t const length = b.at("byteLength").get<size_t>();
    std::vector<unsigned char>& data = buffers[i].data;
    if (isMeshoptFallback(b)) continue;  // no data: its views are decoded (gltf_meshopt)
    auto const uri = b.find("uri");
    if (uri == b.end()) {  // prevalidateJson: buffer 0 of a GLB, within its BIN chunk
      auto const* bin = reinterpret_cast<unsigned char const*>(doc.glb.bin.data());
      data.assign(bin, bin + length);
      continue;
    }
    std::string const u = uri->get<std::string>();
    buffers[i].uri = u;
    if (isDataUri(u)) {
      if (!decodeDataUri(u, data, length, true))
        return e.invalid(where + ": data URI not decoded, or not of byteLength " + std::to_string(length) +
                         " bytes (base64 of application/octet-stream or application/gltf-buffer)");
      continue;
    }
    std::string bytes;
    if (Status s = readLocalFile(o.base_dir, u, where, e, bytes); !s) return s;
    if (bytes.size() < length)
      return e.invalid(where + ": URI '" + shorten(u, 80) + "' holds " + std::to_string(bytes.size()) +
                       " bytes, fewer than its byteLength " + std::to_string(length));
    data.assign(bytes.begin(), bytes.begin() + std::ptrdiff_t(length));
  }
  return Status::ok();
}

Status loadImages(json const& images, tinygltf::Model const& model, GltfLoadOptions const& o,
                  Errors const& e, LoadedMesh& out) {
  for (size_t i = 0; i < images.size(); ++i) {
    json const& im = images[i];
    GltfImageInfo info;
    if (auto u = im.find("uri"); u != im.end()) info.uri = u->get<std::string>();
    if (auto mt = im.find("mimeType"); mt != im.end()) info.mime_type = mt->get<std::string>();
    std::string const where = "image " + std::to_string(i);
    if (o.load_images) {
      if (auto bv = im.find("bufferView"); bv != im.end()) {
        int const v = bv->get<int>();
        if (size_t(v) >= model.bufferViews.size())
          return e.invalid(where + ": missing bufferView " + std::to_string(v));
        auto const& view = model.bufferViews[size_t(v)];
        auto const& buf = model.buffers[size_t(view.buffer)].data;
        info.bytes.assign(reinterpret_cast<char const*>(buf.data()) + view.byteOffset, view.byteLength);
      } else if (isDataUri(info.uri)) {
        std::vector<unsigned char> data;
        if (!decodeDataUri(info.uri, data, 0, false)) return e.invalid(where + ": malformed data URI");
        info.bytes.assign(data.begin(), data.end());
        if (info.mime_type.empty()) info.mime_type = info.uri.substr(5, info.uri.find(';') - 5);
        info.uri.clear();
      } else if (!info.uri.empty()) {
        Status s = readLocalFile(o.base_dir, info.uri, where, e, info.bytes);
        if (s.code() == StatusCode::kNotFound) {
          out.warnings.push_back(where + ": could not read '" + shorten(info.uri, 80) + "'");
          info.bytes.clear();
        } else if (!s) {
          return s;
        }
      }
    }
    out.images.push_back(std::move(info));
  }
  return Status::ok();
}

void disableTinyGltfIo(tinygltf::TinyGLTF& loader) {
  tinygltf::FsCallbacks fs{};
  fs.FileExists = &fsFileExists;
  fs.ExpandFilePath = &fsExpand;
  fs.ReadWholeFile = &fsRead;
  fs.WriteWholeFile = &fsWrite;
  fs.user_data = nullptr;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(&refuseImage, nullptr);
}

}  // namespace sigparam::gltf
