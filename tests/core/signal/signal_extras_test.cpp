// asset.extras.signal: the writer bake() uses and the reader eval uses, against each other and
// against hand-written extras of every allowed form (docs/FORMAT.md §4).
#include "sigparam/signal/signal_extras.h"

#include <gtest/gtest.h>

#include <limits>

namespace sigparam {
namespace {

TEST(SignalExtras, WhatIsWrittenReadsBack) {
  SignalSpec spec = *parseSignalSpec("attribute:_SIGNAL");
  SignalEncoding enc;
  enc.lo = {-2, 0, 0.5};
  enc.hi = {2, 1, 0.75};
  std::string const json = writeSignalExtras(spec, enc, {"texture.png", "", -1});
  EXPECT_EQ(json,
            R"({"signal":{"hi":[2.0,1.0,0.75],"kind":"attribute:_SIGNAL","lo":[-2.0,0.0,0.5],)"
            R"("texture":"texture.png"}})");
  auto read = readSignalExtras(json);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  ASSERT_TRUE(read->has_value());
  SignalExtras const& x = **read;
  EXPECT_EQ(x.spec.kind, SignalKind::kAttribute);
  EXPECT_EQ(x.spec.attribute, "_SIGNAL");
  EXPECT_EQ(x.texture, "texture.png");
  auto decoded = declaredEncoding(x, x.spec, 3);
  ASSERT_TRUE(decoded.isOk()) << decoded.status().toString();
  EXPECT_EQ(decoded->lo, enc.lo);
  EXPECT_EQ(decoded->hi, enc.hi);
  EXPECT_EQ(decoded->kind, "attribute:_SIGNAL");
}

// normal_space and image (docs/FORMAT.md §4): written and read back; absent is object space and no
// embedded image; malformed values and a normal space on another kind are refused by name.
TEST(SignalExtras, NormalSpaceAndEmbeddedImage) {
  SignalSpec const normal = *parseSignalSpec("normal");
  std::string const json = writeSignalExtras(normal, defaultEncoding(normal, 3), {"texture.png", "tangent", 0});
  EXPECT_NE(json.find(R"("image":0)"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("normal_space":"tangent")"), std::string::npos) << json;
  auto read = readSignalExtras(json);
  ASSERT_TRUE(read.isOk() && read->has_value()) << read.status().toString();
  EXPECT_EQ((*read)->normal_space, "tangent");
  EXPECT_EQ((*read)->image, 0);
  auto old = readSignalExtras(R"({"signal":{"kind":"normal","texture":"texture.png"}})");
  ASSERT_TRUE(old.isOk() && old->has_value());
  EXPECT_EQ((*old)->normal_space, "");
  EXPECT_EQ((*old)->image, -1);
  for (char const* bad : {R"({"signal":{"normal_space":"world"}})", R"({"signal":{"normal_space":1}})",
                          R"({"signal":{"kind":"color","normal_space":"tangent"}})", R"({"signal":{"image":-1}})",
                          R"({"signal":{"image":"0"}})"}) {
    auto r = readSignalExtras(bad);
    ASSERT_FALSE(r.isOk()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_TRUE(r.status().message().find("normal_space") != std::string::npos ||
                r.status().message().find("image") != std::string::npos)
        << r.status().message();
  }
}

// "transfer" (docs/FORMAT.md §4): "srgb" is written for an sRGB encoding and read back into
// declaredEncoding; absent or "linear" is linear; anything else is refused.
TEST(SignalExtras, SrgbTransfer) {
  SignalSpec const color = *parseSignalSpec("color");
  SignalEncoding enc = defaultEncoding(color, 3);
  enc.srgb = true;
  std::string const json = writeSignalExtras(color, enc, {"texture.png", "", 0});
  EXPECT_NE(json.find(R"("transfer":"srgb")"), std::string::npos) << json;
  auto read = readSignalExtras(json);
  ASSERT_TRUE(read.isOk() && read->has_value()) << read.status().toString();
  auto decoded = declaredEncoding(**read, color, 3);
  ASSERT_TRUE(decoded.isOk());
  EXPECT_TRUE(decoded->srgb);
  for (char const* linear : {R"({"signal":{"kind":"color"}})", R"({"signal":{"kind":"color","transfer":"linear"}})"}) {
    auto r = readSignalExtras(linear);
    ASSERT_TRUE(r.isOk() && r->has_value()) << linear;
    EXPECT_FALSE(declaredEncoding(**r, color, 3)->srgb) << linear;
  }
  auto bad = readSignalExtras(R"({"signal":{"kind":"color","transfer":"gamma"}})");
  ASSERT_FALSE(bad.isOk());
  EXPECT_NE(bad.status().message().find("transfer"), std::string::npos);
  EXPECT_EQ(writeSignalExtras(color, defaultEncoding(color, 3), {}).find("transfer"), std::string::npos);
}

TEST(SignalExtras, AbsentSignalAndAbsentRangesGiveTheDefaults) {
  for (char const* none : {"", "{}", R"({"author":"x"})"}) {
    auto r = readSignalExtras(none);
    ASSERT_TRUE(r.isOk()) << none;
    EXPECT_FALSE(r->has_value()) << none;
  }
  auto r = readSignalExtras(R"({"signal":{"kind":"color"}})");
  ASSERT_TRUE(r.isOk() && r->has_value());
  auto enc = declaredEncoding(**r, (*r)->spec, 3);
  ASSERT_TRUE(enc.isOk());
  EXPECT_EQ(enc->lo, std::vector<double>(3, 0.0));
  EXPECT_EQ(enc->hi, std::vector<double>(3, 1.0));
  EXPECT_TRUE((*r)->texture.empty());
  // kind "attribute" with the name in a separate member; one number for every channel.
  auto s = readSignalExtras(R"({"signal":{"kind":"attribute","name":"_S","lo":-4,"hi":4}})");
  ASSERT_TRUE(s.isOk() && s->has_value()) << s.status().toString();
  EXPECT_EQ((*s)->spec.kindString(), "attribute:_S");
  auto e2 = declaredEncoding(**s, (*s)->spec, 2);
  ASSERT_TRUE(e2.isOk());
  EXPECT_EQ(e2->lo, std::vector<double>(2, -4.0));
  EXPECT_EQ(e2->hi, std::vector<double>(2, 4.0));
  // No kind: a normal map.
  auto n = readSignalExtras(R"({"signal":{}})");
  ASSERT_TRUE(n.isOk() && n->has_value());
  EXPECT_EQ((*n)->spec.kind, SignalKind::kNormal);
}

TEST(SignalExtras, MalformedMembersAreRefusedByName) {
  struct Case {
    char const* json;
    char const* names;
  } const cases[] = {
      {R"({"signal":3})", "asset.extras.signal:"},
      {R"({"signal":{"kind":7}})", "asset.extras.signal.kind"},
      {R"({"signal":{"kind":"depth"}})", "asset.extras.signal.kind"},
      {R"({"signal":{"kind":"normal","name":"_X"}})", "asset.extras.signal.kind"},
      {R"({"signal":{"lo":"low"}})", "asset.extras.signal.lo"},
      {R"({"signal":{"hi":[1,"x",1]}})", "asset.extras.signal.hi"},
      {R"({"signal":{"hi":[]}})", "asset.extras.signal.hi"},
      {R"({"signal":{"texture":1}})", "asset.extras.signal.texture"},
      {R"({"signal":)", "asset.extras"},
  };
  for (Case const& c : cases) {
    auto r = readSignalExtras(c.json);
    ASSERT_FALSE(r.isOk()) << c.json;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << c.json;
    EXPECT_NE(r.status().message().find(c.names), std::string::npos)
        << c.json << ": " << r.status().message();
  }
}

TEST(SignalExtras, DeclaredRangesMustFitTheChannelsAndBeNonEmpty) {
  SignalExtras x;
  x.lo = {0, 0};
  auto wrong_count = declaredEncoding(x, x.spec, 3);
  ASSERT_FALSE(wrong_count.isOk());
  EXPECT_NE(wrong_count.status().message().find("asset.extras.signal.lo"), std::string::npos);
  SignalExtras flat;
  flat.lo = {0.25};
  flat.hi = {0.25};
  auto empty = declaredEncoding(flat, flat.spec, 3);
  ASSERT_FALSE(empty.isOk());
  EXPECT_NE(empty.status().message().find("hi equals lo"), std::string::npos);
  SignalExtras nan;
  nan.hi = {std::numeric_limits<double>::quiet_NaN()};
  EXPECT_FALSE(declaredEncoding(nan, nan.spec, 3).isOk());
}

// One atlas per material: "slot" and "atlas_per" are written and read back; atlas_per "material"
// without a slot (what names each part's texture) and unknown values are refused by name.
TEST(SignalExtras, AtlasPerMaterialNamesTheSlot) {
  SignalSpec const normal = *parseSignalSpec("normal");
  SignalStorage storage;
  storage.normal_space = "tangent";
  storage.slot = "normal";
  storage.atlas_per = "material";
  std::string const json = writeSignalExtras(normal, defaultEncoding(normal, 3), storage);
  auto read = readSignalExtras(json);
  ASSERT_TRUE(read.isOk() && read->has_value()) << read.status().toString();
  EXPECT_EQ((*read)->slot, "normal");
  EXPECT_EQ((*read)->atlas_per, "material");
  EXPECT_EQ((*read)->texture, "");
  for (char const* bad : {R"({"signal":{"atlas_per":"material"}})", R"({"signal":{"atlas_per":"part","slot":"normal"}})",
                          R"({"signal":{"slot":"albedo"}})", R"({"signal":{"slot":3}})",
                          R"({"signal":{"atlas_per":"material","slot":"none"}})"}) {
    auto r = readSignalExtras(bad);
    ASSERT_FALSE(r.isOk()) << bad;
    EXPECT_TRUE(r.status().message().find("asset.extras.signal.slot") != std::string::npos ||
                r.status().message().find("asset.extras.signal.atlas_per") != std::string::npos)
        << r.status().message();
  }
}

}  // namespace
}  // namespace sigparam
