#include "stylecast/data/pose_text.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "stylecast/common/error.hpp"
#include "test_support.hpp"

namespace stylecast::data {
namespace {

using kinematics::PoseSequence;

// Runs parse_pose_text expecting an InputError; returns it for checks on line and text.
InputError parse_error(const std::string& text, std::size_t expected_values = 0) {
  try {
    parse_pose_text(text, "poses.txt", expected_values);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return InputError("", "");
}

TEST(PoseText, ParsesFramesRowByRow) {
  const PoseSequence sut = parse_pose_text("1,2,3\n4,5,6\n", "x");
  PoseSequence expected(2, 3);
  expected << 1, 2, 3, 4, 5, 6;
  EXPECT_EIGEN_NEAR(sut, expected, 0.0);
}

TEST(PoseText, ToleratesCrlfTrailingCommasSpacesAndNewlines) {
  const PoseSequence sut = parse_pose_text(" 1.5 , -2e-3,\t+3,\r\n4,5,6 \r\n\r\n\n", "x");
  PoseSequence expected(2, 3);
  expected << 1.5, -2e-3, 3, 4, 5, 6;
  EXPECT_EIGEN_NEAR(sut, expected, 0.0);
}

TEST(PoseText, AcceptsALastLineWithoutNewline) {
  EXPECT_EQ(parse_pose_text("1,2\n3,4", "x").rows(), 2);
}

TEST(PoseText, RoundTripIsExact) {
  std::mt19937 gen(7);
  std::normal_distribution<double> normal(0.0, 3.0);
  PoseSequence poses(13, 99);
  for (Eigen::Index i = 0; i < poses.size(); ++i) poses.data()[i] = normal(gen);
  poses(0, 0) = 0.0;
  poses(0, 1) = -0.0;
  poses(0, 2) = 1e-300;
  poses(0, 3) = -1.7976931348623157e308;
  poses(0, 4) = 0.1;
  const PoseSequence back = parse_pose_text(format_pose_text(poses), "x");
  ASSERT_EQ(back.rows(), poses.rows());
  ASSERT_EQ(back.cols(), poses.cols());
  EXPECT_TRUE((back.array() == poses.array()).all());
}

TEST(PoseText, FileRoundTrip) {
  const auto path = std::filesystem::temp_directory_path() / "stylecast_pose_text_test.txt";
  PoseSequence poses(3, 6);
  poses.setRandom();
  write_pose_text(path, poses);
  const PoseSequence back = read_pose_text(path, 6);
  std::filesystem::remove(path);
  EXPECT_TRUE((back.array() == poses.array()).all());
}

TEST(PoseText, BadNumberNamesLineColumnAndValue) {
  const InputError e = parse_error("1,2,3\n4,x5,6\n");
  EXPECT_EQ(e.source(), "poses.txt");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_EQ(e.message(), "bad number 'x5' in column 2");
  EXPECT_STREQ(e.what(), "poses.txt:2: bad number 'x5' in column 2");
}

TEST(PoseText, NumberWithTrailingGarbageIsBad) {
  const InputError e = parse_error("1,2,3\n4,5,6.0.1\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_EQ(e.message(), "bad number '6.0.1' in column 3");
}

TEST(PoseText, InconsistentColumnCount) {
  const InputError e = parse_error("1,2,3\n4,5,6\n7,8\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.message(), "expected 3 values, got 2");
}

TEST(PoseText, ExpectedValueCountIsCheckedOnTheFirstLine) {
  const InputError e = parse_error("1,2,3\n", 99);
  EXPECT_EQ(e.line(), 1u);
  EXPECT_EQ(e.message(), "expected 99 values, got 3");
}

TEST(PoseText, NonFiniteValues) {
  for (const char* bad : {"nan", "inf", "-inf", "NaN", "1e999"}) {
    const InputError e = parse_error(std::string("0,0\n1,") + bad + "\n");
    EXPECT_EQ(e.line(), 2u) << bad;
    EXPECT_NE(e.message().find(std::string("'") + bad + "'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(parse_error("nan,1\n").message(), "non-finite value 'nan' in column 1");
  EXPECT_EQ(parse_error("1e999,1\n").message(), "value '1e999' out of range in column 1");
}

TEST(PoseText, EmptyValueBetweenCommas) {
  const InputError e = parse_error("1,2,3\n4,,6\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_EQ(e.message(), "empty value in column 2");
}

TEST(PoseText, EmptyInput) {
  for (const char* empty : {"", "\n", "  \r\n\n"}) {
    const InputError e = parse_error(empty);
    EXPECT_EQ(e.line(), 0u);
    EXPECT_EQ(e.message(), "empty file: no frames");
  }
}

TEST(PoseText, BlankLineBetweenFramesIsAnError) {
  const InputError e = parse_error("1,2\n\n3,4\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_EQ(e.message(), "blank line between frames");
}

TEST(PoseText, MissingFileNamesThePath) {
  try {
    read_pose_text("/nonexistent/stylecast/poses.txt");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "/nonexistent/stylecast/poses.txt");
    EXPECT_NE(e.message().find("cannot open"), std::string::npos);
  }
}

TEST(PoseText, ReadsARealH36mFile) {
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  const PoseSequence sut = read_pose_text(test::data_dir() / "h36m/S5/walking_1.txt", 99);
  EXPECT_EQ(sut.rows(), 3000);
  EXPECT_EQ(sut.cols(), 99);
  EXPECT_DOUBLE_EQ(sut(0, 6), 0.1123065);
}

}  // namespace
}  // namespace stylecast::data
