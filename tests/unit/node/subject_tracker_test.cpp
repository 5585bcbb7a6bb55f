// The node's per-subject state machine without sockets: sequence rules, gaps, resets,
// style switches, timeouts, and that one subject's bad input leaves the others alone.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "fake_predictor.hpp"
#include "stylecast/runtime/subject_tracker.hpp"
#include "wire_tracker.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::runtime {
namespace {

using test::fake_skeleton;
using test::FakePredictor;
using test::FakeState;
using test::PublishedWindow;
using test::WireTracker;
using namespace std::chrono_literals;

msgs::Skeleton skeleton_msg(const std::string& subject, std::uint64_t seq = 1,
                            const kinematics::Skeleton& s = fake_skeleton(), double frame_time_s = 1.0 / 30.0) {
  msgs::Skeleton m = transport::skeleton_to_msg(s, frame_time_s);
  m.mutable_header()->set_publisher_id("sim");
  m.mutable_header()->set_sequence(seq);
  m.mutable_header()->set_subject_id(subject);
  return m;
}

Eigen::VectorXd pose_value(double x) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(kinematics::pose_dim(2));
  p[0] = x;
  p[4] = 0.1;  // some rotation of the root about y
  return p;
}

msgs::PoseFrame pose_msg(const std::string& subject, std::uint64_t frame, std::uint64_t seq, double x,
                         const kinematics::Skeleton& s = fake_skeleton()) {
  msgs::PoseFrame m = transport::pose_to_msg(transport::PoseLayout::of(s), pose_value(x), frame);
  m.mutable_header()->set_publisher_id("sim");
  m.mutable_header()->set_sequence(seq);
  m.mutable_header()->set_subject_id(subject);
  *m.mutable_header()->mutable_capture_time() = transport::now_timestamp();
  return m;
}

msgs::StyleDemo demo_msg(const std::string& subject, std::uint64_t seq, int frames, double x) {
  msgs::StyleDemo m;
  m.mutable_header()->set_publisher_id("ui");
  m.mutable_header()->set_sequence(seq);
  m.mutable_header()->set_subject_id(subject);
  m.set_style_name("proud");
  kinematics::PoseSequence poses(frames, kinematics::pose_dim(2));
  for (int f = 0; f < frames; ++f) poses.row(f) = pose_value(x).transpose();
  *m.mutable_demonstration() = transport::clip_to_msg(transport::PoseLayout::of(fake_skeleton()), poses, 1.0 / 30.0);
  return m;
}

std::uint64_t count(const SubjectState& s, msgs::RejectReason r) {
  auto it = s.rejected.find(static_cast<RejectReason>(r));
  return it == s.rejected.end() ? 0 : it->second.count;
}

struct TrackerTest : ::testing::Test {
  FakePredictor predictor;
  StyleLibrary library;
  Clock::time_point t0 = Clock::now();
  TrackerOptions options() {
    TrackerOptions o;
    o.subject_timeout = 1000ms;
    o.max_bridge_frames = 3;
    return o;
  }
  // Feeds frames [first, last] in order, sequence = frame index.
  void feed(WireTracker& sut, const std::string& subject, std::uint64_t first, std::uint64_t last) {
    for (std::uint64_t f = first; f <= last; ++f) sut.on_pose(pose_msg(subject, f, f, static_cast<double>(f)), t0);
  }
};

TEST_F(TrackerTest, WindowEveryMFramesByDefaultWithFrameIndicesAndStyle) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 1);
  EXPECT_TRUE(sut.compute_due().empty());
  feed(sut, "S1", 2, 2);
  auto windows = sut.compute_due();
  ASSERT_EQ(windows.size(), 1u);
  EXPECT_EQ(windows[0].subject, "S1");
  EXPECT_EQ(windows[0].window.first_frame_index(), 3u);
  EXPECT_EQ(windows[0].window.frames().frame_count(), 2u);
  EXPECT_EQ(windows[0].window.joint_positions_size(), 2 * 2 * 3);
  EXPECT_EQ(windows[0].window.style().source(), msgs::STYLE_SOURCE_HISTORY);
  EXPECT_EQ(windows[0].window.model_id(), "fake@0");
}

