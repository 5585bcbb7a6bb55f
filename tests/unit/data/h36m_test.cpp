#include "stylecast/data/h36m.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/mirror.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "test_support.hpp"

namespace stylecast::data {
namespace {

std::filesystem::path h36m_dir() { return test::data_dir() / "h36m"; }

bool has_group(const std::vector<std::vector<H36mTake>>& groups, const H36mTake& a, const H36mTake& b) {
  for (const auto& g : groups)
    if (std::find(g.begin(), g.end(), a) != g.end() && std::find(g.begin(), g.end(), b) != g.end()) return true;
  return false;
}

TEST(H36mVocabulary, FifteenActionsAndTheStandardSubjects) {
  EXPECT_EQ(h36m_actions().size(), 15u);
  EXPECT_TRUE(is_h36m_action("walkingtogether"));
  EXPECT_FALSE(is_h36m_action("walk"));
  EXPECT_EQ(h36m_train_subjects(), (std::vector<int>{1, 6, 7, 8, 9, 11}));
  EXPECT_EQ(kH36mTestSubject, 5);
  EXPECT_EQ(kH36mPoseDim, 99);
}

TEST(H36mSkeleton, ThirtyTwoJointsInTheCanonicalLayout) {
  const kinematics::Skeleton sut = h36m_skeleton();
  EXPECT_NO_THROW(sut.validate());
  EXPECT_EQ(sut.joint_count(), 32);
  EXPECT_EQ(kinematics::pose_dim(sut.joint_count()), 99);
  EXPECT_EQ(sut.translation_joint, 0);
  EXPECT_EQ(sut.up_axis, 1);
  EXPECT_EQ(sut.length_unit, "mm");
  EXPECT_EQ(sut.parents[17], 16);
  EXPECT_EQ(sut.parents[24], 12);
  EXPECT_EQ(sut.parents[30], 27);
  EXPECT_EQ(sut.find("LeftUpLeg"), 6);
  EXPECT_NEAR(sut.offsets[2].y(), -442.894612, 1e-9);
  EXPECT_EQ(sut.rotation_orders[5], kinematics::EulerOrder::kZXY);
}

TEST(H36mSkeleton, RestPoseHasLegsDownAndHeadUp) {
  const kinematics::Skeleton sut = h36m_skeleton();
  const kinematics::JointPositions p = kinematics::forward_kinematics(sut, Eigen::VectorXd::Zero(99));
  EXPECT_NEAR(p(3, 1), -(442.894612 + 454.206447), 1e-6);  // right ankle
  EXPECT_NEAR(p(8, 1), -(442.894413 + 454.206590), 1e-6);  // left ankle
  EXPECT_GT(p(15, 1), 700.0);                              // head top
  EXPECT_NEAR(p(1, 0), -p(6, 0), 1e-3);                    // hips symmetric in X
}

TEST(H36mSkeleton, CanonicalConversionNegatesRotationsOnly) {
  kinematics::PoseSequence poses = kinematics::PoseSequence::Random(3, 99);
  const kinematics::PoseSequence sut = h36m_to_canonical(poses);
  EXPECT_EIGEN_NEAR(sut.leftCols(3), poses.leftCols(3), 0.0);
  EXPECT_EIGEN_NEAR(sut.rightCols(96), -poses.rightCols(96), 0.0);
  EXPECT_EIGEN_NEAR(h36m_from_canonical(sut), poses, 0.0);
  EXPECT_THROW(h36m_to_canonical(kinematics::PoseSequence::Zero(1, 69)), std::invalid_argument);
}

TEST(H36mData, CanonicalWalkingBendsTheKneesForward) {
  // Which way the stored rotations compose: only one of R, R^T makes a walking person's
  // knees bend forward (towards the toes) rather than backwards.
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  const kinematics::Skeleton skeleton = h36m_skeleton();
  const kinematics::PoseSequence raw = load_h36m_take(h36m_dir(), {5, "walking", 1}).poses;
  auto knees_forward = [&](const kinematics::PoseSequence& poses) {
    int forward = 0, total = 0;
    for (Eigen::Index f = 0; f < poses.rows(); f += 10) {
      const kinematics::JointPositions p = kinematics::forward_kinematics(skeleton, poses.row(f).transpose());
      for (int hip : {1, 6}) {
        const Eigen::Vector3d h = p.row(hip), k = p.row(hip + 1), a = p.row(hip + 2), t = p.row(hip + 3);
        Eigen::Vector3d toes = t - a;
        toes.y() = 0.0;
        forward += (k - 0.5 * (h + a)).dot(toes.normalized()) > 0.0;
        ++total;
      }
    }
    return static_cast<double>(forward) / total;
  };
  EXPECT_GT(knees_forward(h36m_to_canonical(raw)), 0.95);
  EXPECT_LT(knees_forward(raw), 0.05);
}

TEST(H36mData, AMirroredWalkIsTheReflectedWalkWithSidesSwapped) {
  // The training augmentation's mirror (train.augment_mirror) on real data: the skeleton's
  // Left/Right and L_/R_ joints pair up, X is lateral, and the mirrored take's forward kinematics
  // is the take's reflected in X, on the skeleton made exactly symmetric (H3.6M's wrist ends are
  // 100 and 137.5 mm: the only asymmetry).
  STYLECAST_REQUIRE_DATA("h36m/S5/walking_1.txt");
  kinematics::Skeleton skeleton = h36m_skeleton();
  const kinematics::MirrorMap map = kinematics::mirror_map(skeleton);
  EXPECT_EQ(map.lateral_axis, 0);
  EXPECT_EQ(skeleton.joint_names[map.counterpart[skeleton.find("L_Wrist_End")]], "R_Wrist_End");
  EXPECT_EQ(skeleton.joint_names[map.counterpart[skeleton.find("RightToeBase_Site")]], "LeftToeBase_Site");
  EXPECT_EQ(map.counterpart[skeleton.find("Head")], skeleton.find("Head"));
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    const int c = map.counterpart[j];
    if (c > j) skeleton.offsets[c] = {-skeleton.offsets[j].x(), skeleton.offsets[j].y(), skeleton.offsets[j].z()};
  }
  const kinematics::PoseSequence poses =
      h36m_to_canonical(load_h36m_take(h36m_dir(), {5, "walking", 1}).poses).topRows(200);
  const kinematics::PoseSequence mirror = kinematics::mirrored(map, poses);
  double worst = 0;
  for (Eigen::Index f = 0; f < poses.rows(); f += 7) {
    const kinematics::JointPositions p = kinematics::forward_kinematics(skeleton, poses.row(f).transpose());
    const kinematics::JointPositions q = kinematics::forward_kinematics(skeleton, mirror.row(f).transpose());
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      Eigen::Vector3d reflected = p.row(map.counterpart[j]).transpose();
      reflected.x() = -reflected.x();
      worst = std::max(worst, (q.row(j).transpose() - reflected).norm());
    }
  }
  EXPECT_LT(worst, 1e-6) << "mm";
}

