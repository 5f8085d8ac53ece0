// Internal to the glTF reader and writer: the one way their messages are worded,
// "<name>: mesh M primitive P: <what> accessor A: <reason>" (docs/FORMAT.md §1).
#pragma once

#include <string>
#include <string_view>

#include "sigparam/util/status.h"

namespace sigparam::gltf {

// s without trailing blanks and newlines, newlines made spaces, cut to n characters ("..." added).
inline std::string shorten(std::string s, size_t n = 300) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  if (s.size() > n) s = s.substr(0, n) + "...";
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s;
}

// Errors about the file `name`: every message starts with it.
class Errors {
 public:
  explicit Errors(std::string_view name) : name_(name) {}
  Status invalid(std::string const& msg) const { return invalidArgument(name_ + ": " + msg); }
  Status exhausted(std::string const& msg) const { return resourceExhausted(name_ + ": " + msg); }
  std::string const& name() const { return name_; }

 private:
  std::string name_;
};

// "mesh M primitive P", the context of every message about a primitive.
inline std::string primitiveContext(int mesh, int primitive) {
  return "mesh " + std::to_string(mesh) + " primitive " + std::to_string(primitive);
}

}  // namespace sigparam::gltf
