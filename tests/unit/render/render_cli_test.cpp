// `stylecast render` and `stylecast eval h36m --plot` end to end on the motion data.
#include <cairo.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;

using stylecast::test::CommandResult;

CommandResult run(const std::string& args) { return stylecast::test::run_stylecast(args); }

/// Width and height of a PNG, {0, 0} when it cannot be read.
std::array<int, 2> png_size(const fs::path& path) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  std::array<int, 2> size{0, 0};
  if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS)
    size = {cairo_image_surface_get_width(s), cairo_image_surface_get_height(s)};
  cairo_surface_destroy(s);
  return size;
}

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(std::string(STYLECAST_BIN_DIR) + "/stylecast")) GTEST_SKIP() << "build/bin/stylecast not built";
    out_ = fs::temp_directory_path() / ("stylecast_render_cli_" + std::to_string(::getpid()) + ".png");
  }
  void TearDown() override { fs::remove(out_); }

  static std::string bandai(const std::string& take) {
    return (stylecast::test::data_dir() / "bandai2" / ("dataset-2_" + take + ".bvh")).string();
  }
  fs::path out_;
};

TEST_F(RenderCli, TwoBvhRowsWithObservedAndGeneratedFrames) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const CommandResult r =
      run("render --bvh " + bandai("walk_normal_001") + " --bvh " + bandai("walk_elderly_001") +
          " --frames 0:90:10 --observed 40 --labels normal,elderly --title Walks --out " + out_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 rows, 9 frames"), std::string::npos) << r.output;
  const auto size = png_size(out_);
  EXPECT_GT(size[0], 500);
  EXPECT_GT(size[1], 300);
}

TEST_F(RenderCli, JsonDescribesTheRowsAndColumns) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const CommandResult r = run("render --json --bvh " + bandai("walk_normal_001") +
                              " --frames 0:30:10 --observed 15 --out " + out_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"frames\":[0,10,20]"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"label\":\"dataset-2_walk_normal_001\""), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"observed_frames\":15"), std::string::npos) << r.output;
}

TEST_F(RenderCli, H36mPoseTextGetsTheBuiltInSkeleton) {
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  const CommandResult r = run("render --txt " + (stylecast::test::data_dir() / "h36m/S5/walking_1.txt").string() +
                              " --frames 0:250:50 --out " + out_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(png_size(out_)[0], 0);
}

TEST_F(RenderCli, FramesBeyondTheMotionNameTheFile) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const CommandResult r =
      run("render --bvh " + bandai("walk_normal_001") + " --frames 0:300:10 --out " + out_.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("dataset-2_walk_normal_001 has 273 frames"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out_));
}

TEST_F(RenderCli, NoMotionIsAUsageError) {
  const CommandResult r = run("render --out " + out_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("give at least one motion"), std::string::npos) << r.output;
}

TEST_F(RenderCli, EvalH36mPlotsTheErrorCurves) {
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  const CommandResult r = run("eval h36m --data " + stylecast::test::data_dir().string() +
                              " --baseline zero-velocity --actions walking --windows 8 -q --plot " + out_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto size = png_size(out_);
  EXPECT_EQ(size[0], 720);
  EXPECT_EQ(size[1], 440);
}

}  // namespace
