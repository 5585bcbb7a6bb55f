// `stylecast eval bvh`, run as a user would: Bandai-Namco takes through the shipped locomotion
// model, the table and the JSON; a take on another skeleton is refused with its path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/kinematics/retarget.hpp"
#include "stylecast_cli.hpp"
#include "test_support.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(EvalBvhCli, TheModelBeatsZeroVelocityOnTakesAndTheJsonNamesMpjpeByHorizon) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const fs::path take = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const fs::path json = fs::temp_directory_path() / ("stylecast_eval_bvh_" + std::to_string(::getpid()) + ".json");
  const auto run = test::run_stylecast("eval bvh '" + take.string() + "' --model '" + model.string() + "' --windows 16 --json '" +
                                       json.string() + "' -q");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("16 windows from 1 takes"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("| zero-velocity |"), std::string::npos) << run.output;
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  fs::remove(json);
  ASSERT_EQ(j["methods"].size(), 2u);
  EXPECT_EQ(j["methods"][0]["method"], "model bandai-locomotion");
  EXPECT_EQ(j["methods"][1]["method"], "zero-velocity");
  for (const char* ms : {"100", "200", "500", "1000"}) {
    const double model_mm = j["methods"][0]["mpjpe_mm"][ms], zero_mm = j["methods"][1]["mpjpe_mm"][ms];
    EXPECT_GT(model_mm, 0.0) << ms;
    EXPECT_LT(model_mm, zero_mm) << ms << " ms";
  }
  EXPECT_EQ(j["methods"][0]["frames_ahead"]["1000"], 30);  // 30 fps
}

// A take as another rig would export it: Mixamo's joint names, Z up, metres (by the algebra of
// a change of frame, not by the retargeting code: offsets and translations turned by C and
// scaled, every local rotation conjugated, C R C^T, i.e. its exponential map turned by C).
void write_as_another_rig(const fs::path& in, const fs::path& out) {
  const bvh::Motion motion = bvh::read_file(in);
  kinematics::PoseClip clip = bvh::to_pose_clip(motion);
  const std::map<std::string, std::string> names = {
      {"joint_Root", "Reference"},           {"Hips", "mixamorig:Hips"},
      {"Spine", "mixamorig:Spine"},          {"Chest", "mixamorig:Spine1"},
      {"Neck", "mixamorig:Neck"},            {"Head", "mixamorig:Head"},
      {"Shoulder_L", "mixamorig:LeftShoulder"}, {"UpperArm_L", "mixamorig:LeftArm"},
      {"LowerArm_L", "mixamorig:LeftForeArm"},  {"Hand_L", "mixamorig:LeftHand"},
      {"Shoulder_R", "mixamorig:RightShoulder"}, {"UpperArm_R", "mixamorig:RightArm"},
      {"LowerArm_R", "mixamorig:RightForeArm"},  {"Hand_R", "mixamorig:RightHand"},
      {"UpperLeg_L", "mixamorig:LeftUpLeg"},   {"LowerLeg_L", "mixamorig:LeftLeg"},
      {"Foot_L", "mixamorig:LeftFoot"},        {"Toes_L", "mixamorig:LeftToeBase"},
      {"UpperLeg_R", "mixamorig:RightUpLeg"},  {"LowerLeg_R", "mixamorig:RightLeg"},
      {"Foot_R", "mixamorig:RightFoot"},       {"Toes_R", "mixamorig:RightToeBase"}};
  Eigen::Matrix3d c;
  c << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // Y up -> Z up
  kinematics::Skeleton& s = clip.skeleton;
  for (auto& n : s.joint_names) n = names.at(n);
  for (auto& o : s.offsets) o = c * o / 100.0;
  for (auto& e : s.end_sites)
    if (e) *e = c * *e / 100.0;
  for (Eigen::Index f = 0; f < clip.poses.rows(); ++f) {
    clip.poses.row(f).head<3>() = (c * clip.poses.row(f).head<3>().transpose() / 100.0).transpose();
    for (int j = 0; j < s.joint_count(); ++j)
      clip.poses.row(f).segment<3>(3 + 3 * j) = (c * clip.poses.row(f).segment<3>(3 + 3 * j).transpose()).transpose();
  }
  bvh::write_file(out, bvh::from_pose_clip(clip, bvh::default_channel_layout(s)));
}

TEST(EvalBvhCli, ATakeFromAnotherRigIsRetargetedAndScoresAsTheOriginal) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const fs::path take = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const std::string tag = std::to_string(::getpid());
  const fs::path copy = fs::temp_directory_path() / ("stylecast_eval_bvh_mixamo_" + tag + ".bvh");
  write_as_another_rig(take, copy);
  const fs::path json_a = fs::temp_directory_path() / ("stylecast_eval_bvh_a_" + tag + ".json");
  const fs::path json_b = fs::temp_directory_path() / ("stylecast_eval_bvh_b_" + tag + ".json");
  const std::string common = " --model '" + model.string() + "' --windows 16";
  const auto a = test::run_stylecast("eval bvh '" + take.string() + "'" + common + " -q --json '" + json_a.string() + "'");
  const auto b = test::run_stylecast("eval bvh '" + copy.string() + "'" + common + " --up z --units m --json '" +
                                     json_b.string() + "'");
  fs::remove(copy);
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  EXPECT_NE(b.output.find("Hips <- mixamorig:Hips"), std::string::npos) << b.output;  // the map, printed
  EXPECT_NE(b.output.find("UpperLeg_L <- mixamorig:LeftUpLeg"), std::string::npos) << b.output;
  const nlohmann::json ja = nlohmann::json::parse(read_file(json_a)), jb = nlohmann::json::parse(read_file(json_b));
  fs::remove(json_a);
  fs::remove(json_b);
  // The same motion and body: the same errors in mm, for the model and for zero-velocity.
  for (int m = 0; m < 2; ++m)
    for (const char* ms : {"100", "200", "500", "1000"})
      for (const char* metric : {"mpjpe_mm", "root_relative_mpjpe_mm"}) {
        const double x = ja["methods"][m][metric][ms], y = jb["methods"][m][metric][ms];
        EXPECT_NEAR(y, x, 1e-3 * x + 1e-6) << m << " " << metric << " " << ms;
      }
}

