#include "sigparam/signal/signal_extras.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <nlohmann/json.hpp>

namespace sigparam {
namespace {

using nlohmann::json;

Status readNumbers(json const& sig, char const* key, std::vector<double>& out) {
  if (!sig.contains(key)) return Status::ok();
  json const& v = sig[key];
  if (v.is_number()) {
    out.assign(1, v.get<double>());
    return Status::ok();
  }
  if (!v.is_array() || v.empty()) {
    return invalidArgument(std::string("asset.extras.signal.") + key +
                           ": needs a number or an array of numbers");
  }
  out.clear();
  for (json const& x : v) {
    if (!x.is_number()) {
      return invalidArgument(std::string("asset.extras.signal.") + key + ": not a number");
    }
    out.push_back(x.get<double>());
  }
  return Status::ok();
}

Result<std::vector<double>> perChannel(std::vector<double> const& declared,
                                       std::vector<double> const& fallback, char const* key) {
  if (declared.empty()) return fallback;
  if (declared.size() == 1) return std::vector<double>(fallback.size(), declared[0]);
  if (declared.size() != fallback.size()) {
    return invalidArgument(std::string("asset.extras.signal.") + key + ": needs one number or one per channel (" +
                           std::to_string(fallback.size()) + "), got " +
                           std::to_string(declared.size()));
  }
  return declared;
}

}  // namespace

std::string writeSignalExtras(SignalSpec const& spec, SignalEncoding const& encoding,
                              SignalStorage const& storage) {
  json sig;
  sig["kind"] = spec.kindString();
  sig["lo"] = encoding.lo;
  sig["hi"] = encoding.hi;
  if (encoding.srgb) sig["transfer"] = "srgb";
  if (!storage.texture.empty()) sig["texture"] = storage.texture;
  if (!storage.normal_space.empty()) sig["normal_space"] = storage.normal_space;
  if (storage.image >= 0) sig["image"] = storage.image;
  if (storage.max_distance >= 0) sig["max_distance"] = storage.max_distance;
  if (!storage.slot.empty()) sig["slot"] = storage.slot;
  if (!storage.atlas_per.empty()) sig["atlas_per"] = storage.atlas_per;
  json extras;
  extras["signal"] = sig;
  return extras.dump();
}

Result<std::optional<SignalExtras>> readSignalExtras(std::string_view asset_extras_json, std::string_view map) {
  if (asset_extras_json.empty() && map.empty()) return std::optional<SignalExtras>();
  json const extras = asset_extras_json.empty() ? json::object()
                                                : json::parse(asset_extras_json, nullptr, /*allow_exceptions=*/false);
  if (extras.is_discarded()) return invalidArgument("asset.extras: not valid JSON");
  json const* chosen = nullptr;
  if (!map.empty()) {  // one of asset.extras.maps, by its kind
    if (!extras.is_object() || !extras.contains("maps") || !extras["maps"].is_array())
      return invalidArgument("asset.extras.maps: none (the result holds one map, asset.extras.signal)");
    std::string kinds;
    for (json const& m : extras["maps"]) {
      if (!m.is_object()) return invalidArgument("asset.extras.maps: an entry is not an object");
      if (m.contains("kind") && !m["kind"].is_string()) return invalidArgument("asset.extras.maps: a kind is not a string");
      std::string kind = m.value("kind", std::string("normal"));
      if (m.contains("name") && m["name"].is_string()) kind += ":" + m["name"].get<std::string>();
      if (kind == map) chosen = &m;
      kinds += (kinds.empty() ? "" : ", ") + kind;
    }
    if (!chosen) return invalidArgument("asset.extras.maps: no map '" + std::string(map) + "' (the result has " + kinds + ")");
  } else {
    if (!extras.is_object() || !extras.contains("signal")) return std::optional<SignalExtras>();
    chosen = &extras["signal"];
  }
  json const& sig = *chosen;
  if (!sig.is_object()) return invalidArgument("asset.extras.signal: not an object");
  SignalExtras out;
  std::string kind = "normal", name;
  if (sig.contains("kind")) {
    if (!sig["kind"].is_string()) return invalidArgument("asset.extras.signal.kind: not a string");
    kind = sig["kind"].get<std::string>();
  }
  if (sig.contains("name")) {
    if (!sig["name"].is_string()) return invalidArgument("asset.extras.signal.name: not a string");
    name = sig["name"].get<std::string>();
  }
  Result<SignalSpec> spec = parseSignalSpec(kind, name);
  if (!spec) return invalidArgument("asset.extras.signal.kind: " + spec.status().message());
  out.spec = *spec;
  if (Status s = readNumbers(sig, "lo", out.lo); !s) return s;
  if (Status s = readNumbers(sig, "hi", out.hi); !s) return s;
  if (sig.contains("texture")) {
    if (!sig["texture"].is_string()) return invalidArgument("asset.extras.signal.texture: not a string");
    out.texture = sig["texture"].get<std::string>();
  }
  if (sig.contains("normal_space")) {
    json const& ns = sig["normal_space"];
    if (!ns.is_string() || (ns != "tangent" && ns != "object"))
      return invalidArgument("asset.extras.signal.normal_space: not \"tangent\" or \"object\"");
    if (out.spec.kind != SignalKind::kNormal)
      return invalidArgument("asset.extras.signal.normal_space: given for a " + out.spec.kindString() + " signal");
    out.normal_space = ns.get<std::string>();
  }
  if (sig.contains("transfer")) {
    json const& tf = sig["transfer"];
    if (!tf.is_string() || (tf != "srgb" && tf != "linear"))
      return invalidArgument("asset.extras.signal.transfer: not \"srgb\" or \"linear\"");
    out.srgb = tf == "srgb";
  }
  if (sig.contains("image")) {
    json const& im = sig["image"];
    if (!im.is_number_integer() || im.get<int64_t>() < 0 || im.get<int64_t>() > 1'000'000)
      return invalidArgument("asset.extras.signal.image: not an image index");
    out.image = im.get<int>();
  }
  if (sig.contains("max_distance")) {
    json const& d = sig["max_distance"];
    if (!d.is_number() || !std::isfinite(d.get<double>()) || d.get<double>() < 0)
      return invalidArgument("asset.extras.signal.max_distance: not a distance >= 0");
    out.max_distance = d.get<double>();
  }
  static char const* const kSlots[] = {"none", "normal", "base-color", "emissive", "occlusion", "metallic-roughness", "orm"};
  if (sig.contains("slot")) {
    json const& sl = sig["slot"];
    if (!sl.is_string() || std::find(std::begin(kSlots), std::end(kSlots), sl.get<std::string>()) == std::end(kSlots))
      return invalidArgument("asset.extras.signal.slot: not a material slot (none, normal, base-color, emissive, "
                             "occlusion, metallic-roughness or orm)");
    out.slot = sl.get<std::string>();
  }
  if (sig.contains("atlas_per")) {
    json const& ap = sig["atlas_per"];
    if (!ap.is_string() || (ap != "scene" && ap != "material"))
      return invalidArgument("asset.extras.signal.atlas_per: not \"scene\" or \"material\"");
    out.atlas_per = ap.get<std::string>();
    if (out.atlas_per == "material" && (out.slot.empty() || out.slot == "none"))
      return invalidArgument("asset.extras.signal.atlas_per: \"material\" needs the slot that names each material's texture");
  }
  return std::optional<SignalExtras>(std::move(out));
}

Result<SignalEncoding> declaredEncoding(SignalExtras const& extras, SignalSpec const& spec,
                                        int channels) {
  SignalEncoding enc = defaultEncoding(spec, channels);
  Result<std::vector<double>> lo = perChannel(extras.lo, enc.lo, "lo");
  if (!lo) return lo.status();
  Result<std::vector<double>> hi = perChannel(extras.hi, enc.hi, "hi");
  if (!hi) return hi.status();
  for (int c = 0; c < channels; ++c) {
    double const l = (*lo)[c], h = (*hi)[c];
    if (!std::isfinite(l) || !std::isfinite(h)) {
      return invalidArgument("asset.extras.signal: lo/hi not finite in channel " + std::to_string(c));
    }
    if (h == l) return invalidArgument("asset.extras.signal: hi equals lo in channel " + std::to_string(c));
  }
  enc.lo = std::move(*lo);
  enc.hi = std::move(*hi);
  enc.srgb = extras.srgb;
  return enc;
}

}  // namespace sigparam
