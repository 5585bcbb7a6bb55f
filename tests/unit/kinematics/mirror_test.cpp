#include "stylecast/kinematics/mirror.hpp"

#include <gtest/gtest.h>

#include <random>

namespace stylecast::kinematics {
namespace {

// A symmetric body, lateral along `lateral` (Y up): hips -> spine -> two arms, hips -> two legs,
// sided names in two conventions.
Skeleton symmetric_skeleton(int lateral, const std::vector<std::string>& names) {
  Skeleton s;
  s.joint_names = names;
  s.parents = {-1, 0, 1, 2, 1, 4, 0, 6, 0, 8};
  auto side = [lateral](double along, double up, double fwd) {
    Eigen::Vector3d v(0, up, 0);
    v[lateral] = along;
    v[lateral == 0 ? 2 : 0] = fwd;
    return v;
  };
  s.offsets = {side(0, 0, 0),    side(0, 20, 1),    side(12, 5, 0), side(0, -25, 2), side(-12, 5, 0),
               side(0, -25, 2),  side(9, -3, 0),    side(0, -40, 3), side(-9, -3, 0), side(0, -40, 3)};
  s.end_sites.assign(names.size(), std::nullopt);
  s.rotation_orders.assign(names.size(), EulerOrder::kZXY);
  return s;
}

const std::vector<std::string> kWordNames = {"Hips",     "Spine",   "LeftArm",  "LeftForeArm", "RightArm",
                                             "RightForeArm", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"};
const std::vector<std::string> kSuffixNames = {"Hips",       "Spine",      "UpperArm_L", "LowerArm_L", "UpperArm_R",
                                               "LowerArm_R", "UpperLeg_L", "LowerLeg_L", "UpperLeg_R", "LowerLeg_R"};

TEST(Mirror, SidedNamesFindTheirCounterparts) {
  EXPECT_EQ(counterpart_name("LeftUpLeg"), "RightUpLeg");
  EXPECT_EQ(counterpart_name("RightHandThumb_Site"), "LeftHandThumb_Site");
  EXPECT_EQ(counterpart_name("UpperLeg_L"), "UpperLeg_R");
  EXPECT_EQ(counterpart_name("L_Wrist_End"), "R_Wrist_End");
  EXPECT_EQ(counterpart_name("thigh.R"), "thigh.L");
  EXPECT_EQ(counterpart_name("mixamorig:LeftHand"), "mixamorig:RightHand");
  EXPECT_EQ(counterpart_name("LThigh"), "RThigh");
  for (const char* centre : {"Hips", "Spine1", "LowerBack", "Root", "Head_Site", "Neck"})
    EXPECT_EQ(counterpart_name(centre), "") << centre;
}

TEST(Mirror, TheMirroredPoseIsTheReflectedBodyWithSidesSwapped) {
  for (int lateral : {0, 2})
    for (const auto* names : {&kWordNames, &kSuffixNames}) {
      const Skeleton s = symmetric_skeleton(lateral, *names);
      const MirrorMap map = mirror_map(s);
      EXPECT_EQ(map.lateral_axis, lateral);
      EXPECT_EQ(map.counterpart[2], 4);
      EXPECT_EQ(map.counterpart[9], 7);
      EXPECT_EQ(map.counterpart[1], 1);
      std::mt19937 rng(7);
      std::normal_distribution<double> n(0.0, 0.8);
      PoseSequence poses(5, pose_dim(s.joint_count()));
      for (Eigen::Index i = 0; i < poses.size(); ++i) poses.data()[i] = n(rng);
      poses.col(0) *= 30;
      const PoseSequence m = mirrored(map, poses);
      for (Eigen::Index f = 0; f < poses.rows(); ++f) {
        const JointPositions p = forward_kinematics(s, poses.row(f).transpose());
        const JointPositions q = forward_kinematics(s, m.row(f).transpose());
        for (int j = 0; j < s.joint_count(); ++j) {
          Eigen::Vector3d reflected = p.row(map.counterpart[j]).transpose();
          reflected[lateral] = -reflected[lateral];
          EXPECT_LT((q.row(j).transpose() - reflected).norm(), 1e-9) << s.joint_names[j] << " frame " << f;
        }
      }
      EXPECT_EQ(mirrored(map, m), poses) << "mirroring twice is the identity";
    }
}

TEST(Mirror, ASkeletonWithoutSidesOrWithAMissingCounterpartIsRefused) {
  Skeleton s = symmetric_skeleton(0, kWordNames);
  s.joint_names[4] = "OtherArm";
  try {
    mirror_map(s);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("LeftArm has a side but no RightArm"), std::string::npos) << e.what();
  }
  for (std::size_t j = 2; j < s.joint_names.size(); ++j) s.joint_names[j] = "bone" + std::to_string(j);
  EXPECT_THROW(mirror_map(s), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::kinematics