TEST_F(TrackerTest, StrideOneGivesAWindowPerFrameAndHorizonRollsOut) {
  TrackerOptions o = options();
  o.stride = 1;
  o.horizon = 5;
  WireTracker sut(predictor, o);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  for (std::uint64_t f = 1; f <= 4; ++f) {
    feed(sut, "S1", f, f);
    auto w = sut.compute_due();
    ASSERT_EQ(w.size(), 1u) << "frame " << f;
    EXPECT_EQ(w[0].window.frames().frame_count(), 5u);
  }
}

TEST_F(TrackerTest, WithASpreadCalibrationEveryWindowCarriesSigmaFromItsStyleSamples) {
  // The fake moves the root by b per frame: a sample under b + o is |o| (f + 1) away from the
  // window at frame f, for both joints (the spine rides on the root). Offsets +-0.5: the RMS
  // distance is 0.5 (f + 1), s = that / sqrt(3); sigma = scale[f] * s (the last scale beyond).
  auto calibration = std::make_shared<model::SpreadCalibration>();
  calibration->latent_offsets = {Eigen::VectorXf::Constant(1, 0.5f), Eigen::VectorXf::Constant(1, -0.5f)};
  calibration->scale = {2.0, 3.0};
  calibration->frame_time_s = predictor.frame_time_s();
  TrackerOptions o = options();
  o.horizon = 4;
  o.spread = calibration;
  WireTracker sut(predictor, o);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 2);
  const int before = predictor.rollouts;
  auto w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(predictor.rollouts - before, 3) << "the window and its two samples";
  const auto& win = w[0].window;
  ASSERT_EQ(win.joint_spread_size(), 4 * 2);
  for (int f = 0; f < 4; ++f)
    for (int j = 0; j < 2; ++j)
      EXPECT_NEAR(win.joint_spread(f * 2 + j), (f == 0 ? 2.0 : 3.0) * 0.5 * (f + 1) / std::sqrt(3.0), 1e-5)
          << "frame " << f << " joint " << j;
  // The window itself is the one without samples.
  TrackerOptions plain = options();
  plain.horizon = 4;
  WireTracker reference(predictor, plain);
  reference.on_skeleton(skeleton_msg("S1"), t0);
  feed(reference, "S1", 1, 2);
  auto r = reference.compute_due();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].window.joint_spread_size(), 0);
  ASSERT_EQ(r[0].window.joint_positions_size(), win.joint_positions_size());
  for (int i = 0; i < win.joint_positions_size(); ++i)
    EXPECT_EQ(r[0].window.joint_positions(i), win.joint_positions(i));
}

TEST_F(TrackerTest, FallingBehindComputesOnlyTheNewestWindowAndCountsSkipped) {
  TrackerOptions o = options();
  o.stride = 1;
  WireTracker sut(predictor, o);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 5);  // five frames queued before the loop computes
  auto w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].window.first_frame_index(), 6u);
  EXPECT_EQ(sut.find("S1")->windows_skipped, 4u);
}

