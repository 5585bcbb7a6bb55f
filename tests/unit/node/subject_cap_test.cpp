// What a flood of attacker-chosen names and payloads may cost the node: the subject cap
// (max_subjects, overflow counted SUBJECT_LIMIT, one log key), the shared budget of messages
// held for a skeleton (max_pending_bytes), and the log's bounded (subject, reason) keys.
// No sockets: messages go through the wire edge into SubjectTracker, as the node's receive loop does.
#include <gtest/gtest.h>

#include <set>

#include "fake_predictor.hpp"
#include "stylecast/runtime/log.hpp"
#include "stylecast/runtime/subject_tracker.hpp"
#include "wire_tracker.hpp"

namespace stylecast::runtime {
namespace {

using namespace std::chrono_literals;
using test::WireTracker;

/// Fills the header the way a publisher "sim" would. A fixed capture time: messages of the
/// same shape then have the same size, which the byte-budget tests count in.
template <typename Msg>
Msg from_sim(Msg m, const std::string& subject, std::uint64_t sequence) {
  m.mutable_header()->set_publisher_id("sim");
  m.mutable_header()->set_sequence(sequence);
  m.mutable_header()->set_subject_id(subject);
  m.mutable_header()->mutable_capture_time()->set_seconds(1'800'000'000);
  m.mutable_header()->mutable_capture_time()->set_nanos(500'000'000);
  return m;
}

const transport::PoseLayout& layout() {
  static const transport::PoseLayout l = transport::PoseLayout::of(test::fake_skeleton());
  return l;
}

msgs::Skeleton skeleton_of(const std::string& subject) {
  return from_sim(transport::skeleton_to_msg(test::fake_skeleton(), 1.0 / 30.0), subject, 1);
}

msgs::PoseFrame frame_of(const std::string& subject, std::uint64_t index) {
  return from_sim(transport::pose_to_msg(layout(), Eigen::VectorXd::Zero(kinematics::pose_dim(2)), index), subject,
                  index);
}

msgs::StyleDemo demo_of(const std::string& subject, int frames) {
  msgs::StyleDemo d;
  *d.mutable_demonstration() =
      transport::clip_to_msg(layout(), kinematics::PoseSequence::Zero(frames, kinematics::pose_dim(2)), 1.0 / 30.0);
  return from_sim(d, subject, 1);
}

std::uint64_t unattributed(const WireTracker& t, msgs::RejectReason reason) {
  auto it = t.unattributed().find(static_cast<RejectReason>(reason));
  return it == t.unattributed().end() ? 0 : it->second.count;
}

std::uint64_t rejected(const WireTracker& t, const std::string& subject, msgs::RejectReason reason) {
  const SubjectState* s = t.find(subject);
  if (!s) return 0;
  auto it = s->rejected.find(static_cast<RejectReason>(reason));
  return it == s->rejected.end() ? 0 : it->second.count;
}

struct SubjectCapTest : ::testing::Test {
  test::FakePredictor predictor;
  Clock::time_point t0 = Clock::now();
};

TEST_F(SubjectCapTest, SubjectsBeyondTheCapAreRefusedCountedOnceEachAndLoggedUnderOneKey) {
  TrackerOptions o;
  o.max_subjects = 4;
  WireTracker sut(predictor, o);
  sut.on_skeleton(skeleton_of("real"), t0);
  sut.on_pose(frame_of("real", 1), t0);
  sut.take_notices();

  // 5000 ids, each through every path that used to create a subject.
  std::uint64_t sent = 0;
  for (int i = 0; i < 5000; ++i) {
    const std::string id = "flood" + std::to_string(i);
    sut.on_pose(frame_of(id, 1), t0);
    sut.on_skeleton(skeleton_of(id), t0);
    sut.on_style(demo_of(id, 5), t0);
    sut.on_decode_failure(transport::DecodeFailure{transport::DecodeError::kUnparsable, "pose/" + id, "junk"}, t0);
    sent += 4;
  }
  EXPECT_EQ(sut.subjects().size(), 4u);
  // The first three flood ids took the free slots (their 4 messages each are theirs).
  EXPECT_EQ(sut.subjects_refused(), sent - 3 * 4);
  EXPECT_EQ(unattributed(sut, msgs::REJECT_REASON_SUBJECT_LIMIT), sut.subjects_refused());
  EXPECT_NE(sut.unattributed().at(RejectReason::kSubjectLimit).last_message.find("flood4999"),
            std::string::npos);
  EXPECT_EQ(sut.find("flood4999"), nullptr);

  // The log sees one key for all refusals, however many ids.
  std::set<std::pair<std::string, std::string>> keys;
  std::size_t limit_notices = 0;
  for (const auto& n : sut.take_notices()) {
    keys.insert({n.subject, n.key});
    if (n.key == "subject_limit") {
      ++limit_notices;
      EXPECT_TRUE(n.subject.empty());
    }
  }
  EXPECT_EQ(limit_notices, sut.subjects_refused());
  EXPECT_LT(keys.size(), 20u);

  // The subject that was there first is served as before.
  sut.on_pose(frame_of("real", 2), t0);
  const auto windows = sut.compute_due();
  ASSERT_EQ(windows.size(), 1u);
  EXPECT_EQ(windows[0].subject, "real");
  EXPECT_EQ(sut.find("real")->frames_in, 2u);

  // The status says how far the node goes and how much it refused.
  const msgs::NodeStatus st = sut.status(t0);
  EXPECT_EQ(st.max_subjects(), 4u);
  EXPECT_EQ(st.subjects_size(), 4);
  bool reported = false;
  for (const auto& r : st.unattributed_rejected())
    if (r.reason() == msgs::REJECT_REASON_SUBJECT_LIMIT) reported = r.count() == sut.subjects_refused();
  EXPECT_TRUE(reported);
}

TEST_F(SubjectCapTest, ASlotFreedByTheTimeoutTakesTheNextNewSubject) {
  TrackerOptions o;
  o.max_subjects = 2;
  o.subject_timeout = 1000ms;
  WireTracker sut(predictor, o);
  sut.on_skeleton(skeleton_of("a"), t0);
  sut.on_skeleton(skeleton_of("b"), t0);
  sut.on_skeleton(skeleton_of("c"), t0);
  EXPECT_EQ(sut.find("c"), nullptr);
  EXPECT_EQ(sut.subjects_refused(), 1u);
  sut.on_pose(frame_of("a", 1), t0 + 900ms);  // a stays alive, b goes silent
  EXPECT_EQ(sut.expire(t0 + 1500ms), std::vector<std::string>{"b"});
  sut.on_skeleton(skeleton_of("c"), t0 + 1500ms);
  ASSERT_NE(sut.find("c"), nullptr);
  EXPECT_EQ(sut.subjects_refused(), 1u);
  sut.on_skeleton(skeleton_of("d"), t0 + 1500ms);
  EXPECT_EQ(sut.subjects_refused(), 2u);
}

TEST_F(SubjectCapTest, FramesHeldForSkeletonsShareOneByteBudget) {
  const std::size_t frame_bytes = frame_of("s9", 1).ByteSizeLong();  // ids of one length: one size
  TrackerOptions o;
  o.pending_frames = 64;
  o.max_pending_bytes = 10 * frame_bytes;  // ten frames, whoever they belong to
  o.subject_timeout = 1000ms;
  WireTracker sut(predictor, o);
  for (int s = 0; s < 5; ++s)
    for (std::uint64_t f = 1; f <= 4; ++f) sut.on_pose(frame_of("s" + std::to_string(s), f), t0);
  EXPECT_LE(sut.pending_bytes(), o.max_pending_bytes);
  std::uint64_t held = 0, refused = 0;
  for (const auto& [id, s] : sut.subjects()) {
    held += s.pending_poses.size();
    refused += rejected(sut, id, msgs::REJECT_REASON_UNKNOWN_SKELETON);
  }
  EXPECT_EQ(held, 10u);
  EXPECT_EQ(refused, 10u);
  EXPECT_NE(sut.find("s4")->rejected.at(RejectReason::kUnknownSkeleton).last_message.find("limit"),
            std::string::npos);

  // The skeleton replays what was held and gives the bytes back; so does the timeout.
  sut.on_skeleton(skeleton_of("s0"), t0);
  EXPECT_EQ(sut.find("s0")->frames_in, 4u);
  EXPECT_EQ(sut.pending_bytes(), 6 * frame_bytes);
  sut.on_pose(frame_of("s4", 1), t0);  // room again for a late subject's frame
  EXPECT_EQ(sut.find("s4")->pending_poses.size(), 1u);
  sut.on_pose(frame_of("s0", 5), t0 + 900ms);
  sut.expire(t0 + 1500ms);
  EXPECT_EQ(sut.subjects().size(), 1u);
  EXPECT_EQ(sut.pending_bytes(), 0u);
}

TEST_F(SubjectCapTest, DemonstrationsHeldForSkeletonsCountAgainstTheSameBudget) {
  const std::size_t demo_bytes = demo_of("x", 50).ByteSizeLong();
  TrackerOptions o;
  o.max_pending_bytes = 2 * demo_bytes + demo_bytes / 2;
  WireTracker sut(predictor, o);
  sut.on_style(demo_of("a", 50), t0);
  sut.on_style(demo_of("b", 50), t0);
  sut.on_style(demo_of("c", 50), t0);  // no room
  EXPECT_TRUE(sut.find("a")->pending_demo.has_value());
  EXPECT_FALSE(sut.find("c")->pending_demo.has_value());
  EXPECT_EQ(rejected(sut, "c", msgs::REJECT_REASON_UNKNOWN_SKELETON), 1u);
  EXPECT_EQ(sut.pending_bytes(), 2 * demo_bytes);
  // A newer demonstration replaces the held one: its bytes are not counted twice.
  msgs::StyleDemo newer = demo_of("a", 50);
  newer.mutable_header()->set_sequence(2);
  sut.on_style(newer, t0);
  EXPECT_EQ(sut.pending_bytes(), 2 * demo_bytes);
  sut.on_skeleton(skeleton_of("a"), t0);  // applies it
  EXPECT_EQ(sut.find("a")->style.source, StyleSource::kDemonstration);
  EXPECT_EQ(sut.pending_bytes(), demo_bytes);
}

TEST_F(SubjectCapTest, ACapOfZeroIsRefused) {
  TrackerOptions o;
  o.max_subjects = 0;
  EXPECT_THROW(SubjectTracker(predictor, o), std::invalid_argument);
}

TEST(RateLimitedLogKeys, KeysFromTheWireAreBoundedAndIdleOnesForgotten) {
  using LogClock = RateLimitedLog::Clock;
  const auto t = LogClock::now();
  RateLimitedLog log(1000ms, 8);
  int printed = 0;
  for (int i = 0; i < 1000; ++i) printed += log.log(LogLevel::kInfo, "s" + std::to_string(i), "non_finite", "x", t);
  EXPECT_LE(log.keys(), 9u);
  // Eight keys had room; the other 992 shared one entry: one line for all of them.
  EXPECT_EQ(printed, 9);
  // A period later the idle keys are forgotten and new ones get room (and log) again.
  EXPECT_TRUE(log.log(LogLevel::kInfo, "late", "non_finite", "x", t + 1500ms));
  EXPECT_TRUE(log.log(LogLevel::kInfo, "later", "non_finite", "x", t + 1500ms));
  EXPECT_LE(log.keys(), 9u);
  // A known key is still rate-limited.
  EXPECT_FALSE(log.log(LogLevel::kInfo, "late", "non_finite", "x", t + 1600ms));
}

}  // namespace
}  // namespace stylecast::runtime
