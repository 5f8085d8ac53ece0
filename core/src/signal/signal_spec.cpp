#include "sigparam/signal/signal_spec.h"

#include <cmath>

namespace sigparam {
namespace {

std::string quoted(std::string_view s) {
  std::string q;
  q.reserve(s.size() + 2);
  q.push_back('\'');
  q.append(s);
  q.push_back('\'');
  return q;
}

bool allFinite(Eigen::MatrixXd const& m) { return m.allFinite(); }

}  // namespace

std::string SignalSpec::kindString() const {
  switch (kind) {
    case SignalKind::kNormal: return normal_map ? "normalmap" : "normal";
    case SignalKind::kTexture: return "texture:" + std::to_string(texture);
    case SignalKind::kColor: return "color";
    case SignalKind::kAttribute: return "attribute:" + attribute;
    case SignalKind::kBaseColor: return "basecolor";
    case SignalKind::kEmissive: return "emissive";
    case SignalKind::kOrm: return "orm";
  }
  return "normal";
}

Result<SignalSpec> parseSignalSpec(std::string_view kind, std::string_view name) {
  SignalSpec spec;
  if (kind == "normal" || kind == "normalmap" || kind == "color" || kind == "basecolor" || kind == "emissive" ||
      kind == "orm") {
    if (!name.empty()) {
      return invalidArgument("signal kind " + quoted(kind) + " takes no attribute name (got " +
                             quoted(name) + ")");
    }
    spec.normal_map = kind == "normalmap";
    spec.kind = kind == "normal" || kind == "normalmap" ? SignalKind::kNormal
                : kind == "color"     ? SignalKind::kColor
                : kind == "basecolor" ? SignalKind::kBaseColor
                : kind == "emissive"  ? SignalKind::kEmissive
                                      : SignalKind::kOrm;
    return spec;
  }
  constexpr std::string_view kTexturePrefix = "texture:";
  if (kind.substr(0, kTexturePrefix.size()) == kTexturePrefix) {
    std::string_view const digits = kind.substr(kTexturePrefix.size());
    int index = 0;
    bool ok = !digits.empty() && digits.size() <= 6 && name.empty();
    for (char c : digits) {
      ok = ok && c >= '0' && c <= '9';
      index = index * 10 + (c - '0');
    }
    if (!ok) return invalidArgument("signal kind " + quoted(kind) + ": texture:INDEX needs the index of a texture of the file (0, 1, ...)");
    spec.kind = SignalKind::kTexture;
    spec.texture = index;
    return spec;
  }
  constexpr std::string_view kPrefix = "attribute";
  if (kind.substr(0, kPrefix.size()) == kPrefix) {
    std::string_view rest = kind.substr(kPrefix.size());
    std::string_view inline_name;
    if (!rest.empty()) {
      if (rest[0] != ':') {
        return invalidArgument("unknown signal kind " + quoted(kind) +
                               " (expected \"normal\", \"normalmap\", \"color\", \"basecolor\", \"emissive\", \"orm\", \"texture:INDEX\" or \"attribute:NAME\")");
      }
      inline_name = rest.substr(1);
      if (inline_name.empty()) {
        return invalidArgument("signal kind " + quoted(kind) + " names no attribute after ':'");
      }
    }
    if (!inline_name.empty() && !name.empty() && inline_name != name) {
      return invalidArgument("signal kind " + quoted(kind) + " conflicts with attribute name " +
                             quoted(name));
    }
    std::string_view const n = inline_name.empty() ? name : inline_name;
    if (n.empty()) {
      return invalidArgument(
          "signal kind \"attribute\" needs an attribute name (\"attribute:NAME\" or a name field)");
    }
    spec.kind = SignalKind::kAttribute;
    spec.attribute = std::string(n);
    return spec;
  }
  return invalidArgument("unknown signal kind " + quoted(kind) +
                         " (expected \"normal\", \"normalmap\", \"color\", \"basecolor\", \"emissive\", \"orm\", \"texture:INDEX\" or \"attribute:NAME\")");
}

Result<int> checkSignalSource(SignalSpec const& spec, Mesh const& mesh, std::string_view mesh_label) {
  std::string const where = "the " + std::string(mesh_label);
  auto checkAttr = [&](std::string const& attr, int min_cols, int max_cols) -> Result<int> {
    auto it = mesh.attributes.find(attr);
    if (it == mesh.attributes.end()) {
      return invalidArgument("signal " + quoted(spec.kindString()) + " needs vertex attribute " +
                             quoted(attr) + ", which " + where + " does not have");
    }
    Eigen::MatrixXd const& m = it->second;
    if (m.rows() != mesh.numVertices()) {
      return invalidArgument("vertex attribute " + quoted(attr) + " of " + where + " has " +
                             std::to_string(m.rows()) + " rows for " +
                             std::to_string(mesh.numVertices()) + " vertices");
    }
    if (m.cols() < min_cols || m.cols() > max_cols) {
      return invalidArgument("vertex attribute " + quoted(attr) + " of " + where + " has " +
                             std::to_string(m.cols()) + " components; signal " +
                             quoted(spec.kindString()) + " needs " + std::to_string(min_cols) +
                             (min_cols == max_cols ? "" : " to " + std::to_string(max_cols)));
    }
    if (!allFinite(m)) {
      return invalidArgument("vertex attribute " + quoted(attr) + " of " + where +
                             " has non-finite values");
    }
    return static_cast<int>(m.cols());
  };
  switch (spec.kind) {
    case SignalKind::kNormal: {
      if (!mesh.hasAttribute("NORMAL")) return 3;  // computed from positions
      Result<int> r = checkAttr("NORMAL", 3, 3);
      if (!r) return r.status();
      return 3;
    }
    case SignalKind::kColor: {
      Result<int> r = checkAttr("COLOR_0", 3, 4);
      if (!r) return r.status();
      return 3;  // alpha ignored
    }
    case SignalKind::kAttribute:
      if (spec.attribute.empty()) return invalidArgument("signal \"attribute\" has no attribute name");
      return checkAttr(spec.attribute, 1, kMaxSignalChannels);
    case SignalKind::kBaseColor:
    case SignalKind::kEmissive:
    case SignalKind::kOrm:
    case SignalKind::kTexture:
      return invalidArgument("signal " + quoted(spec.kindString()) + " is read from " + where +
                             "'s glTF material (its textures), not from a vertex attribute");
  }
  return invalidArgument("unknown signal kind");
}

SignalEncoding defaultEncoding(SignalSpec const& spec, int channels) {
  SignalEncoding e;
  e.kind = spec.kindString();
  double const lo = spec.kind == SignalKind::kNormal ? -1.0 : 0.0;
  e.lo.assign(static_cast<size_t>(channels), lo);
  e.hi.assign(static_cast<size_t>(channels), 1.0);
  return e;
}

}  // namespace sigparam
