// Fault injection: each fault does what its documentation says, is counted and logged, and
// is reproducible from the seed.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "faults.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::sim {
namespace {

using namespace std::chrono_literals;
using transport::DecodeError;

const SteadyClock::time_point kStart = SteadyClock::time_point(100s);
const std::string kTopic = "pose/s";

transport::PoseLayout layout() {
  kinematics::Skeleton skeleton;
  skeleton.joint_names = {"Hips", "Head"};
  skeleton.parents = {-1, 0};
  skeleton.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 10, 0)};
  skeleton.end_sites = {std::nullopt, std::nullopt};
  skeleton.rotation_orders = {kinematics::EulerOrder::kZXY, kinematics::EulerOrder::kZXY};
  return transport::PoseLayout::of(skeleton);
}

SteadyClock::time_point deadline_of(std::uint64_t index) { return kStart + std::chrono::milliseconds(10 * index); }

// Frame `index` as the simulator stamps it: sequence index + 1.
msgs::PoseFrame frame(std::uint64_t index) {
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(kinematics::pose_dim(2));
  pose(0) = static_cast<double>(index);
  pose(4) = 0.1;
  msgs::PoseFrame f = transport::pose_to_msg(layout(), pose, index);
  f.mutable_header()->set_subject_id("s");
  f.mutable_header()->set_publisher_id("sim");
  f.mutable_header()->set_sequence(index + 1);
  *f.mutable_header()->mutable_capture_time() = transport::to_timestamp(deadline_of(index));
  return f;
}

std::vector<transport::Multipart> run(FaultyPoseOutbox& sut, int frames) {
  for (int i = 0; i < frames; ++i) sut.submit(kTopic, frame(static_cast<std::uint64_t>(i)), deadline_of(i));
  sut.flush(kTopic);
  return sut.take_due(SteadyClock::time_point::max());
}

std::uint64_t sequence_of(const transport::Multipart& message) {
  auto decoded = transport::decode_as<msgs::PoseFrame>(message);
  EXPECT_TRUE(decoded) << decoded.error().message;
  return decoded ? decoded->header().sequence() : 0;
}

std::set<std::uint64_t> sequences(const std::vector<FaultRecord>& records, Fault fault) {
  std::set<std::uint64_t> out;
  for (const FaultRecord& r : records)
    if (r.fault == fault) out.insert(r.sequence);
  return out;
}

TEST(FaultyPoseOutbox, WithoutFaultsEveryFrameGoesOutOnceInOrderWhenDue) {
  FaultyPoseOutbox sut(FaultOptions{});
  for (int i = 0; i < 100; ++i) sut.submit(kTopic, frame(i), deadline_of(i));
  EXPECT_EQ(sut.next_due(), deadline_of(0));
  EXPECT_EQ(sut.take_due(deadline_of(50)).size(), 51u);  // 0..50
  const auto rest = sut.take_due(SteadyClock::time_point::max());
  ASSERT_EQ(rest.size(), 49u);
  for (std::size_t i = 0; i < rest.size(); ++i) EXPECT_EQ(sequence_of(rest[i]), 52 + i);
  EXPECT_TRUE(sut.empty());
  EXPECT_EQ(sut.messages_out(), 100u);
  EXPECT_TRUE(sut.take_records().empty());
  for (const Fault f : kAllFaults) EXPECT_EQ(sut.counts()[f], 0u) << to_string(f);
}

TEST(FaultyPoseOutbox, DropSendsNothingAndLogsEachSequence) {
  FaultOptions options;
  options.drop_p = 1.0;
  FaultyPoseOutbox sut(options);
  EXPECT_TRUE(run(sut, 20).empty());
  EXPECT_EQ(sut.counts()[Fault::kDrop], 20u);
  const auto records = sut.take_records();
  ASSERT_EQ(records.size(), 20u);
  EXPECT_EQ(records[3].sequence, 4u);
  EXPECT_EQ(records[3].frame_index, 3u);
  EXPECT_EQ(records[3].subject, "s");
  EXPECT_EQ(records[3].when, deadline_of(3));
}

TEST(FaultyPoseOutbox, DuplicateSendsTheSameSequenceTwice) {
  FaultOptions options;
  options.duplicate_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 10);
  ASSERT_EQ(out.size(), 20u);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(sequence_of(out[i]), i / 2 + 1);
  EXPECT_EQ(sut.counts()[Fault::kDuplicate], 10u);
}

TEST(FaultyPoseOutbox, ReorderSendsAFrameAfterItsSuccessor) {
  FaultOptions options;
  options.reorder_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 10);
  ASSERT_EQ(out.size(), 10u);
  const std::vector<std::uint64_t> expected = {2, 1, 4, 3, 6, 5, 8, 7, 10, 9};
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(sequence_of(out[i]), expected[i]);
  EXPECT_EQ(sut.counts()[Fault::kReorder], 5u);
  EXPECT_EQ(sequences(sut.take_records(), Fault::kReorder), (std::set<std::uint64_t>{1, 3, 5, 7, 9}));
}