TEST_F(TrackerTest, TheHistoryStyleDependsOnTheFramesNotOnWhenTheWindowsAreComputed) {
  // Two trackers on one stream: one computes after every frame, one (fallen behind) after
  // every third. Where both computed a window, the HISTORY b and so the window are the same,
  // though the refresh boundaries fall between the laggard's computations.
  TrackerOptions o = options();
  o.stride = 1;
  o.history_style_refresh = 5;
  WireTracker prompt(predictor, o), laggard(predictor, o);
  prompt.on_skeleton(skeleton_msg("S1"), t0);
  laggard.on_skeleton(skeleton_msg("S1"), t0);
  std::map<std::uint64_t, double> prompt_root_x;
  int compared = 0;
  for (std::uint64_t f = 1; f <= 40; ++f) {
    feed(prompt, "S1", f, f);
    feed(laggard, "S1", f, f);
    for (const auto& w : prompt.compute_due()) prompt_root_x[w.window.first_frame_index()] = w.window.frames().root_positions(0);
    if (f % 3 != 0) continue;
    for (const auto& w : laggard.compute_due()) {
      ASSERT_EQ(prompt_root_x.count(w.window.first_frame_index()), 1u);
      EXPECT_DOUBLE_EQ(w.window.frames().root_positions(0), prompt_root_x[w.window.first_frame_index()]) << "frame " << f;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 13);
}

TEST_F(TrackerTest, AHistoryStyleRefreshWaitsUntilItsFramesWindowIsOutAndAppliesFromTheNext) {
  // The node encodes a refreshed clip after publishing (encode_deferred_styles): the window of
  // the clip's own frame keeps the b before, and the next window has the new b whether or not
  // the deferred encoding ran (a tracker that never runs it encodes at that next window).
  TrackerOptions o = options();
  o.stride = 1;
  o.history_style_refresh = 5;
  FakePredictor other;
  WireTracker node(predictor, o), plain(other, o);
  node.on_skeleton(skeleton_msg("S1"), t0);
  plain.on_skeleton(skeleton_msg("S1"), t0);
  int deferred = 0, compared = 0;
  for (std::uint64_t f = 1; f <= 30; ++f) {
    feed(node, "S1", f, f);
    feed(plain, "S1", f, f);
    const bool taken = node.find("S1")->style_clip_due && node.find("S1")->style.b.size() != 0;
    const Eigen::VectorXf before = node.find("S1")->style.b;
    const int encodes = predictor.encodes;
    const auto w = node.compute_due();
    const auto p = plain.compute_due();
    ASSERT_EQ(w.size(), 1u);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_DOUBLE_EQ(w[0].window.frames().root_positions(0), p[0].window.frames().root_positions(0)) << "frame " << f;
    ++compared;
    if (!taken) continue;
    EXPECT_EQ(predictor.encodes, encodes) << "frame " << f << ": the window waited for an encoding";
    EXPECT_EQ(node.find("S1")->style.b, before);
    node.encode_deferred_styles();
    EXPECT_EQ(predictor.encodes, encodes + 1) << "frame " << f;
    EXPECT_FALSE(node.find("S1")->style_clip_due);
    ++deferred;
  }
  EXPECT_EQ(compared, 30);
  EXPECT_GE(deferred, 4);  // a refresh every 5 frames, the first b encoded at once
  // Nothing left to encode: a second call encodes nothing.
  const int encodes = predictor.encodes;
  node.encode_deferred_styles();
  EXPECT_EQ(predictor.encodes, encodes);
}

// A stream at `fps` whose root walks at 1 unit/s: frame f at x = f / fps. The model (the fake
// predictor) runs at 30 fps.
struct ResampledStream {
  explicit ResampledStream(double fps_, TrackerTest& t) : fps(fps_), test(t), sut(t.predictor, options(t)) {
    sut.on_skeleton(skeleton_msg("S1", 1, fake_skeleton(), 1.0 / fps), t.t0);
  }
  static TrackerOptions options(TrackerTest& t) {
    TrackerOptions o = t.options();
    o.stride = 1;
    o.horizon = 6;  // 0.2 s at the model's 30 fps
    return o;
  }
  void frame(std::uint64_t f) { sut.on_pose(pose_msg("S1", f, f, static_cast<double>(f) / fps), test.t0); }
  const std::vector<Eigen::VectorXd>& observed() { return static_cast<const FakeState&>(*sut.find("S1")->policy).frames; }
  double fps;
  TrackerTest& test;
  WireTracker sut;
};

TEST_F(TrackerTest, AStreamAtAnotherRateIsResampledToTheModelsAndItsWindowsComeBackAtItsOwn) {
  for (const double fps : {120.0, 60.0, 50.0, 25.0}) {
    SCOPED_TRACE(fps);
    ResampledStream stream(fps, *this);
    const auto notices = stream.sut.take_notices();
    EXPECT_TRUE(std::any_of(notices.begin(), notices.end(), [](const Notice& n) { return n.key == "resampled"; }));
    // 2 s of the stream: the model saw its own 30 fps, frame k at x = k / 30 (interpolated).
    const auto frames = static_cast<std::uint64_t>(2 * fps);
    std::vector<PublishedWindow> windows;
    for (std::uint64_t f = 1; f <= frames; ++f) {
      stream.frame(f);
      if (f == frames) windows = stream.sut.compute_due();
    }
    const auto& seen = stream.observed();
    const double span = static_cast<double>(frames - 1) / fps;
    ASSERT_EQ(seen.size(), static_cast<std::size_t>(std::floor(span * 30 + 1e-6)) + 1);
    for (std::size_t k = 0; k < seen.size(); ++k) EXPECT_NEAR(seen[k][0], 1.0 / fps + k / 30.0, 1e-9) << k;
    // The window: at the stream's frame time, from the frame after the newest, over the 0.2 s
    // the model rolled out; the fake rollout moves x by b per model frame from the newest.
    ASSERT_EQ(windows.size(), 1u);
    const msgs::PoseClip& w = windows[0].window.frames();
    EXPECT_EQ(windows[0].window.first_frame_index(), frames + 1);
    EXPECT_DOUBLE_EQ(w.frame_time_s(), 1.0 / fps);
    const double newest_model_t = static_cast<double>(seen.size() - 1) / 30.0;
    const double offset = span - newest_model_t;
    ASSERT_EQ(w.frame_count(), static_cast<std::uint32_t>(std::floor((0.2 - offset) * fps + 1e-6)));
    const double b = stream.sut.find("S1")->style.b[0];
    for (std::uint32_t j = 0; j < w.frame_count(); ++j)
      EXPECT_NEAR(w.root_positions(3 * j), seen.back()[0] + b * (offset + (j + 1) / fps) * 30, 1e-6) << j;
  }
}

TEST_F(TrackerTest, AResampledStreamIsNotInterpolatedAcrossACut) {
  // 60 fps: x = f / 60 for 41 frames, then the take starts over 100 units back (the fake body
  // reaches 10 from its root): the model's next frame is the first of the new take itself,
  // none made up between, and its frames go on from there (one per two stream frames).
  ResampledStream stream(60.0, *this);
  for (std::uint64_t f = 1; f <= 41; ++f) stream.frame(f);
  const std::size_t before = stream.observed().size();
  EXPECT_EQ(before, 21u);
  for (std::uint64_t f = 42; f <= 47; ++f) stream.sut.on_pose(pose_msg("S1", f, f, -100.0 + f / 60.0), t0);
  const auto& seen = stream.observed();
  ASSERT_EQ(seen.size(), before + 3);  // frames 42, 44, 46
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(seen[before + k][0], -100.0 + (42 + 2 * k) / 60.0, 1e-9) << k;
  // The window after frame 47 starts from frame 46, the newest model frame: offset one stream frame.
  const auto windows = stream.sut.compute_due();
  ASSERT_EQ(windows.size(), 1u);
  EXPECT_EQ(windows[0].window.first_frame_index(), 48u);
  EXPECT_EQ(windows[0].window.frames().frame_count(), 11u);  // (0.2 s - 1/60 s) at 60 fps
}

TEST_F(TrackerTest, AFrameRateTheNodeCannotResampleIsRefusedNamingIt) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1", 1, fake_skeleton(), 1.0 / 1000), t0);  // 1 kHz: > 16 per model frame
  const SubjectState& s = *sut.find("S1");
  EXPECT_FALSE(s.skeleton);
  ASSERT_EQ(count(s, msgs::REJECT_REASON_SKELETON_MISMATCH), 1u);
  const std::string& why = s.rejected.at(RejectReason::kSkeletonMismatch).last_message;
  EXPECT_NE(why.find("skeleton/S1: frame time 0.001"), std::string::npos) << why;
  feed(sut, "S1", 1, 3);  // and its frames with it
  EXPECT_EQ(count(s, msgs::REJECT_REASON_SKELETON_MISMATCH), 4u);
  EXPECT_TRUE(sut.compute_due().empty());
}

