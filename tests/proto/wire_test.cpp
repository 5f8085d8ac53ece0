// The wire library (proto/convert, headers sigparam/wire/): SHA-256 against known answers, the job
// state names, and the conversions of BakeOptions and Progress to their messages and back.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "proto/bake_options_testing.h"
#include "sigparam/wire/bake_options.h"
#include "sigparam/wire/job_state.h"
#include "sigparam/wire/progress.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::wire {
namespace {

TEST(Wire, Sha256KnownAnswers) {
  // FIPS 180-2 examples.
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Wire, Sha256OfAFileReadInPiecesEqualsTheHashOfItsBytes) {
  std::string path = (std::filesystem::temp_directory_path() / "sigparam-wire-test.bin").string();
  std::string bytes;
  for (int i = 0; i < (3 << 20) + 17; ++i) bytes.push_back(static_cast<char>((i * 131) ^ (i >> 9)));
  std::ofstream(path, std::ios::binary) << bytes;
  auto h = sha256HexOfFile(path);
  std::remove(path.c_str());
  ASSERT_TRUE(h.isOk()) << h.status().toString();
  EXPECT_EQ(*h, sha256Hex(bytes));
  EXPECT_EQ(sha256HexOfFile(path).status().code(), StatusCode::kNotFound);
}

TEST(Wire, IsSha256Hex) {
  EXPECT_TRUE(isSha256Hex(sha256Hex("x")));
  EXPECT_FALSE(isSha256Hex(sha256Hex("x").substr(1)));
  std::string upper = sha256Hex("abc");
  upper[0] = 'B';
  EXPECT_FALSE(isSha256Hex(upper));
  EXPECT_FALSE(isSha256Hex(std::string(64, 'g')));
}

TEST(Wire, JobStateNamesAreTheEnumsWithoutItsPrefix) {
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_UNSPECIFIED), "UNSPECIFIED");
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_QUEUED), "QUEUED");
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_RUNNING), "RUNNING");
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_SUCCEEDED), "SUCCEEDED");
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_FAILED), "FAILED");
  EXPECT_STREQ(jobStateName(v1::JOB_STATE_CANCELLED), "CANCELLED");
  EXPECT_STREQ(jobStateName(static_cast<v1::JobState>(99)), "UNKNOWN");
}

TEST(Wire, BakeOptionsRoundTripAndUnsetFieldsKeepTheDefaults) {
  v1::BakeOptions m;
  toProto(test::unusualOptions(), &m);
  test::expectSameOptions(fromProto(m), test::unusualOptions());
  test::expectSameOptions(fromProto(v1::BakeOptions()), BakeOptions());
}

TEST(Wire, ProgressRoundTrip) {
  Progress p{"param", 0.75, 12, -3.5, "iteration 12"};
  v1::Progress m;
  toProto(p, &m);
  Progress q = fromProto(m);
  EXPECT_EQ(q.stage, p.stage);
  EXPECT_EQ(q.fraction, p.fraction);
  EXPECT_EQ(q.iteration, p.iteration);
  EXPECT_EQ(q.energy, p.energy);
  EXPECT_EQ(q.message, p.message);
}

}  // namespace
}  // namespace sigparam::wire