TEST(FaultyPoseOutbox, FrameHeldForASwapAtTheEndGoesOutUncounted) {
  FaultOptions options;
  options.reorder_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 1);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(sequence_of(out[0]), 1u);
  EXPECT_EQ(sut.counts()[Fault::kReorder], 0u);
}

TEST(FaultyPoseOutbox, NanIsRejectedAsNonFiniteNamingTheValue) {
  FaultOptions options;
  options.nan_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 50);
  const auto records = sut.take_records();
  ASSERT_EQ(out.size(), 50u);
  ASSERT_EQ(records.size(), 50u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto decoded = transport::decode(out[i]);
    ASSERT_FALSE(decoded);
    EXPECT_EQ(decoded.error().error, DecodeError::kNonFinite);
    EXPECT_NE(decoded.error().message.find(records[i].detail + " is nan"), std::string::npos)
        << decoded.error().message << " vs " << records[i].detail;
  }
  EXPECT_EQ(sut.counts()[Fault::kNan], 50u);
}

TEST(FaultyPoseOutbox, TruncatedPayloadsNeverDecode) {
  FaultOptions options;
  options.truncate_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 500);
  ASSERT_EQ(out.size(), 500u);
  std::set<DecodeError> seen;
  for (const auto& message : out) {
    const auto decoded = transport::decode(message);
    ASSERT_FALSE(decoded);
    seen.insert(decoded.error().error);
    EXPECT_TRUE(decoded.error().error == DecodeError::kUnparsable || decoded.error().error == DecodeError::kSizeMismatch ||
                decoded.error().error == DecodeError::kMissingField)
        << decoded.error().message;
  }
  EXPECT_TRUE(seen.count(DecodeError::kUnparsable));
  EXPECT_EQ(sut.counts()[Fault::kTruncate], 500u);
}

TEST(FaultyPoseOutbox, GarbagePayloadsAreUnparsableButKeepTheirTopic) {
  FaultOptions options;
  options.garbage_p = 1.0;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 500);
  ASSERT_EQ(out.size(), 500u);
  for (const auto& message : out) {
    EXPECT_EQ(message[0], kTopic);
    const auto decoded = transport::decode(message);
    ASSERT_FALSE(decoded);
    EXPECT_EQ(decoded.error().error, DecodeError::kUnparsable) << decoded.error().message;
  }
  EXPECT_EQ(sut.counts()[Fault::kGarbage], 500u);
}

TEST(FaultyPoseOutbox, JitterDelaysButNeverReorders) {
  FaultOptions options;
  options.jitter_ms = 25.0;  // more than the 10 ms between frames
  FaultyPoseOutbox sut(options);
  for (int i = 0; i < 100; ++i) sut.submit(kTopic, frame(i), deadline_of(i));
  std::uint64_t expected = 1;
  bool delayed = false;
  for (auto now = kStart; !sut.empty(); now += 100us) {
    for (const auto& message : sut.take_due(now)) {
      const std::uint64_t sequence = sequence_of(message);
      ASSERT_EQ(sequence, expected++);
      const auto deadline = deadline_of(sequence - 1);
      EXPECT_GE(now, deadline);
      delayed = delayed || now - deadline > 10ms;
    }
  }
  EXPECT_TRUE(delayed);
  EXPECT_EQ(sut.counts()[Fault::kJitter], 100u);
}

TEST(FaultyPoseOutbox, AtMostOneFaultChangesAFrameAndDuplicatesAreIntact) {
  FaultOptions options;
  options.drop_p = options.nan_p = options.truncate_p = options.garbage_p = 0.3;
  options.duplicate_p = options.reorder_p = 0.3;
  FaultyPoseOutbox sut(options);
  (void)run(sut, 2000);
  std::map<std::uint64_t, std::set<Fault>> faults;
  for (const FaultRecord& r : sut.take_records()) faults[r.sequence].insert(r.fault);
  int content = 0;
  for (const auto& [sequence, set] : faults) {
    const int changed = int(set.count(Fault::kDrop)) + int(set.count(Fault::kNan)) + int(set.count(Fault::kTruncate)) +
                        int(set.count(Fault::kGarbage));
    EXPECT_LE(changed, 1) << "sequence " << sequence;
    if (changed) {
      ++content;
      EXPECT_FALSE(set.count(Fault::kDuplicate) || set.count(Fault::kReorder)) << "sequence " << sequence;
    }
  }
  EXPECT_GT(content, 1000);
}

TEST(FaultyPoseOutbox, SameSeedSameFaultsAndOneFaultDoesNotMoveAnother) {
  auto drops = [](FaultOptions options) {
    FaultyPoseOutbox sut(options);
    (void)run(sut, 1000);
    return sequences(sut.take_records(), Fault::kDrop);
  };
  FaultOptions options;
  options.drop_p = 0.1;
  options.seed = 42;
  const auto reference = drops(options);
  EXPECT_EQ(drops(options), reference);
  FaultOptions more = options;
  more.duplicate_p = 0.3;
  more.jitter_ms = 5;
  more.reorder_p = 0.2;
  EXPECT_EQ(drops(more), reference);
  FaultOptions other_seed = options;
  other_seed.seed = 43;
  EXPECT_NE(drops(other_seed), reference);
}