TEST_F(TrackerTest, DuplicateAndOutOfOrderFramesAreDroppedAndCounted) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 5);
  sut.on_pose(pose_msg("S1", 5, 5, 5), t0);  // duplicate
  sut.on_pose(pose_msg("S1", 4, 6, 4), t0);  // late
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(count(s, msgs::REJECT_REASON_DUPLICATE), 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_OUT_OF_ORDER), 1u);
  EXPECT_EQ(s.frames_in, 5u);
  EXPECT_EQ(s.policy->frames_observed(), 5);
}

TEST_F(TrackerTest, ShortGapIsBridgedByInterpolation) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 2);
  sut.on_pose(pose_msg("S1", 5, 3, 5.0), t0);  // frames 3, 4 missing
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(s.gaps_bridged, 1u);
  EXPECT_EQ(s.frames_bridged, 2u);
  EXPECT_EQ(s.history_resets, 0u);
  const auto& frames = static_cast<const FakeState&>(*s.policy).frames;
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_NEAR(frames[2][0], 3.0, 1e-9);
  EXPECT_NEAR(frames[3][0], 4.0, 1e-9);
  EXPECT_NEAR(frames[3][4], 0.1, 1e-9);  // rotations slerped (equal here)
}

TEST_F(TrackerTest, LongGapResetsTheHistory) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 3);
  sut.on_pose(pose_msg("S1", 20, 4, 20.0), t0);
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(s.history_resets, 1u);
  EXPECT_EQ(s.gaps_bridged, 0u);
  EXPECT_EQ(s.policy->frames_observed(), 1);
  EXPECT_EQ(s.frames_in, 4u);
}