TEST(H36mFiles, KeepEvenFramesKeepsRows0_2_4) {
  kinematics::PoseSequence poses(5, 2);
  poses << 0, 0, 1, 1, 2, 2, 3, 3, 4, 4;
  const kinematics::PoseSequence sut = keep_even_frames(poses);
  ASSERT_EQ(sut.rows(), 3);
  EXPECT_EQ(sut(0, 0), 0);
  EXPECT_EQ(sut(1, 0), 2);
  EXPECT_EQ(sut(2, 1), 4);
}

TEST(H36mFiles, PathAndName) {
  const H36mTake take{5, "walking", 2};
  EXPECT_EQ(take.name(), "S5/walking_2");
  EXPECT_EQ(h36m_file("/d", take), std::filesystem::path("/d/S5/walking_2.txt"));
}

TEST(H36mFiles, NoDataDirectoryNamesThePath) {
  try {
    resolve_h36m_dir("/nonexistent/h36m");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "/nonexistent/h36m");
  }
}

TEST(H36mFiles, UnknownActionIsAnInputError) {
  H36mSelection selection{{5}, {"walking", "jogging"}};
  EXPECT_THROW(load_h36m("/nonexistent", selection), InputError);
}

TEST(IdenticalFiles, GroupsOnlyEqualContents) {
  const auto dir = std::filesystem::temp_directory_path() / "stylecast_identical_files_test";
  std::filesystem::create_directories(dir);
  auto write = [&](const char* name, const char* text) {
    std::FILE* f = std::fopen((dir / name).c_str(), "wb");
    std::fputs(text, f);
    std::fclose(f);
    return dir / name;
  };
  const auto a = write("a.txt", "1,2,3\n");
  const auto b = write("b.txt", "1,2,4\n");  // same size, different bytes
  const auto c = write("c.txt", "1,2,3\n");
  const auto d = write("d.txt", "1,2\n");
  const auto groups = find_identical_files({d, c, b, a});
  std::filesystem::remove_all(dir);
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_EQ(groups[0], (std::vector<std::filesystem::path>{a, c}));
}

