// The view's 3-D scene (view/scene.hpp) from bus messages: Foxglove's frame (metres, Z up) from a
// Y-up skeleton in centimetres, one line segment per bone, ghosts of the predicted window, a
// label that carries the style and, once windows are matched with real frames, the live MPJPE.
#include "stylecast/view/scene.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <string>

#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::view {
namespace {

namespace tr = transport;
using namespace std::chrono_literals;

// A Y-up chain in cm: a fixed origin, the hips 100 cm up (the translation joint), a spine and a
// head 50 cm above each other.
kinematics::Skeleton chain() {
  kinematics::Skeleton s;
  s.joint_names = {"Root", "Hips", "Spine", "Head"};
  s.parents = {-1, 0, 1, 2};
  s.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 100, 0), Eigen::Vector3d(0, 50, 0), Eigen::Vector3d(0, 50, 0)};
  s.end_sites.assign(4, std::nullopt);
  s.rotation_orders.assign(4, kinematics::EulerOrder::kZXY);
  s.translation_joint = 1;
  s.up_axis = 1;
  s.length_unit = "cm";
  return s;
}

constexpr double kFrameTime = 1.0 / 30.0;

tr::Envelope skeleton_message(const kinematics::Skeleton& s) {
  return {tr::Topic{tr::TopicKind::kSkeleton, "S1"}, tr::skeleton_to_msg(s, kFrameTime)};
}

// Rest pose with the hips at (x, 100, 0) cm.
Eigen::VectorXd pose_at(double x_cm) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(kinematics::pose_dim(4));
  p.head<3>() << x_cm, 100, 0;
  return p;
}

tr::Envelope pose_message(const kinematics::Skeleton& s, std::uint64_t index, double x_cm) {
  return {tr::Topic{tr::TopicKind::kPose, "S1"}, tr::pose_to_msg(tr::PoseLayout::of(s), pose_at(x_cm), index)};
}

// A window of m frames after frame `last`, every frame at x = x_cm.
tr::Envelope window_message(const kinematics::Skeleton& s, std::uint64_t last, int m, double x_cm) {
  kinematics::PoseSequence poses(m, kinematics::pose_dim(4));
  for (int k = 0; k < m; ++k) poses.row(k) = pose_at(x_cm).transpose();
  msgs::PredictedWindow w = tr::window_to_msg(s, poses, last + 1, kFrameTime);
  w.mutable_style()->set_name("angry");
  return {tr::Topic{tr::TopicKind::kPrediction, "S1"}, w};
}

std::map<std::string, std::string> metadata(const foxglove::SceneEntity& e) {
  std::map<std::string, std::string> m;
  for (const auto& kv : e.metadata()) m[kv.key()] = kv.value();
  return m;
}

TEST(Scene, NothingIsDrawnBeforeTheSkeletonAndSkeletonsThemselvesDrawNothing) {
  SceneBuilder scene;
  const auto s = chain();
  const auto t = std::chrono::steady_clock::now();
  EXPECT_FALSE(scene.add(pose_message(s, 1, 0), t, 1));
  EXPECT_FALSE(scene.add(skeleton_message(s), t, 1));
  EXPECT_EQ(scene.streams().subjects().at("S1").poses_without_skeleton, 1u);
  EXPECT_TRUE(scene.add(pose_message(s, 2, 0), t, 1));
}

