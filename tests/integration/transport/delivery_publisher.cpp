// The publishing side of tests/integration/transport/delivery_test.cpp, a process of its own:
// binds a PUB on tcp loopback, writes the endpoint to a file, sends warm-up frames until the
// test creates the "go" file (the subscription has reached us: no slow-joiner loss), then
//   1. PACED sequence-numbered PoseFrames at RATE_HZ, the payload sizes taking turns
//      (subject "j<joints>" per size, frame_index 0, 1, ... per subject);
//   2. per size, BURST frames at full speed on subject "burst-j<joints>";
// and prints one line per burst: "burst <joints> <payload bytes> <messages> <seconds>".
// High-water marks are unlimited here: the test measures the transport, not the drop policy.
// Usage: delivery_publisher ENDPOINT_FILE GO_FILE PACED RATE_HZ BURST JOINTS...
#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "stylecast/common/atomic_file.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace {

namespace fs = std::filesystem;
namespace t = stylecast::transport;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// A PoseFrame of `joints` joints, every rotation a valid quaternion.
stylecast::msgs::PoseFrame frame_of(int joints) {
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(stylecast::kinematics::pose_dim(joints));
  pose.segment<3>(0) = Eigen::Vector3d(10, 90, -5);
  for (int j = 0; j < joints; ++j) pose(stylecast::kinematics::rotation_index(j)) = 0.001 * j;
  return t::pose_to_msg(t::PoseLayout{1, joints}, pose, 0);
}

void send(t::Publisher& pub, stylecast::msgs::PoseFrame& frame, const std::string& subject, std::uint64_t index) {
  const std::string topic = t::pose_topic(subject);
  frame.set_frame_index(index);
  frame.mutable_header()->set_subject_id(subject);
  *frame.mutable_header()->mutable_capture_time() = t::now_timestamp();
  pub.stamp(topic, *frame.mutable_header());
  pub.publish(topic, frame);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 7) {
    std::cerr << "usage: delivery_publisher ENDPOINT_FILE GO_FILE PACED RATE_HZ BURST JOINTS...\n";
    return 2;
  }
  try {
    const fs::path endpoint_file = argv[1], go_file = argv[2];
    const long paced = std::stol(argv[3]);
    const double rate_hz = std::stod(argv[4]);
    const long burst = std::stol(argv[5]);
    std::vector<int> joints;
    for (int i = 6; i < argc; ++i) joints.push_back(std::stoi(argv[i]));
    std::vector<stylecast::msgs::PoseFrame> frames;
    for (int j : joints) frames.push_back(frame_of(j));

    t::Context context;
    t::SocketOptions options;
    options.send_high_water_mark = 0;  // unlimited
    t::Publisher pub(context, "delivery", options);
    pub.set_linger(10s);  // what is queued at the end still goes out
    stylecast::write_file_atomically(endpoint_file, pub.bind("tcp://127.0.0.1:*") + "\n");

    stylecast::msgs::PoseFrame warmup = frame_of(1);
    const auto warmup_end = Clock::now() + 30s;
    for (std::uint64_t i = 0; !fs::exists(go_file); ++i) {
      if (Clock::now() > warmup_end) {
        std::cerr << "delivery_publisher: no " << go_file << " within 30 s\n";
        return 3;
      }
      send(pub, warmup, "warmup", i);
      std::this_thread::sleep_for(10ms);
    }

    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
    const auto start = Clock::now();
    std::vector<std::uint64_t> next_index(joints.size(), 0);
    for (long i = 0; i < paced; ++i) {
      std::this_thread::sleep_until(start + i * period);  // the schedule, not a wait for anything
      const std::size_t k = static_cast<std::size_t>(i) % joints.size();
      send(pub, frames[k], "j" + std::to_string(joints[k]), next_index[k]++);
    }
    for (std::size_t k = 0; k < joints.size(); ++k) {
      const std::string subject = "burst-j" + std::to_string(joints[k]);
      const auto t0 = Clock::now();
      for (long i = 0; i < burst; ++i) send(pub, frames[k], subject, static_cast<std::uint64_t>(i));
      const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      std::cout << "burst " << joints[k] << ' ' << frames[k].ByteSizeLong() << ' ' << burst << ' ' << seconds << std::endl;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "delivery_publisher: " << e.what() << '\n';
    return 1;
  }
}