TEST_F(TrackerTest, PublisherRestartResetsTheHistory) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 10, 14);
  sut.on_pose(pose_msg("S1", 1, 1, 1.0), t0);  // sequence back to 1
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(s.history_resets, 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_OUT_OF_ORDER), 0u);
  EXPECT_EQ(*s.last_frame_index, 1u);
}

TEST_F(TrackerTest, ARestartWhoseFirstFrameRepeatsTheLastIndexIsARestartNotADuplicate) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 10, 14);
  sut.on_pose(pose_msg("S1", 14, 1, 0.0), t0);  // frame 14 again, but sequence 1: a new stream
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(s.history_resets, 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_DUPLICATE), 0u);
  EXPECT_EQ(s.frames_in, 6u);
  EXPECT_EQ(s.policy->frames_observed(), 1);
}

TEST_F(TrackerTest, ARestartWithinTheRestartSpanWhoseSequenceOneWasLostIsARestart) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 40, 50);
  sut.on_pose(pose_msg("S1", 41, 2, 1.0), t0);  // sequence 1 (frame 40) lost; 9 frames back
  sut.on_pose(pose_msg("S1", 42, 3, 2.0), t0);
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(s.history_resets, 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_OUT_OF_ORDER), 0u);
  EXPECT_EQ(*s.last_frame_index, 42u);
  EXPECT_EQ(s.policy->frames_observed(), 2);
  // A swapped pair is still a late frame, not a restart: sequence one below the last.
  sut.on_pose(pose_msg("S1", 44, 5, 4.0), t0);
  sut.on_pose(pose_msg("S1", 43, 4, 3.0), t0);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_OUT_OF_ORDER), 1u);
  EXPECT_EQ(s.history_resets, 1u);
}

TEST_F(TrackerTest, PosesBeforeTheFirstSkeletonWaitForItAndAreReplayed) {
  TrackerOptions o = options();
  o.pending_frames = 3;
  WireTracker sut(predictor, o);
  feed(sut, "S1", 1, 4);  // one more than kept
  EXPECT_EQ(count(*sut.find("S1"), msgs::REJECT_REASON_UNKNOWN_SKELETON), 1u);
  EXPECT_EQ(sut.find("S1")->frames_in, 0u);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  EXPECT_EQ(sut.find("S1")->frames_in, 3u);
  EXPECT_EQ(*sut.find("S1")->last_frame_index, 4u);
}

TEST_F(TrackerTest, PosesOfAnotherOrAWrongSkeletonAreRejectedWithReasons) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  sut.on_pose(pose_msg("S1", 1, 1, 1.0, fake_skeleton(11.0)), t0);
  EXPECT_EQ(count(*sut.find("S1"), msgs::REJECT_REASON_UNKNOWN_SKELETON), 1u);

  // Not the model's, nor one the model's can be driven from (no joint means anything).
  kinematics::Skeleton other = fake_skeleton(12.0);
  other.joint_names = {"A", "B"};
  sut.on_skeleton(skeleton_msg("S2", 1, other), t0);
  sut.on_skeleton(skeleton_msg("S2", 1, other), t0);  // latched re-send: not counted again
  sut.on_pose(pose_msg("S2", 1, 1, 1.0, other), t0);
  const SubjectState& s2 = *sut.find("S2");
  EXPECT_EQ(count(s2, msgs::REJECT_REASON_SKELETON_MISMATCH), 2u);
  EXPECT_NE(s2.rejected.at(RejectReason::kSkeletonMismatch).last_message.find("does not match"), std::string::npos);
  std::string said;  // the skeleton's rejection says why it cannot be retargeted, naming the joints
  for (const auto& n : sut.take_notices()) said += n.text + "\n";
  EXPECT_NE(said.find("cannot be retargeted"), std::string::npos) << said;
  EXPECT_NE(said.find("unmapped: Hips Spine"), std::string::npos) << said;
  EXPECT_EQ(s2.frames_in, 0u);
}

