#include "sigparam/signal/signal_spec.h"

#include <gtest/gtest.h>

#include <limits>

namespace sigparam {
namespace {

TEST(SignalSpec, ParsesTheThreeKinds) {
  auto n = parseSignalSpec("normal");
  ASSERT_TRUE(n.isOk());
  EXPECT_EQ(n->kind, SignalKind::kNormal);
  EXPECT_EQ(n->kindString(), "normal");
  auto c = parseSignalSpec("color");
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ(c->kind, SignalKind::kColor);
  auto a = parseSignalSpec("attribute:_SIGNAL");
  ASSERT_TRUE(a.isOk());
  EXPECT_EQ(a->kind, SignalKind::kAttribute);
  EXPECT_EQ(a->attribute, "_SIGNAL");
  EXPECT_EQ(a->kindString(), "attribute:_SIGNAL");
  auto b = parseSignalSpec("attribute", "_SIGNAL");
  ASSERT_TRUE(b.isOk());
  EXPECT_EQ(b->attribute, "_SIGNAL");
  auto same = parseSignalSpec("attribute:_SIGNAL", "_SIGNAL");
  ASSERT_TRUE(same.isOk());
}

TEST(SignalSpec, RejectsBadKinds) {
  for (char const* bad : {"", "normals", "Normal", "colour", "attribute:", "attributes:_X", "attr:_X"}) {
    auto r = parseSignalSpec(bad);
    ASSERT_FALSE(r.isOk()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
  }
  auto unknown = parseSignalSpec("depth");
  EXPECT_NE(unknown.status().message().find("unknown signal kind 'depth'"), std::string::npos)
      << unknown.status().message();
  auto no_name = parseSignalSpec("attribute");
  ASSERT_FALSE(no_name.isOk());
  EXPECT_NE(no_name.status().message().find("needs an attribute name"), std::string::npos);
  auto conflict = parseSignalSpec("attribute:_A", "_B");
  ASSERT_FALSE(conflict.isOk());
  EXPECT_NE(conflict.status().message().find("conflicts"), std::string::npos);
  EXPECT_FALSE(parseSignalSpec("normal", "_A").isOk());
}

Mesh triangle() {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  return m;
}

TEST(SignalSpec, CheckSourceNamesAttributeAndMesh) {
  Mesh m = triangle();
  auto r = checkSignalSource(*parseSignalSpec("attribute:_FOO"), m, "high-resolution mesh");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("'_FOO'"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("high-resolution mesh"), std::string::npos);

  auto c = checkSignalSource(*parseSignalSpec("color"), m, "target mesh");
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("COLOR_0"), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find("target mesh"), std::string::npos);

  // Normal needs no attribute (computed when absent).
  auto n = checkSignalSource(*parseSignalSpec("normal"), m, "high-resolution mesh");
  ASSERT_TRUE(n.isOk());
  EXPECT_EQ(*n, 3);

  m.attributes["COLOR_0"] = Eigen::MatrixXd::Constant(3, 4, 0.5);  // RGBA: alpha ignored
  auto c4 = checkSignalSource(*parseSignalSpec("color"), m, "target mesh");
  ASSERT_TRUE(c4.isOk());
  EXPECT_EQ(*c4, 3);
  m.attributes["COLOR_0"] = Eigen::MatrixXd::Constant(3, 2, 0.5);
  EXPECT_FALSE(checkSignalSource(*parseSignalSpec("color"), m, "target mesh").isOk());

  m.attributes["_S"] = Eigen::MatrixXd::Zero(3, 2);
  auto s = checkSignalSource(*parseSignalSpec("attribute:_S"), m, "m");
  ASSERT_TRUE(s.isOk());
  EXPECT_EQ(*s, 2);
  m.attributes["_S"] = Eigen::MatrixXd::Zero(3, 5);  // more channels than RGBA
  EXPECT_FALSE(checkSignalSource(*parseSignalSpec("attribute:_S"), m, "m").isOk());
  m.attributes["_S"] = Eigen::MatrixXd::Zero(2, 1);  // wrong row count
  EXPECT_FALSE(checkSignalSource(*parseSignalSpec("attribute:_S"), m, "m").isOk());
  m.attributes["_S"] = Eigen::MatrixXd::Zero(3, 1);
  m.attributes["_S"](1, 0) = std::numeric_limits<double>::quiet_NaN();
  auto nan = checkSignalSource(*parseSignalSpec("attribute:_S"), m, "m");
  ASSERT_FALSE(nan.isOk());
  EXPECT_NE(nan.status().message().find("non-finite"), std::string::npos);
  m.attributes["NORMAL"] = Eigen::MatrixXd::Zero(3, 2);
  EXPECT_FALSE(checkSignalSource(*parseSignalSpec("normal"), m, "m").isOk());
}

TEST(SignalSpec, DefaultEncodings) {
  SignalEncoding n = defaultEncoding(*parseSignalSpec("normal"), 3);
  EXPECT_EQ(n.kind, "normal");
  EXPECT_EQ(n.lo, std::vector<double>(3, -1.0));
  EXPECT_EQ(n.hi, std::vector<double>(3, 1.0));
  SignalEncoding c = defaultEncoding(*parseSignalSpec("color"), 3);
  EXPECT_EQ(c.kind, "color");
  EXPECT_EQ(c.lo, std::vector<double>(3, 0.0));
  EXPECT_EQ(c.hi, std::vector<double>(3, 1.0));
  SignalEncoding a = defaultEncoding(*parseSignalSpec("attribute", "_X"), 2);
  EXPECT_EQ(a.kind, "attribute:_X");
  EXPECT_EQ(a.lo, std::vector<double>(2, 0.0));
  EXPECT_EQ(a.hi, std::vector<double>(2, 1.0));
}

}  // namespace
}  // namespace sigparam