TEST(FaultyPoseOutbox, NanBurstSpoilsTheNextFramesAndCountsEachOne) {
  FaultOptions options;
  options.nan_p = 0.02;
  options.nan_burst = 4;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 3000);
  const std::set<std::uint64_t> spoilt = sequences(sut.take_records(), Fault::kNan);
  std::set<std::uint64_t> non_finite;
  for (const auto& message : out)
    if (auto d = transport::decode(message); !d && d.error().error == DecodeError::kNonFinite) {
      auto parsed = std::make_unique<msgs::PoseFrame>();
      ASSERT_TRUE(parsed->ParseFromString(message[2]));
      non_finite.insert(parsed->header().sequence());
    }
  EXPECT_EQ(non_finite, spoilt);
  EXPECT_EQ(sut.counts()[Fault::kNan], spoilt.size());
  // Runs of at least 4 (two strikes may touch); a run of exactly 4 must exist at this rate.
  int runs = 0, of_four = 0;
  for (auto it = spoilt.begin(); it != spoilt.end();) {
    std::uint64_t length = 1;
    auto next = std::next(it);
    while (next != spoilt.end() && *next == *it + length) ++length, ++next;
    EXPECT_GE(length, 4u) << "run from sequence " << *it;
    ++runs;
    of_four += length == 4;
    it = next;
  }
  EXPECT_GT(runs, 20);
  EXPECT_GT(of_four, 10);
  // The draws that decide a strike are the same as without bursts: strikes start where
  // single NaNs would have been.
  FaultOptions single = options;
  single.nan_burst = 1;
  FaultyPoseOutbox reference(single);
  (void)run(reference, 3000);
  for (const std::uint64_t s : sequences(reference.take_records(), Fault::kNan)) EXPECT_TRUE(spoilt.count(s)) << s;
}

TEST(FaultyPoseOutbox, CountsFollowTheProbabilities) {
  FaultOptions options;
  options.drop_p = 0.1;
  options.duplicate_p = 0.05;
  FaultyPoseOutbox sut(options);
  const auto out = run(sut, 20000);
  // 4 standard deviations: fails by chance about once in 16,000 seeds (this one is fixed).
  EXPECT_NEAR(static_cast<double>(sut.counts()[Fault::kDrop]), 2000.0, 4 * std::sqrt(20000 * 0.1 * 0.9));
  EXPECT_NEAR(static_cast<double>(sut.counts()[Fault::kDuplicate]), 0.05 * 18000, 4 * std::sqrt(18000 * 0.05 * 0.95));
  EXPECT_EQ(out.size(), 20000 - sut.counts()[Fault::kDrop] + sut.counts()[Fault::kDuplicate]);
}

TEST(FaultCounts, TextListsEveryFault) {
  FaultCounts counts;
  counts.add(Fault::kDrop, 3);
  counts.add(Fault::kSkipped, 12);
  EXPECT_EQ(counts.to_text(),
            "drop 3, duplicate 0, reorder 0, jitter 0, nan 0, truncate 0, garbage 0, pause 0, skipped 12");
}

TEST(FaultOptions, ValidateNamesTheFlag) {
  auto message_of = [](const FaultOptions& options) {
    try {
      options.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  FaultOptions drop;
  drop.drop_p = 1.5;
  EXPECT_NE(message_of(drop).find("--drop 1.5"), std::string::npos) << message_of(drop);
  FaultOptions half_pause;
  half_pause.pause_every_s = 2.0;
  EXPECT_NE(message_of(half_pause).find("--pause-for"), std::string::npos);
  FaultOptions endless;
  endless.pause_every_s = 1.0;
  endless.pause_for_s = 1.0;
  EXPECT_NE(message_of(endless).find("shorter than --pause-every"), std::string::npos);
  FaultOptions jitter;
  jitter.jitter_ms = -1;
  EXPECT_NE(message_of(jitter).find("--jitter-ms"), std::string::npos);
  EXPECT_EQ(message_of(FaultOptions{}), "");
}

TEST(PauseSchedule, FreezesForAWhileEveryPeriodAfterTheFirst) {
  const PauseSchedule sut(kStart, 1.0, 0.4);
  EXPECT_FALSE(sut.window_at(kStart));
  EXPECT_FALSE(sut.window_at(kStart + 400ms)) << "the first period always runs";
  EXPECT_FALSE(sut.window_at(kStart + 999ms));
  const auto first = sut.window_at(kStart + 1s);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->index, 1u);
  EXPECT_EQ(first->start, kStart + 1s);
  EXPECT_EQ(first->end, kStart + 1400ms);
  EXPECT_TRUE(sut.window_at(kStart + 1399ms));
  EXPECT_FALSE(sut.window_at(kStart + 1400ms));
  const auto second = sut.window_at(kStart + 2200ms);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->index, 2u);
  EXPECT_FALSE(PauseSchedule().window_at(kStart + 1s));
  EXPECT_THROW(PauseSchedule(kStart, 1.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::sim
