// Bags of stylecast topics: wire messages go in and come out byte for byte, with a protobuf
// schema any reader can decode, publish times and sequences from the headers; what the codec
// rejects is not recorded; `bag info` counts messages and the sequence numbers that never came.
#include <gtest/gtest.h>

#include <google/protobuf/descriptor.pb.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "stylecast/bag/bag.hpp"
#include "transport_samples.hpp"

namespace stylecast::bag {
namespace {

namespace fs = std::filesystem;
namespace tr = stylecast::transport;

fs::path scratch_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("stylecast_bag_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

TEST(Bag, WireMessagesComeBackByteForByteWithTheirSchemaAndHeaderTimes) {
  const fs::path p = scratch_file("wire.mcap");
  std::vector<tr::Multipart> sent;
  {
    BagWriter w(p);
    msgs::Skeleton skeleton = test::sample_skeleton_msg();
    sent.push_back(tr::encode("skeleton/S1", skeleton));
    for (int i = 1; i <= 40; ++i) {
      msgs::PoseFrame f = test::sample_pose_msg(static_cast<std::uint64_t>(100 + i));
      f.mutable_header()->set_sequence(static_cast<std::uint64_t>(i));
      sent.push_back(tr::encode("pose/S1", f));
    }
    sent.push_back(tr::encode("status/node-1", test::sample_status_msg()));
    std::uint64_t t = 1'000'000'000;
    for (const auto& frames : sent) EXPECT_FALSE(w.record(frames, t += 33'000'000).has_value());
    const auto garbage = w.record({"pose/S1", "stylecast.msgs.PoseFrame", "\xff\xff not protobuf"}, t);
    ASSERT_TRUE(garbage.has_value());
    EXPECT_EQ(garbage->error, tr::DecodeError::kUnparsable);
    w.close();
  }
  BagReader r(p);
  std::size_t i = 0;
  while (auto m = r.next()) {
    ASSERT_LT(i, sent.size());
    EXPECT_EQ(m->frames(), sent[i]) << i;
    EXPECT_EQ(m->publish_time_ns, 1704067200ull * 1'000'000'000ull + 502'000'000ull);
    if (m->topic == "pose/S1") {
      EXPECT_EQ(m->sequence, i);  // sequence i on message i (skeleton first)
    }
    ++i;
  }
  EXPECT_EQ(i, sent.size()) << "the rejected message was not recorded";
  EXPECT_TRUE(r.mcap().closed());
  // The schema is a FileDescriptorSet holding the type's file and its imports.
  const McapChannel* pose = nullptr;
  for (const auto& [id, c] : r.mcap().channels())
    if (c.topic == "pose/S1") pose = &c;
  ASSERT_NE(pose, nullptr);
  const McapSchema* schema = r.mcap().schema_of(*pose);
  ASSERT_NE(schema, nullptr);
  EXPECT_EQ(schema->name, "stylecast.msgs.PoseFrame");
  EXPECT_EQ(schema->encoding, "protobuf");
  google::protobuf::FileDescriptorSet set;
  ASSERT_TRUE(set.ParseFromString(schema->data));
  std::set<std::string> files;
  for (const auto& f : set.file()) files.insert(f.name());
  EXPECT_TRUE(files.count("google/protobuf/timestamp.proto"));
  EXPECT_EQ(set.file(set.file_size() - 1).message_type_size() > 0, true);
  fs::remove_all(p.parent_path());
}

TEST(Bag, InfoCountsMessagesRatesAndTheSequenceNumbersThatNeverArrived) {
  const fs::path p = scratch_file("gaps.mcap");
  {
    BagWriter w(p);
    std::uint64_t t = 5'000'000'000;
    for (std::uint64_t seq : {1, 2, 3, 6, 7, 8, 9, 10}) {  // 4 and 5 lost
      msgs::PoseFrame f = test::sample_pose_msg(seq);
      f.mutable_header()->set_sequence(seq);
      w.record(tr::encode("pose/S1", f), t += 100'000'000);  // 10 Hz
    }
    w.close();
  }
  const BagInfo info = read_bag_info(p);
  EXPECT_TRUE(info.closed);
  EXPECT_EQ(info.messages, 8u);
  ASSERT_EQ(info.topics.size(), 1u);
  const BagTopicInfo& t = info.topics[0];
  EXPECT_EQ(t.topic, "pose/S1");
  EXPECT_EQ(t.type, "stylecast.msgs.PoseFrame");
  ASSERT_TRUE(t.rate_hz.has_value());
  EXPECT_NEAR(*t.rate_hz, 10.0, 1e-9);
  EXPECT_EQ(t.report.sequence.missing, 2u);
  EXPECT_EQ(t.report.sequence.gaps, 1u);
  EXPECT_EQ(info.last_ns - info.first_ns, 700'000'000u);
  fs::remove_all(p.parent_path());
}

}  // namespace
}  // namespace stylecast::bag