TEST(H36mData, LoadsS5WalkingAtTwentyFiveFps) {
  STYLECAST_REQUIRE_DATA("h36m/S5");
  const H36mSequence sut = load_h36m_take(h36m_dir(), {5, "walking", 1});
  EXPECT_EQ(sut.poses.rows(), 1500);  // 3000 frames at 50 fps
  EXPECT_EQ(sut.poses.cols(), 99);
  EXPECT_DOUBLE_EQ(sut.frame_time_s, 0.04);
  EXPECT_EQ(load_h36m_take(h36m_dir(), {5, "walking", 2}).poses.rows(), 1261);
  EXPECT_EQ(load_h36m_take(h36m_dir(), {5, "walking", 1}, false).poses.rows(), 3000);
}

TEST(H36mData, AcceptsTheDataRootToo) {
  STYLECAST_REQUIRE_DATA("h36m/S5");
  EXPECT_EQ(resolve_h36m_dir(test::data_dir()), test::data_dir() / "h36m");
  EXPECT_EQ(resolve_h36m_dir(h36m_dir()), h36m_dir());
}

TEST(H36mData, MissingFilesAreReportedTogether) {
  STYLECAST_REQUIRE_DATA("h36m/S5");
  H36mSelection selection{{5}, {"discussion", "walking"}};
  H36mLoadOptions strict;
  strict.skip_missing = false;
  try {
    load_h36m(h36m_dir(), selection, strict);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("missing 2 file(s): S5/discussion_1 S5/discussion_2"), std::string::npos)
        << e.what();
  }
  const H36mLoadReport lenient = load_h36m(h36m_dir(), selection);
  EXPECT_EQ(lenient.sequences.size(), 2u);
  ASSERT_EQ(lenient.missing.size(), 2u);
  EXPECT_EQ(lenient.missing[1].name(), "S5/discussion_2");
  EXPECT_NE(lenient.summary().find("missing (skipped): S5/discussion_1 S5/discussion_2"), std::string::npos);
}

TEST(H36mData, SrnnWindowsOfAnAbsentActionNameBothFiles) {
  STYLECAST_REQUIRE_DATA("h36m/S5");
  try {
    load_srnn_windows(h36m_dir(), "waiting");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("S5/waiting_1 S5/waiting_2"), std::string::npos) << e.what();
  }
}

TEST(H36mData, DetectsByteIdenticalTakes) {
  STYLECAST_REQUIRE_DATA("h36m/S8");
  const auto groups = find_h36m_duplicates(h36m_dir(), {5, 6, 8});
  EXPECT_TRUE(has_group(groups, {5, "smoking", 1}, {8, "smoking", 1}));
  EXPECT_TRUE(has_group(groups, {5, "smoking", 2}, {8, "smoking", 2}));
  EXPECT_TRUE(has_group(groups, {5, "posing", 1}, {6, "posing", 1}));
  EXPECT_TRUE(has_group(groups, {5, "posing", 2}, {6, "posing", 2}));
  EXPECT_FALSE(has_group(groups, {5, "walking", 1}, {8, "walking", 1}));
}

TEST(H36mData, LeakFreeTrainingDropsCopiesOfTestFiles) {
  STYLECAST_REQUIRE_DATA("h36m/S8");
  const H36mLoadReport sut = load_h36m_train(h36m_dir(), {"smoking", "posing", "sittingdown"});
  std::vector<std::string> dropped;
  for (const auto& d : sut.dropped_duplicates) dropped.push_back(d.dropped.name() + "=" + d.identical.name());
  std::sort(dropped.begin(), dropped.end());
  EXPECT_EQ(dropped, (std::vector<std::string>{"S11/sittingdown_2=S5/sittingdown_2", "S6/posing_1=S5/posing_1",
                                               "S6/posing_2=S5/posing_2", "S8/smoking_1=S5/smoking_1",
                                               "S8/smoking_2=S5/smoking_2"}));
  for (const auto& s : sut.sequences) {
    EXPECT_NE(s.take.name(), "S8/smoking_1");
    EXPECT_NE(s.take.subject, 5);
  }
  // The README's absent training files are skipped and reported, not fatal.
  std::vector<std::string> missing;
  for (const auto& m : sut.missing) missing.push_back(m.name());
  EXPECT_NE(std::find(missing.begin(), missing.end(), "S7/smoking_1"), missing.end());
  EXPECT_NE(std::find(missing.begin(), missing.end(), "S11/sittingdown_1"), missing.end());

  const H36mLoadReport leaky = load_h36m_train(h36m_dir(), {"smoking"}, false);
  EXPECT_TRUE(leaky.dropped_duplicates.empty());
  // Smoking: S1, S6, S8, S11 have both files (S7, S9 have none); leak-free loses S8's two.
  EXPECT_EQ(leaky.sequences.size(), 8u);
  const auto smoking = std::count_if(sut.sequences.begin(), sut.sequences.end(),
                                     [](const H36mSequence& s) { return s.take.action == "smoking"; });
  EXPECT_EQ(smoking, 6);
}

}  // namespace
}  // namespace stylecast::data
