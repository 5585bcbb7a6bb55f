// `stylecast bvh info|convert`, run as a user would: the built binary, output captured.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "stylecast/bvh/bvh.hpp"
#include "test_support.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

// Lines numbered for the malformed-file test below.
const char* const kSmallBvh =
    "HIERARCHY\n"                                                                 // 1
    "ROOT Hips\n"                                                                 // 2
    "{\n"                                                                         // 3
    "\tOFFSET 0 90 0\n"                                                           // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "\tJOINT Head\n"                                                              // 6
    "\t{\n"                                                                       // 7
    "\t\tOFFSET 0 60.5 0\n"                                                       // 8
    "\t\tCHANNELS 3 Yrotation Xrotation Zrotation\n"                              // 9
    "\t\tEnd Site\n"                                                              // 10
    "\t\t{\n"                                                                     // 11
    "\t\t\tOFFSET 0 10 0\n"                                                       // 12
    "\t\t}\n"                                                                     // 13
    "\t}\n"                                                                       // 14
    "}\n"                                                                         // 15
    "MOTION\n"                                                                    // 16
    "Frames: 3\n"                                                                 // 17
    "Frame Time: 0.04\n"                                                          // 18
    "1.5 90 -2 10 20 30 -40 50 60\n"                                              // 19
    "1.6 91 -3 11 21 31 -41 51 61\n"                                              // 20
    "1.7 92 -4 12 22 32 -42 52 62.123456\n";                                      // 21

struct CliResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

class BvhCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("stylecast_bvh_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  std::string read(const fs::path& path) const {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  CliResult stylecast(const std::string& args) const {
    const fs::path out = dir_ / "output.log";
    const std::string command =
        "'" + (fs::path(STYLECAST_BIN_DIR) / "stylecast").string() + "' " + args + " > '" + out.string() + "' 2>&1";
    const int status = std::system(command.c_str());
    CliResult result;
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.output = read(out);
    return result;
  }

  std::string quoted(const fs::path& path) const { return "'" + path.string() + "'"; }

  fs::path dir_;
};