// `stylecast predict` of the shipped locomotion model on a take and on a variant of it, each
// written to BVH in a temporary directory and read back.
class PredictCli : public ::testing::Test {
 protected:
  void SetUp() override {
    STYLECAST_REQUIRE_DATA("bandai2");
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  /// Runs predict on `context` (FILE:FIRST:LAST) with `options` and returns what it wrote.
  kinematics::PoseClip predict(const std::string& context, const std::string& options, const std::string& out,
                               const std::string& expect_in_output = "") {
    const auto r = test::run_stylecast("predict --context '" + context + "' --model '" + model.string() + "' " + options +
                                       " --out '" + (dir / out).string() + "'");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    if (!expect_in_output.empty()) EXPECT_NE(r.output.find(expect_in_output), std::string::npos) << r.output;
    return bvh::to_pose_clip(bvh::read_file(dir / out));
  }
  const fs::path take = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const fs::path dir = fs::temp_directory_path() / ("stylecast_predict_cli_" + std::to_string(::getpid()));
};

TEST_F(PredictCli, AContextFromAnotherRigIsPredictedOnItsOwnSkeleton) {
  write_as_another_rig(take, dir / "rig.bvh");
  const kinematics::PoseClip pa = predict(take.string() + ":0:60", "--frames 20", "a.bvh");
  const kinematics::PoseClip pb = predict((dir / "rig.bvh").string() + ":0:60", "--frames 20 --up z --units m", "b.bvh",
                                          "retargeted onto the model's skeleton");
  EXPECT_EQ(pb.skeleton.joint_names.front(), "Reference");  // written on the rig's own skeleton
  ASSERT_EQ(pa.poses.rows(), 20);
  ASSERT_EQ(pb.poses.rows(), 20);
  Eigen::Matrix3d c;
  c << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  double worst = 0;
  for (int f = 0; f < 20; ++f) {
    const kinematics::JointPositions ja = kinematics::forward_kinematics(pa.skeleton, pa.poses.row(f).transpose());
    const kinematics::JointPositions jb = kinematics::forward_kinematics(pb.skeleton, pb.poses.row(f).transpose()) * c * 100.0;
    worst = std::max(worst, (ja - jb).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 0.05) << "cm";  // the same prediction, to the files' 6 decimals
}

TEST_F(PredictCli, AContextAtAnotherFrameRateIsPredictedAtItsOwn) {
  // The take at 60 fps (interpolated): the model sees it at its 30 fps, the same frames as the
  // original's, and the 40 frames predicted at 60 fps run through the original's 20 at 30 fps.
  data::MotionFile at60 = data::read_motion(take);
  at60.clip.poses = kinematics::resample(at60.clip.poses, at60.clip.frame_time_s, at60.clip.frame_time_s / 2);
  at60.clip.frame_time_s /= 2;
  data::write_motion(dir / "at60.bvh", at60, at60.clip.poses);
  const kinematics::PoseClip pa = predict(take.string() + ":0:60", "--frames 20", "a.bvh");
  const kinematics::PoseClip pb = predict((dir / "at60.bvh").string() + ":0:119", "--frames 40", "b.bvh",
                                          "60 fps resampled to the model's 30 fps");
  ASSERT_EQ(pa.poses.rows(), 20);
  ASSERT_EQ(pb.poses.rows(), 40);
  EXPECT_NEAR(pb.frame_time_s, pa.frame_time_s / 2, 1e-6);
  double worst = 0;
  for (int f = 0; f < 20; ++f) {
    const kinematics::JointPositions ja = kinematics::forward_kinematics(pa.skeleton, pa.poses.row(f).transpose());
    const kinematics::JointPositions jb = kinematics::forward_kinematics(pb.skeleton, pb.poses.row(2 * f + 1).transpose());
    worst = std::max(worst, (ja - jb).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 0.05) << "cm";  // the same prediction, to the files' 6 decimals and float rounding
}

TEST(EvalBvhCli, ATakeOnAnotherSkeletonIsRefusedWithItsPath) {
  const fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  const fs::path file = fs::temp_directory_path() / ("stylecast_eval_bvh_other_" + std::to_string(::getpid()) + ".bvh");
  {
    std::ofstream out(file);
    out << "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
           "Yrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 10 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n"
           "0 90 0 0 0 0\n0 90 0 0 0 0\n";
  }
  const auto run = test::run_stylecast("eval bvh '" + file.string() + "' --model '" + model.string() + "'");
  fs::remove(file);
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find(file.string()), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("cannot drive"), std::string::npos) << run.output;  // a root and nothing else
  EXPECT_NE(run.output.find("UpperLeg_L"), std::string::npos) << run.output;     // names what is missing
}

}  // namespace
}  // namespace stylecast::tools