TEST_F(TrackerTest, AnotherSkeletonTheModelsCanBeDrivenFromIsRetargetedBothWays) {
  WireTracker sut(predictor, options());
  const auto other = fake_skeleton(12.0);  // the model's joints, other proportions
  sut.on_skeleton(skeleton_msg("S2", 1, other), t0);
  const SubjectState& s2 = *sut.find("S2");
  ASSERT_TRUE(s2.to_model);
  ASSERT_TRUE(s2.to_subject);
  bool said = false;
  for (const auto& n : sut.take_notices()) said = said || n.text.find("retargeted onto the model's skeleton: Hips <- Hips, Spine <- Spine") != std::string::npos;
  EXPECT_TRUE(said);
  // ... and the status says it too, while the subject is tracked.
  const msgs::NodeStatus status = node::wire::status(sut, t0);
  ASSERT_EQ(status.subjects_size(), 1);
  EXPECT_NE(status.subjects(0).mapping().find("Hips <- Hips, Spine <- Spine"), std::string::npos)
      << status.subjects(0).mapping();
  for (std::uint64_t f = 1; f <= 3; ++f) sut.on_pose(pose_msg("S2", f, f, 1.0 * f, other), t0);
  EXPECT_EQ(s2.frames_in, 3u);
  EXPECT_EQ(count(s2, msgs::REJECT_REASON_SKELETON_MISMATCH), 0u);
}

TEST_F(TrackerTest, AJointMapCompletesWhatTheNamesCannotSay) {
  auto opt = options();
  opt.joint_map = {{"Hips", "A"}, {"Spine", "B"}};  // node --joint-map
  WireTracker sut(predictor, opt);
  kinematics::Skeleton other = fake_skeleton(12.0);
  other.joint_names = {"A", "B"};
  sut.on_skeleton(skeleton_msg("S2", 1, other), t0);
  const SubjectState& s2 = *sut.find("S2");
  EXPECT_TRUE(s2.to_model);
  EXPECT_EQ(count(s2, msgs::REJECT_REASON_SKELETON_MISMATCH), 0u);
}

TEST_F(TrackerTest, WrongValueCountAndDecodeFailuresAreCountedOnTheSubject) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  msgs::PoseFrame bad = pose_msg("S1", 1, 1, 1.0);
  bad.add_rotations_wxyz(1.0);  // 4 J + 1 values
  sut.on_pose(bad, t0);
  sut.on_decode_failure(transport::DecodeFailure{transport::DecodeError::kNonFinite, "pose/S1", "NaN"}, t0);
  sut.on_decode_failure(transport::DecodeFailure{transport::DecodeError::kBadTopic, "??", "bad topic"}, t0);
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(count(s, msgs::REJECT_REASON_SIZE_MISMATCH), 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_NON_FINITE), 1u);
  EXPECT_EQ(sut.unattributed().at(RejectReason::kBadTopic).count, 1u);
  EXPECT_FALSE(sut.take_notices().empty());
}

TEST_F(TrackerTest, ABadSubjectDoesNotDisturbTheOthers) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("good"), t0);
  sut.on_skeleton(skeleton_msg("bad"), t0);
  for (std::uint64_t f = 1; f <= 4; ++f) {
    sut.on_pose(pose_msg("good", f, f, static_cast<double>(f)), t0);
    sut.on_pose(pose_msg("bad", 7, f, 1.0), t0);  // the same frame again and again
    sut.on_decode_failure(transport::DecodeFailure{transport::DecodeError::kUnparsable, "pose/bad", "junk"}, t0);
  }
  auto windows = sut.compute_due();
  ASSERT_EQ(windows.size(), 1u);
  EXPECT_EQ(windows[0].subject, "good");
  EXPECT_EQ(sut.find("good")->frames_in, 4u);
  EXPECT_TRUE(sut.find("good")->rejected.empty());
  EXPECT_EQ(count(*sut.find("bad"), msgs::REJECT_REASON_DUPLICATE), 3u);
}

