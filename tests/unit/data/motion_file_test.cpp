#include "stylecast/data/motion_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/pose_text.hpp"
#include "test_support.hpp"

namespace stylecast::data {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

// Two joints, the root's X position = the frame number.
const char* kTwoJointBvh =
    "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n\tJOINT Head\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n"
    "\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 3\nFrame Time: 0.02\n"
    "0 0 0 0 0 0 0 0 0\n1 0 0 0 10 0 0 0 0\n2 0 0 0 20 0 0 0 0\n";

class MotionFileTest : public ::testing::Test {
 protected:
  std::filesystem::path write(const std::string& name, const std::string& text) {
    const auto path = dir_.path() / name;
    std::ofstream(path) << text;
    return path;
  }
  /// An H3.6M-like file: `frames` frames of 99 values, frame f's first value f, one rotation nonzero.
  std::filesystem::path h36m_text(const std::string& name, int frames) {
    kinematics::PoseSequence poses = kinematics::PoseSequence::Zero(frames, kH36mPoseDim);
    for (int f = 0; f < frames; ++f) {
      poses(f, 0) = f;
      poses(f, 6) = 0.1 * (f + 1);
    }
    const auto path = dir_.path() / name;
    write_pose_text(path, poses);
    return path;
  }
  test::TempDir dir_{"stylecast-motion-file-"};
};

TEST_F(MotionFileTest, TheFormatComesFromTheLowerCasedExtension) {
  EXPECT_EQ(motion_format_of("a/walk.BVH"), MotionFormat::kBvh);
  EXPECT_EQ(motion_format_of("walk.Txt"), MotionFormat::kPoseText);
  EXPECT_FALSE(motion_format_of("walk.csv").has_value());
  const auto csv = write("t.CSV", "1,2\n");
  EXPECT_NE(error_of([&] { read_motion(csv); }).find("unknown take format '.csv'"), std::string::npos);
  EXPECT_NE(error_of([&] { read_motion(dir_.path() / "missing.csv"); }).find("no such file"), std::string::npos);
}

TEST_F(MotionFileTest, BvhCarriesItsSkeletonRateAndChannels) {
  const MotionFile m = read_motion(write("walk.bvh", kTwoJointBvh));
  EXPECT_EQ(m.format, MotionFormat::kBvh);
  EXPECT_EQ(m.clip.frame_count(), 3);
  EXPECT_DOUBLE_EQ(m.clip.frame_time_s, 0.02);
  ASSERT_EQ(m.joint_channels.size(), 2u);
  EXPECT_EQ(m.joint_channels[1].size(), 3u);
  EXPECT_DOUBLE_EQ(m.clip.poses(2, 0), 2.0);
}

TEST_F(MotionFileTest, H36mTextIsMappedToOurConventionAndBackWhenWritten) {
  const auto path = h36m_text("walking_1.txt", 6);
  const kinematics::PoseSequence raw = read_pose_text(path);
  const MotionFile all = read_motion(path);
  EXPECT_TRUE(all.h36m_convention);
  EXPECT_EQ(all.clip.skeleton.joint_count(), kH36mJointCount);
  EXPECT_DOUBLE_EQ(all.clip.frame_time_s, kH36mFrameTimeS);
  EXPECT_EIGEN_NEAR(all.clip.poses, h36m_to_canonical(raw), 0.0);
  EXPECT_GT((all.clip.poses - raw).cwiseAbs().maxCoeff(), 1e-3);  // the convention did change something

  MotionReadOptions even;
  even.h36m_even_frames = true;
  const MotionFile halved = read_motion(path, even);
  ASSERT_EQ(halved.clip.frame_count(), 3);
  EXPECT_DOUBLE_EQ(halved.clip.poses(1, 0), 2.0);

  const auto out = dir_.path() / "out.txt";
  write_motion(out, all, all.clip.poses);
  EXPECT_EIGEN_NEAR(read_pose_text(out), raw, 1e-12);
}

TEST_F(MotionFileTest, PoseTextTakesTheLayoutItIsGiven) {
  const auto bvh = write("template.bvh", kTwoJointBvh);
  const auto txt = write("two.txt", "1,2,3,0,0,0,0,0,0\n4,5,6,0,0,0,0,0,0\n");
  MotionReadOptions read;
  read.text_layout = pose_text_layout_of(bvh);
  read.text_fps = 60.0;
  const MotionFile m = read_motion(txt, read);
  EXPECT_FALSE(m.h36m_convention);
  EXPECT_EQ(m.clip.skeleton.joint_count(), 2);
  EXPECT_DOUBLE_EQ(m.clip.frame_time_s, 1.0 / 60.0);
  EXPECT_DOUBLE_EQ(m.clip.poses(1, 2), 6.0);  // as given: no convention mapping
  ASSERT_EQ(m.joint_channels.size(), 2u);

  // BVH out with the template's layout.
  MotionFile as_bvh = m;
  as_bvh.format = MotionFormat::kBvh;
  const auto out = dir_.path() / "out.bvh";
  write_motion(out, as_bvh, m.clip.poses);
  EXPECT_EIGEN_NEAR(read_motion(out).clip.poses, m.clip.poses, 1e-5);
}

TEST_F(MotionFileTest, ErrorsNameTheFileAndWhatIsMissing) {
  const auto nine = write("nine.txt", "1,2,3,4,5,6,7,8,9\n");
  MotionReadOptions hinted;
  hinted.text_layout_hint = "--skeleton FILE.bvh";
  EXPECT_NE(error_of([&] { read_motion(nine, hinted); }).find("nine.txt:1: has 9 values a line: give --skeleton FILE.bvh"),
            std::string::npos);

  MotionReadOptions layout;
  layout.text_layout = pose_text_layout_of(write("template.bvh", kTwoJointBvh));
  const auto six = write("six.txt", "1,2,3,4,5,6\n");
  const std::string e = error_of([&] { read_motion(six, layout); });
  EXPECT_NE(e.find("six.txt:1: has 6 values a line, the skeleton of"), std::string::npos) << e;
  EXPECT_NE(e.find("(2 joints) needs 9"), std::string::npos) << e;
}

TEST(FrameRange, ParsesTheToolsRanges) {
  EXPECT_EQ(FrameRange::parse("0:90:10", "--frames").frames_of(100), (std::vector<int>{0, 10, 20, 30, 40, 50, 60, 70, 80}));
  EXPECT_EQ(FrameRange::parse("3", "--frames").frames_of(10), (std::vector<int>{3}));
  EXPECT_EQ(FrameRange::parse("7:", "--frames").frames_of(10), (std::vector<int>{7, 8, 9}));
  EXPECT_EQ(FrameRange::parse("0:-8", "--frames").frames_of(10), (std::vector<int>{0, 1}));
  EXPECT_EQ(FrameRange::parse("5:50", "--frames").end_for(10), 50);  // beyond: the caller decides
  EXPECT_EQ(FrameRange::parse("5:50", "--frames").frames_of(10).size(), 5u);
  EXPECT_NE(error_of([] { FrameRange::parse("1:2:3:4", "--frames"); }).find("--frames: '1:2:3:4' is not a:b:step"),
            std::string::npos);
  EXPECT_NE(error_of([] { FrameRange::parse("a:b", "--frames"); }).find("is not a:b:step"), std::string::npos);
  EXPECT_NE(error_of([] { FrameRange::parse("0:9:0", "--frames"); }).find("the step must be positive"), std::string::npos);
  EXPECT_NE(error_of([] { FrameRange::parse("-1:9", "--frames"); }).find("must not be negative"), std::string::npos);
}

}  // namespace
}  // namespace stylecast::data
