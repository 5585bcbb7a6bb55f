// Nothing lost, nothing twice, in order — from one process to another over tcp loopback.
// build/bin/delivery_publisher sends 10,000 sequence-numbered PoseFrames at 100 Hz (three
// payload sizes taking turns), then a burst of each size at full speed. This process counts
// every topic with the receivers' own gap detector (TopicStatistics): 0 missing, 0 duplicated,
// 0 out of order, frame indices strictly increasing; and it reports the one-way latency per
// payload size (p50 / p99, paced part) and each burst's rate, as the README's reliability
// section gives them. The subscriber's queue is unlimited: this measures the transport; the
// drop policy at a high-water mark is tested in tests/unit/transport/socket_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "child_process.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic_stats.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using test::kBin;


double seconds_between(const google::protobuf::Timestamp& from, const google::protobuf::Timestamp& to) {
  return static_cast<double>(to.seconds() - from.seconds()) + 1e-9 * static_cast<double>(to.nanos() - from.nanos());
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

struct PerTopic {
  std::uint64_t received = 0;
  std::optional<std::uint64_t> last_index;
  std::uint64_t index_not_increasing = 0;
  std::size_t payload_bytes = 0;
  std::vector<double> latency_s;
  Clock::time_point first{}, last{};
};

TEST(Delivery, TenThousandPacedFramesAndBurstsArriveAllOnceInOrder) {
  constexpr long kPaced = 10000;
  constexpr double kRateHz = 100;
  constexpr long kBurst = 5000;
  const std::vector<int> joints = {30, 250, 1024};  // payloads of about 1, 8 and 33 KB
  test::TempDir dir("stylecast_delivery_test_");
  const fs::path go = dir.path() / "go";
  std::vector<std::string> argv = {(kBin / "delivery_publisher").string(), (dir.path() / "pub.ep").string(),
                                   go.string(), std::to_string(kPaced), std::to_string(kRateHz), std::to_string(kBurst)};
  for (int j : joints) argv.push_back(std::to_string(j));
  test::ChildProcess publisher(argv, dir.path() / "pub.out", dir.path() / "pub.err");
  const std::string endpoint = test::wait_endpoint(dir.path() / "pub.ep", publisher, 20s);
  ASSERT_FALSE(endpoint.empty()) << test::read_text(dir.path() / "pub.err");

  transport::Context context;
  transport::SocketOptions options;
  options.receive_high_water_mark = 0;  // unlimited
  transport::Subscriber sub(context, options);
  sub.subscribe_prefix("pose/");
  sub.connect(endpoint);

  transport::TopicStatistics stats;
  std::map<std::string, PerTopic> topics;
  std::uint64_t rejected = 0;
  const std::uint64_t expected_total = kPaced + kBurst * static_cast<long>(joints.size());
  std::uint64_t measured = 0;
  // Generous bound: 100 s of paced frames, then the bursts; a stuck stream fails, not hangs.
  const auto deadline = Clock::now() + std::chrono::seconds(static_cast<long>(kPaced / kRateHz) + 120);
  bool go_sent = false;
  int quiet_after_exit = 0;
  while (measured < expected_total && Clock::now() < deadline) {
    auto got = sub.receive(200ms);
    if (!got) {
      // Exited (its linger hands over what it queued): five quiet receives in a row, and
      // whatever has not come will not.
      if (publisher.wait_for_exit(0ms) && ++quiet_after_exit >= 5) break;
      continue;
    }
    quiet_after_exit = 0;
    const auto now = Clock::now();
    if (!*got) {
      ++rejected;
      continue;
    }
    const transport::Envelope& e = **got;
    if (e.topic.name == "warmup") {
      if (!go_sent) std::ofstream(go) << "go\n";
      go_sent = true;
      continue;
    }
    const auto& frame = std::get<msgs::PoseFrame>(e.message);
    stats.feed(e, now);
    PerTopic& t = topics[e.topic.name];
    if (t.received == 0) t.first = now;
    t.last = now;
    ++t.received;
    ++measured;
    if (t.last_index && frame.frame_index() <= *t.last_index) ++t.index_not_increasing;
    t.last_index = frame.frame_index();
    t.payload_bytes = frame.ByteSizeLong();
    t.latency_s.push_back(seconds_between(frame.header().publish_time(), transport::now_timestamp()));
  }
  const auto code = publisher.wait_for_exit(20s);
  ASSERT_TRUE(code.has_value()) << "the publisher did not end";
  ASSERT_EQ(*code, 0) << test::read_text(dir.path() / "pub.err");
  EXPECT_EQ(rejected, 0u);

  // Burst send times, as the publisher measured them.
  std::map<int, double> burst_send_s;
  {
    std::istringstream out(test::read_text(dir.path() / "pub.out"));
    std::string word;
    int j = 0;
    std::size_t bytes = 0;
    long count = 0;
    double s = 0;
    while (out >> word >> j >> bytes >> count >> s)
      if (word == "burst") burst_send_s[j] = s;
  }

  std::ostringstream table;
  table << std::fixed << std::setprecision(2);
  table << "payload (bytes) | paced: received / sent, p50 / p99 one-way latency (ms) | burst: received / sent, "
           "messages/s, MB/s (at the subscriber)\n";
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const int j = joints[k];
    const std::string paced_subject = "j" + std::to_string(j), burst_subject = "burst-j" + std::to_string(j);
    // The sizes take turns: the first kPaced % sizes of them get one frame more.
    const long sizes = static_cast<long>(joints.size());
    const long paced_sent = kPaced / sizes + (static_cast<long>(k) < kPaced % sizes ? 1 : 0);
    for (const auto& [subject, sent] : {std::pair<std::string, long>{paced_subject, paced_sent}, {burst_subject, kBurst}}) {
      SCOPED_TRACE(subject);
      const PerTopic& t = topics[subject];
      EXPECT_EQ(t.received, static_cast<std::uint64_t>(sent));
      EXPECT_EQ(t.index_not_increasing, 0u);
      EXPECT_EQ(t.last_index.value_or(0) + 1, static_cast<std::uint64_t>(sent)) << "the last frame is missing";
      const auto report = stats.report(transport::pose_topic(subject));
      ASSERT_TRUE(report.has_value());
      EXPECT_EQ(report->sequence.missing, 0u);
      EXPECT_EQ(report->sequence.gaps, 0u);
      EXPECT_EQ(report->sequence.duplicates, 0u);
      EXPECT_EQ(report->sequence.out_of_order, 0u);
      EXPECT_EQ(report->sequence.restarts, 0u);
    }
    const PerTopic& p = topics[paced_subject];
    const PerTopic& b = topics[burst_subject];
    const double burst_s = std::max(1e-6, std::chrono::duration<double>(b.last - b.first).count());
    const double rate = static_cast<double>(b.received) / burst_s;
    table << std::setw(15) << p.payload_bytes << " | " << p.received << " / " << paced_sent << ", "
          << 1e3 * quantile(p.latency_s, 0.5) << " / " << 1e3 * quantile(p.latency_s, 0.99) << " | " << b.received
          << " / " << kBurst << ", " << std::setprecision(0) << rate << ", " << std::setprecision(1)
          << rate * static_cast<double>(b.payload_bytes) / 1e6 << " (sent in " << std::setprecision(3)
          << burst_send_s[j] << " s)\n"
          << std::setprecision(2);
    // Loopback latency of a paced frame is a fraction of a frame period; a p50 of 10 ms
    // (a whole period at 100 Hz) would mean frames queue up somewhere.
    EXPECT_LT(quantile(p.latency_s, 0.5), 0.010) << paced_subject;
    EXPECT_GT(quantile(p.latency_s, 0.5), 0.0) << paced_subject << ": latency must be positive";
  }
  std::cout << table.str();
  RecordProperty("delivery_table", table.str());
}

}  // namespace
}  // namespace stylecast