TEST_F(TrackerTest, DemonstrationSwitchesStyleFromTheNextWindowAndClearReturns) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 2);
  auto w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].window.style().source(), msgs::STYLE_SOURCE_HISTORY);

  sut.on_style(demo_msg("S1", 1, 3, 100.0), t0);
  const int encodes = predictor.encodes;
  sut.on_style(demo_msg("S1", 1, 3, 100.0), t0);  // re-sent: encoded once only
  EXPECT_EQ(predictor.encodes, encodes);
  EXPECT_EQ(sut.find("S1")->style.source, StyleSource::kDemonstration);
  feed(sut, "S1", 3, 4);
  w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].window.style().source(), msgs::STYLE_SOURCE_DEMONSTRATION);
  EXPECT_EQ(w[0].window.style().name(), "proud");
  EXPECT_EQ(w[0].window.style().request_sequence(), 1u);
  EXPECT_EQ(w[0].window.style().request_publisher_id(), "ui");
  // b = 100: the first predicted root x is 4 + 100.
  EXPECT_NEAR(w[0].window.frames().root_positions(0), 104.0, 1e-6);
  EXPECT_EQ(sut.status(t0).subjects(0).current_style().source(), msgs::STYLE_SOURCE_DEMONSTRATION);

  msgs::StyleDemo clear;
  *clear.mutable_header() = demo_msg("S1", 2, 3, 0).header();
  clear.mutable_clear();
  sut.on_style(clear, t0);
  feed(sut, "S1", 5, 6);
  w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].window.style().source(), msgs::STYLE_SOURCE_HISTORY);
  EXPECT_LT(w[0].window.frames().root_positions(0), 20.0);
}

TEST_F(TrackerTest, BadDemonstrationsAndUnknownPresetsAreRejectedAndTheStyleKept) {
  library.add("elderly", Eigen::VectorXf::Constant(1, 7.0f));
  WireTracker sut(predictor, options(), &library);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  sut.on_style(demo_msg("S1", 1, 2, 5.0), t0);  // 2 frames < demo_min 3
  msgs::StyleDemo preset;
  *preset.mutable_header() = demo_msg("S1", 2, 3, 0).header();
  preset.set_preset("nope");
  sut.on_style(preset, t0);
  msgs::StyleDemo wrong = demo_msg("S1", 3, 3, 0);
  wrong.mutable_demonstration()->set_skeleton_id(12345);
  sut.on_style(wrong, t0);
  const SubjectState& s = *sut.find("S1");
  EXPECT_EQ(count(s, msgs::REJECT_REASON_DEMO_TOO_SHORT), 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_UNKNOWN_PRESET), 1u);
  EXPECT_EQ(count(s, msgs::REJECT_REASON_DEMO_SKELETON), 1u);
  EXPECT_EQ(s.style.source, StyleSource::kHistory);

  preset.mutable_header()->set_sequence(4);
  preset.set_preset("elderly");
  sut.on_style(preset, t0);
  EXPECT_EQ(sut.find("S1")->style.source, StyleSource::kPreset);
  feed(sut, "S1", 1, 2);
  auto w = sut.compute_due();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].window.style().name(), "elderly");
  EXPECT_NEAR(w[0].window.frames().root_positions(0), 2.0 + 7.0, 1e-6);
}

TEST_F(TrackerTest, DemonstrationBeforeTheSkeletonWaitsForIt) {
  WireTracker sut(predictor, options());
  sut.on_style(demo_msg("S1", 1, 3, 3.0), t0);
  EXPECT_EQ(sut.find("S1")->style.source, StyleSource::kHistory);
  sut.on_skeleton(skeleton_msg("S1"), t0);
  EXPECT_EQ(sut.find("S1")->style.source, StyleSource::kDemonstration);
}

TEST_F(TrackerTest, SilentSubjectIsDroppedAndReported) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  sut.on_skeleton(skeleton_msg("S2"), t0);
  feed(sut, "S1", 1, 2);
  sut.on_pose(pose_msg("S2", 1, 1, 1.0), t0 + 900ms);
  EXPECT_TRUE(sut.expire(t0 + 500ms).empty());
  const auto dropped = sut.expire(t0 + 1500ms);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0], "S1");
  EXPECT_EQ(sut.find("S1"), nullptr);
  ASSERT_NE(sut.find("S2"), nullptr);
  const msgs::NodeStatus st = sut.status(t0 + 1500ms);
  EXPECT_EQ(st.subjects_dropped(), 1u);
  ASSERT_EQ(st.dropped_subjects_size(), 1);
  EXPECT_EQ(st.dropped_subjects(0).subject_id(), "S1");
  EXPECT_EQ(st.dropped_subjects(0).frames_in(), 2u);
  // It comes back as a new subject when it speaks again.
  sut.on_skeleton(skeleton_msg("S1", 2), t0 + 2000ms);
  EXPECT_NE(sut.find("S1"), nullptr);
}

