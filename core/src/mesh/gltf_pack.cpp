#include "sigparam/mesh/gltf_pack.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include "glb_container.h"
#include "gltf_document.h"
#include "gltf_json_checks.h"
#include "gltf_uri.h"

namespace sigparam {
namespace {

using gltf::json;

// The MIME type of an image file: from its signature, else from its extension; "" when neither
// says.
std::string imageMimeType(std::string const& bytes, std::string const& uri) {
  auto starts = [&](std::string_view sig, size_t at = 0) {
    return bytes.size() >= at + sig.size() && std::string_view(bytes).substr(at, sig.size()) == sig;
  };
  if (starts("\x89PNG\r\n\x1a\n")) return "image/png";
  if (starts("\xFF\xD8\xFF")) return "image/jpeg";
  if (starts("RIFF") && starts("WEBP", 8)) return "image/webp";
  if (starts("\xABKTX 20\xBB\r\n\x1A\n")) return "image/ktx2";
  std::string ext = std::filesystem::path(gltf::percentDecode(uri)).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static std::map<std::string, std::string> const kByExtension = {
      {".png", "image/png"}, {".jpg", "image/jpeg"}, {".jpeg", "image/jpeg"},
      {".webp", "image/webp"}, {".ktx2", "image/ktx2"}};
  auto it = kByExtension.find(ext);
  return it == kByExtension.end() ? std::string() : it->second;
}

void pad4(std::string& bin) { bin.append((4 - bin.size() % 4) % 4, '\0'); }

// A buffer reference (obj["buffer"], obj["byteOffset"]) moved to the buffer's new place.
void moveReference(json& obj, std::vector<int> const& new_index, std::vector<int64_t> const& base) {
  auto b = obj.find("buffer");
  if (b == obj.end() || !b->is_number_integer()) return;
  int64_t const old = b->get<int64_t>();
  if (old < 0 || size_t(old) >= new_index.size()) return;  // the loader reports it
  *b = new_index[size_t(old)];
  if (base[size_t(old)] > 0) obj["byteOffset"] = obj.value("byteOffset", int64_t(0)) + base[size_t(old)];
}

}  // namespace

Result<std::string> packGltf(std::string_view bytes, std::string const& base_dir, std::string_view name) {
  gltf::Errors const e(name.empty() ? std::string_view("gltf") : name);
  std::vector<std::string> warnings;
  gltf::GltfDocument doc;
  if (Status s = gltf::readGltfDocument(bytes, e, warnings, doc); !s) return s;
  if (Status s = gltf::prevalidateJson(doc, e); !s) return s;
  json& root = doc.root;

  // Which buffers go into the BIN chunk: the GLB's own and every file.
  json& buffers = root.contains("buffers") ? root["buffers"] : (root["buffers"] = json::array());
  size_t const nb = buffers.size();
  std::vector<char> merged(nb, 0);
  bool names_a_file = false;
  for (size_t i = 0; i < nb; ++i) {
    json& b = buffers[i];
    auto uri = b.find("uri");
    if (gltf::isMeshoptFallback(b)) {
      if (uri != b.end() && !gltf::isDataUri(uri->get<std::string>())) {
        b.erase("uri");  // its bytes are decoded, never read
        names_a_file = true;
      }
    } else if (uri == b.end()) {
      merged[i] = 1;  // the GLB's BIN chunk (prevalidateJson: buffer 0 of a GLB)
    } else if (!gltf::isDataUri(uri->get<std::string>())) {
      merged[i] = 1;
      names_a_file = true;
    }
  }
  json& images = root.contains("images") ? root["images"] : (root["images"] = json::array());
  bool image_files = false;
  for (auto const& im : images)
    if (auto u = im.find("uri"); u != im.end() && !gltf::isDataUri(u->get<std::string>())) image_files = true;
  if (!names_a_file && !image_files) return std::string(bytes);
  bool const has_bin = image_files || std::find(merged.begin(), merged.end(), 1) != merged.end();

  // Buffer 0 is the BIN chunk; the buffers that stay (data: URIs, meshopt fallbacks) follow in
  // their order.
  std::string bin;
  std::vector<int64_t> base(nb, 0);
  std::vector<int> new_index(nb, 0);
  json out_buffers = json::array();
  if (has_bin) out_buffers.push_back(json::object());  // its byteLength is set at the end
  for (size_t i = 0; i < nb; ++i) {
    json& b = buffers[i];
    if (!merged[i]) {
      new_index[i] = static_cast<int>(out_buffers.size());
      out_buffers.push_back(std::move(b));
      continue;
    }
    std::string const where = "buffer " + std::to_string(i);
    size_t const length = b.at("byteLength").get<size_t>();
    pad4(bin);
    base[i] = int64_t(bin.size());
    if (auto uri = b.find("uri"); uri == b.end()) {
      bin.append(doc.glb.bin.data(), length);
    } else {
      std::string file;
      if (Status s = gltf::readLocalFile(base_dir, uri->get<std::string>(), where, e, file); !s) return s;
      if (file.size() < length)
        return e.invalid(where + ": URI '" + gltf::shorten(uri->get<std::string>(), 80) + "' holds " +
                         std::to_string(file.size()) + " bytes, fewer than its byteLength " +
                         std::to_string(length));
      bin.append(file, 0, length);
    }
  }

  json& views = root.contains("bufferViews") ? root["bufferViews"] : (root["bufferViews"] = json::array());
  for (json& v : views) {
    moveReference(v, new_index, base);
    if (auto ext = v.find("extensions"); ext != v.end() && ext->is_object())
      if (auto m = ext->find("EXT_meshopt_compression"); m != ext->end() && m->is_object())
        moveReference(*m, new_index, base);
  }
  for (size_t i = 0; i < images.size(); ++i) {
    json& im = images[i];
    auto u = im.find("uri");
    if (u == im.end() || gltf::isDataUri(u->get<std::string>())) continue;
    std::string const uri = u->get<std::string>();
    std::string const where = "image " + std::to_string(i);
    std::string file;
    if (Status s = gltf::readLocalFile(base_dir, uri, where, e, file); !s) return s;
    std::string mime = imageMimeType(file, uri);
    if (mime.empty()) mime = im.value("mimeType", std::string());
    if (mime.empty())
      return e.invalid(where + ": URI '" + gltf::shorten(uri, 80) +
                       "': neither its bytes nor its extension tell its MIME type (PNG, JPEG, WebP, KTX2)");
    pad4(bin);
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", file.size()}});
    bin += file;
    im.erase("uri");
    im["bufferView"] = views.size() - 1;
    im["mimeType"] = mime;
  }
  pad4(bin);
  if (has_bin) out_buffers[0]["byteLength"] = bin.size();
  root["buffers"] = std::move(out_buffers);
  for (char const* key : {"buffers", "images", "bufferViews"})
    if (root[key].empty()) root.erase(key);
  return gltf::assembleGlb(root.dump(-1, ' ', false, json::error_handler_t::replace), bin, has_bin, e.name());
}

}  // namespace sigparam
