// glTF bytes assembled and taken apart in code, for the mesh tests and the asset generator
// (tests/assets): files, GLB containers, base64. No test framework.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace sigparam::testing {

using nlohmann::json;

inline std::string readFile(std::string const& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void putU32(std::string& s, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
inline uint32_t getU32(std::string const& s, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

// GLB from a JSON document and a BIN payload (both padded to 4 bytes).
inline std::string makeGlb(json const& doc, std::string bin, bool with_bin = true) {
  std::string text = doc.dump();
  text.append((4 - text.size() % 4) % 4, ' ');
  bin.append((4 - bin.size() % 4) % 4, '\0');
  std::string g(12, '\0');
  putU32(g, 0, 0x46546C67);
  putU32(g, 4, 2);
  std::string jh(8, '\0');
  putU32(jh, 0, uint32_t(text.size()));
  putU32(jh, 4, 0x4E4F534A);
  g += jh + text;
  if (with_bin) {
    std::string bh(8, '\0');
    putU32(bh, 0, uint32_t(bin.size()));
    putU32(bh, 4, 0x004E4942);
    g += bh + bin;
  }
  putU32(g, 8, uint32_t(g.size()));
  return g;
}

// Splits a well-formed GLB into its JSON document and BIN payload.
inline void splitGlb(std::string const& glb, json& doc, std::string& bin) {
  uint32_t const jl = getU32(glb, 12);
  doc = json::parse(glb.substr(20, jl));
  bin.clear();
  if (glb.size() > 20 + jl) {
    uint32_t const bl = getU32(glb, 20 + jl);
    bin = glb.substr(20 + jl + 8, bl);
  }
}

inline std::string base64(std::string const& in) {
  static char const* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(t[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    uint32_t v = uint8_t(in[i]) << 16;
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

template <typename T>
void appendRaw(std::string& bin, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  bin.append(b, sizeof(T));
}

}  // namespace sigparam::testing