TEST_F(TrackerTest, StatusCarriesCountersAndLatency) {
  WireTracker sut(predictor, options());
  sut.on_skeleton(skeleton_msg("S1"), t0);
  feed(sut, "S1", 1, 2);
  for (auto& w : sut.compute_due()) sut.record_published(w.subject, std::chrono::microseconds(300), t0);
  const msgs::NodeStatus st = sut.status(t0);
  ASSERT_EQ(st.subjects_size(), 1);
  EXPECT_EQ(st.subjects(0).frames_in(), 2u);
  EXPECT_EQ(st.subjects(0).windows_out(), 1u);
  EXPECT_EQ(st.subjects(0).compute_latency().sample_count(), 1u);
  EXPECT_EQ(st.compute_latency().p50().nanos(), 300000);
  EXPECT_EQ(st.model_id(), "fake@0");
}

// Sharding: the other shards' subjects are remembered only to say whether a peer serves them,
// which the peers' statuses tell.
TEST_F(TrackerTest, AnotherShardsSubjectsAreUnservedUntilTheirNodeIsHeardAndAfterItFallsSilent) {
  TrackerOptions o = options();
  o.shard_index = 0;
  o.shard_count = 2;
  o.shard_peer_timeout = 500ms;
  WireTracker sut(predictor, o);
  std::vector<std::string> mine, theirs;
  for (int i = 0; mine.size() < 2 || theirs.size() < 3; ++i) {
    const std::string id = "person-" + std::to_string(i);
    (shard_of(id, 2) == 0 ? mine : theirs).push_back(id);
  }
  theirs.resize(3);
  for (const auto& id : theirs) sut.on_pose(pose_msg(id, 1, 1, 1.0), t0);
  for (const auto& id : mine) sut.on_skeleton(skeleton_msg(id), t0);
  auto unserved = [](const msgs::NodeStatus& st) {
    return std::set<std::string>(st.unserved_subjects().begin(), st.unserved_subjects().end());
  };
  // No peer heard yet: every subject of shard 1 that was seen is unserved; ours never are.
  msgs::NodeStatus st = sut.status(t0);
  EXPECT_EQ(st.peer_shards_heard(), 0u);
  EXPECT_EQ(st.unserved_subject_count(), 3u);
  EXPECT_EQ(unserved(st), std::set<std::string>(theirs.begin(), theirs.end()));
  EXPECT_EQ(st.other_shard_messages(), 3u);
  // Shard 1's node speaks: served. Statuses of our own shard or of another shard count are not peers.
  msgs::NodeStatus peer;
  peer.set_shard_count(2);
  peer.set_shard_index(1);
  msgs::NodeStatus twin = peer, other_group = peer;
  twin.set_shard_index(0);
  other_group.set_shard_count(3);
  sut.on_peer_status(twin, t0 + 100ms);
  sut.on_peer_status(other_group, t0 + 100ms);
  EXPECT_EQ(sut.status(t0 + 100ms).unserved_subject_count(), 3u);
  sut.on_peer_status(peer, t0 + 100ms);
  st = sut.status(t0 + 200ms);
  EXPECT_EQ(st.peer_shards_heard(), 1u);
  EXPECT_EQ(st.unserved_subject_count(), 0u);
  EXPECT_EQ(st.unserved_subjects_size(), 0);
  // Silent for longer than the peer timeout: unserved again.
  st = sut.status(t0 + 700ms);
  EXPECT_EQ(st.peer_shards_heard(), 0u);
  EXPECT_EQ(st.unserved_subject_count(), 3u);
  // Subjects not seen within the subject timeout are forgotten, and so no longer reported.
  sut.expire(t0 + 1500ms);
  EXPECT_EQ(sut.status(t0 + 1500ms).unserved_subject_count(), 0u);
}

}  // namespace
}  // namespace stylecast::runtime