TEST_F(BvhCli, InfoJsonDescribesSkeletonChannelsAndTiming) {
  const fs::path file = write("small.bvh", kSmallBvh);
  const CliResult run = stylecast("bvh info " + quoted(file) + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto json = nlohmann::json::parse(run.output);
  EXPECT_EQ(json["file"], file.string());
  EXPECT_EQ(json["joint_count"], 2);
  EXPECT_EQ(json["frame_count"], 3);
  EXPECT_EQ(json["channel_count"], 9);
  EXPECT_DOUBLE_EQ(json["frame_time_s"].get<double>(), 0.04);
  EXPECT_DOUBLE_EQ(json["fps"].get<double>(), 25.0);
  EXPECT_NEAR(json["duration_s"].get<double>(), 0.12, 1e-12);
  EXPECT_EQ(json["translation_joint"], "Hips");
  EXPECT_EQ(json["length_unit"], "cm");
  EXPECT_EQ(json["up_axis"], "Y");
  ASSERT_EQ(json["joints"].size(), 2u);
  const auto& hips = json["joints"][0];
  EXPECT_EQ(hips["index"], 0);
  EXPECT_EQ(hips["name"], "Hips");
  EXPECT_TRUE(hips["parent"].is_null());
  EXPECT_EQ(hips["channels"].size(), 6u);
  EXPECT_EQ(hips["rotation_order"], "ZXY");
  EXPECT_TRUE(hips["end_site"].is_null());
  const auto& head = json["joints"][1];
  EXPECT_EQ(head["parent"], "Hips");
  EXPECT_EQ(head["channels"], nlohmann::json({"Yrotation", "Xrotation", "Zrotation"}));
  EXPECT_EQ(head["rotation_order"], "YXZ");
  EXPECT_EQ(head["offset"], nlohmann::json({0.0, 60.5, 0.0}));
  EXPECT_EQ(head["end_site"], nlohmann::json({0.0, 10.0, 0.0}));
}

TEST_F(BvhCli, InfoTextListsEveryJoint) {
  const CliResult run = stylecast("bvh info " + quoted(write("small.bvh", kSmallBvh)));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("translation joint Hips (0)"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("3 at 0.04 s (25 fps), 0.12 s"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("3: Yrotation Xrotation Zrotation"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("YXZ"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("End Site"), std::string::npos) << run.output;
}

TEST_F(BvhCli, ConvertBvhToBvhKeepsEveryChannel) {
  const fs::path in = write("small.bvh", kSmallBvh);
  const fs::path out = dir_ / "canonical.bvh";
  const CliResult run = stylecast("bvh convert " + quoted(in) + " " + quoted(out));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const bvh::Motion a = bvh::read_file(in);
  const bvh::Motion b = bvh::read_file(out);
  EXPECT_EQ(a.skeleton.joint_names, b.skeleton.joint_names);
  EXPECT_EQ(a.joint_channels, b.joint_channels);
  EXPECT_EIGEN_NEAR(a.channels, b.channels, 1e-4);
  EXPECT_NE(read(out).find("\tJOINT Head\n"), std::string::npos);
}

TEST_F(BvhCli, ConvertBvhToPoseTextAndBackKeepsJointPositions) {
  const fs::path in = write("small.bvh", kSmallBvh);
  const fs::path txt = dir_ / "poses.txt";
  const fs::path txt2 = dir_ / "poses2.txt";
  const fs::path back = dir_ / "back.bvh";
  CliResult run = stylecast("bvh convert " + quoted(in) + " " + quoted(txt));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // 3 frames of 3 + 3 x 2 comma-separated values.
  const std::string text = read(txt);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3);
  EXPECT_EQ(std::count(text.begin(), text.end(), ','), 3 * 8);

  run = stylecast("bvh convert " + quoted(txt) + " " + quoted(txt2));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = stylecast("bvh convert " + quoted(txt2) + " " + quoted(back) + " --skeleton " + quoted(in));
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const bvh::Motion a = bvh::read_file(in);
  const bvh::Motion b = bvh::read_file(back);
  ASSERT_EQ(b.frame_count(), 3);
  EXPECT_EQ(b.joint_channels, a.joint_channels);
  EXPECT_DOUBLE_EQ(b.frame_time_s, 0.04);
  for (int f = 0; f < 3; ++f) EXPECT_EIGEN_NEAR(bvh::joint_positions(b, f), bvh::joint_positions(a, f), 1e-6 * 160);
}

TEST_F(BvhCli, ConvertH36mPoseTextUsesTheBuiltInSkeleton) {
  std::string text;
  for (int f = 0; f < 4; ++f) {
    for (int i = 0; i < 99; ++i) text += (i ? "," : "") + std::to_string(i == 1 ? 900.0 + f : (i % 7 == 0 ? 0.1 : 0.0));
    text += "\n";
  }
  const fs::path out = dir_ / "h36m.bvh";
  const CliResult run = stylecast("bvh convert " + quoted(write("walking_1.txt", text)) + " " + quoted(out));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const bvh::Motion motion = bvh::read_file(out);
  EXPECT_EQ(motion.skeleton.joint_count(), 32);
  EXPECT_EQ(motion.skeleton.joint_names[0], "Hips");
  EXPECT_EQ(motion.frame_count(), 4);
  EXPECT_NEAR(motion.frame_time_s, 0.04, 1e-12);
  EXPECT_NEAR(motion.channels(3, 1), 903.0, 1e-9);
}

TEST_F(BvhCli, MalformedBvhExitsNonZeroNamingFileAndLine) {
  std::string bad = kSmallBvh;
  bad.replace(bad.find("1.6 91 -3 11 21 31 -41 51 61"), 28, "1.6 91 -3 11 21 31 -41 51");
  const fs::path file = write("walk_003.bvh", bad);
  for (const std::string& args :
       {"bvh info " + quoted(file), "bvh convert " + quoted(file) + " " + quoted(dir_ / "o.bvh")}) {
    const CliResult run = stylecast(args);
    EXPECT_EQ(run.exit_code, 1) << run.output;
    EXPECT_NE(run.output.find(file.string() + ":20: expected 9 channel values in frame 2, got 8"), std::string::npos)
        << run.output;
  }
  EXPECT_FALSE(fs::exists(dir_ / "o.bvh"));
}

TEST_F(BvhCli, MalformedPoseTextExitsNonZeroNamingFileAndLine) {
  const fs::path file = write("bad.txt", "0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0\n");
  const CliResult run = stylecast("bvh convert " + quoted(file) + " " + quoted(dir_ / "o.bvh") + " --skeleton " +
                                  quoted(write("small.bvh", kSmallBvh)));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find(file.string() + ":2:"), std::string::npos) << run.output;
}

TEST_F(BvhCli, PoseTextWithoutSkeletonNeedsOne) {
  const fs::path file = write("poses.txt", "0,0,0,0,0,0,0,0,0\n");
  const CliResult run = stylecast("bvh convert " + quoted(file) + " " + quoted(dir_ / "o.bvh"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("has 9 values a line: give --skeleton FILE.bvh"), std::string::npos) << run.output;

  const CliResult mismatch = stylecast("bvh convert " + quoted(file) + " " + quoted(dir_ / "o.bvh") + " --skeleton " +
                                       quoted(write("one_joint.bvh",
                                                    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 "
                                                    "Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 0\n"
                                                    "Frame Time: 0.1\n")));
  EXPECT_EQ(mismatch.exit_code, 1) << mismatch.output;
  EXPECT_NE(mismatch.output.find("(1 joints) needs 6"), std::string::npos) << mismatch.output;
}

TEST_F(BvhCli, UnknownExtensionIsAUsageError) {
  const CliResult run =
      stylecast("bvh convert " + quoted(write("small.bvh", kSmallBvh)) + " " + quoted(dir_ / "out.fbx"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("unknown extension"), std::string::npos) << run.output;
}

TEST_F(BvhCli, MissingFileExitsNonZero) {
  const CliResult run = stylecast("bvh info " + quoted(dir_ / "absent.bvh"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("absent.bvh: cannot open"), std::string::npos) << run.output;
}

TEST_F(BvhCli, BandaiTakeThroughPoseTextAndBack) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const fs::path in = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const fs::path txt = dir_ / "walk.txt";
  const fs::path back = dir_ / "walk.bvh";
  ASSERT_EQ(stylecast("bvh convert " + quoted(in) + " " + quoted(txt)).exit_code, 0);
  const CliResult run = stylecast("bvh convert " + quoted(txt) + " " + quoted(back) + " --skeleton " + quoted(in));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const bvh::Motion a = bvh::read_file(in);
  const bvh::Motion b = bvh::read_file(back);
  ASSERT_EQ(a.frame_count(), b.frame_count());
  for (int f = 0; f < a.frame_count(); f += 7)
    EXPECT_EIGEN_NEAR(bvh::joint_positions(b, f), bvh::joint_positions(a, f),
                      1e-3);  // other joints' 5e-6 cm channel noise
}

}  // namespace
}  // namespace stylecast::tools