TEST(Scene, AnObservedFrameIsItsBonesInMetresZUpAndALabelAboveTheHead) {
  SceneBuilder scene;
  const auto s = chain();
  const auto t = std::chrono::steady_clock::now();
  scene.add(skeleton_message(s), t, 0);
  const auto update = scene.add(pose_message(s, 7, 20), t, 1'500'000'000'000'000'250ull);
  ASSERT_TRUE(update);
  ASSERT_EQ(update->entities_size(), 2);
  const foxglove::SceneEntity& observed = update->entities(0);
  EXPECT_EQ(observed.id(), "S1/observed");
  EXPECT_EQ(observed.frame_id(), "stylecast");
  EXPECT_EQ(observed.timestamp().seconds(), 1'500'000'000);
  EXPECT_EQ(observed.timestamp().nanos(), 250);
  EXPECT_EQ(observed.lifetime().seconds(), 2);
  EXPECT_EQ(metadata(observed)["frame_index"], "7");
  ASSERT_EQ(observed.lines_size(), 1);
  const foxglove::LinePrimitive& line = observed.lines(0);
  EXPECT_EQ(line.type(), foxglove::LinePrimitive::LINE_LIST);
  // Bones Hips-Spine and Spine-Head; not Root-Hips (the fixed origin is no bone).
  ASSERT_EQ(line.points_size(), 4);
  auto expect_point = [](const foxglove::Point3& p, double x, double y, double z) {
    EXPECT_NEAR(p.x(), x, 1e-9);
    EXPECT_NEAR(p.y(), y, 1e-9);
    EXPECT_NEAR(p.z(), z, 1e-9);
  };
  expect_point(line.points(0), 0.2, 0.0, 1.0);  // hips: 20 cm along x, 100 cm up (Y) -> 1 m up (Z)
  expect_point(line.points(1), 0.2, 0.0, 1.5);
  expect_point(line.points(3), 0.2, 0.0, 2.0);  // head
  const foxglove::SceneEntity& label = update->entities(1);
  EXPECT_EQ(label.id(), "S1/label");
  ASSERT_EQ(label.texts_size(), 1);
  EXPECT_NEAR(label.texts(0).pose().position().z(), 2.25, 1e-9);
  EXPECT_EQ(label.texts(0).text(), "S1");  // no window yet: no style, no scores
}

TEST(Scene, AWindowIsDrawnAsFadingGhostsEndingAtItsLastFrame) {
  SceneOptions options;
  options.ghost_frames = 3;
  SceneBuilder scene(options);
  const auto s = chain();
  const auto t = std::chrono::steady_clock::now();
  scene.add(skeleton_message(s), t, 0);
  const auto update = scene.add(window_message(s, 10, 30, 50), t, 1);
  ASSERT_TRUE(update);
  ASSERT_EQ(update->entities_size(), 1);
  const foxglove::SceneEntity& ghost = update->entities(0);
  EXPECT_EQ(ghost.id(), "S1/predicted");
  EXPECT_EQ(metadata(ghost)["style"], "angry");
  EXPECT_EQ(metadata(ghost)["horizon_ms"], "1000");
  ASSERT_EQ(ghost.lines_size(), 3);
  EXPECT_GT(ghost.lines(0).color().a(), ghost.lines(1).color().a());
  EXPECT_GT(ghost.lines(1).color().a(), ghost.lines(2).color().a());
  EXPECT_NEAR(ghost.lines(2).points(0).x(), 0.5, 1e-9);
}

TEST(Scene, TheLabelCarriesTheStyleAndTheLiveErrorOnceWindowsMeetTheirRealFrames) {
  SceneOptions options;
  options.score_period = 0ms;
  SceneBuilder scene(options);
  const auto s = chain();
  const auto t0 = std::chrono::steady_clock::now();
  scene.add(skeleton_message(s), t0, 0);
  // The person stands at x = 0; every window predicts x = 3 cm: 30 mm off at the three joints
  // that move with the hips, 0 at the fixed origin: MPJPE 22.5 mm.
  for (std::uint64_t i = 1; i <= 40; ++i) {
    scene.add(pose_message(s, i, 0), t0 + i * 33ms, i);
    if (i == 5) scene.add(window_message(s, i, 12, 3), t0 + i * 33ms, i);
  }
  const auto update = scene.add(pose_message(s, 41, 0), t0 + 41 * 33ms, 41);
  ASSERT_TRUE(update);
  const foxglove::SceneEntity& label = update->entities(1);
  const std::string text = label.texts(0).text();
  EXPECT_EQ(text.rfind("S1 · angry\n", 0), 0u) << text;
  EXPECT_NE(text.find("100 ms: 22 mm (zero-velocity 0)"), std::string::npos) << text;
  EXPECT_NE(text.find("333 ms: 22 mm (zero-velocity 0)"), std::string::npos) << text;
  EXPECT_EQ(metadata(label)["mpjpe_mm@100 ms"], "22.5");
}

TEST(Scene, AFloodOfSubjectIdsIsCappedAndCounted) {
  SceneOptions options;
  options.max_subjects = 3;
  SceneBuilder scene(options);
  const auto s = chain();
  const auto t = std::chrono::steady_clock::now();
  for (int i = 0; i < 10; ++i) {
    tr::Envelope e = skeleton_message(s);
    e.topic.name = "S" + std::to_string(i);
    scene.add(e, t, 0);
  }
  EXPECT_EQ(scene.streams().subjects().size(), 3u);
  EXPECT_EQ(scene.ignored_subjects(), 7u);
}

}  // namespace
}  // namespace stylecast::view
