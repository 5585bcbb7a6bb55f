// stylecast-ros1 against ROS's own tools: a ROS master (Debian's rosmaster) on a free loopback
// port, a simulator and a node on the stylecast bus, the bridge between them, and `rostopic echo
// -n 1` (ROS's tool, Python, written by no one here) receiving a visualization_msgs/MarkerArray
// whose joint points are the window's joint positions in metres, Z up, stamped with the
// window's capture time. Bounded, free ports, every process reaped by ChildProcess.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>
#include <yaml-cpp/yaml.h>

#include "free_port.hpp"
#include "test_processes.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
namespace tr = transport;
using namespace std::chrono_literals;
using namespace test;

/// Debian's rosmaster on a free loopback port, the ROS environment of every process started
/// after it set (they inherit this one's); its URI once its port accepts ("" if it did not
/// within 30 s). The bridge refuses to start without a master (exit 1), and rosmaster takes a
/// second or so (more under ASan) to listen.
std::string start_master(TestProcesses& procs) {
  const int port = free_tcp_port();
  const std::string master = "http://127.0.0.1:" + std::to_string(port);
  ::setenv("ROS_MASTER_URI", master.c_str(), 1);
  ::setenv("ROS_IP", "127.0.0.1", 1);
  ::setenv("ROS_HOME", procs.file("ros").c_str(), 1);  // logs
  procs.start("master", {"/usr/bin/rosmaster", "--core", "-p", std::to_string(port)});
  const auto by = std::chrono::steady_clock::now() + 30s;
  while (!tcp_port_accepts(port) && std::chrono::steady_clock::now() < by) {
    if (procs["master"].wait_for_exit(0ms).has_value()) return "";
    std::this_thread::sleep_for(50ms);
  }
  return tcp_port_accepts(port) ? master : "";
}

std::int64_t capture_ns(const msgs::PredictedWindow& w) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             tr::to_system_time(w.header().capture_time()).time_since_epoch())
      .count();
}

TEST(Ros1Bridge, RostopicEchoReceivesTheWindowsJointPositionsAsAMarkerArray) {
  const fs::path take = test::take("walk_normal_001");
  if (!fs::exists(take)) GTEST_SKIP() << "absent: " << take;
  for (const char* tool : {"/usr/bin/rosmaster", "/usr/bin/rostopic"})
    if (!fs::exists(tool)) GTEST_SKIP() << tool << " not installed (scripts/setup installs ROS 1's core)";
  TestProcesses procs("stylecast_ros1_");
  const std::string master = start_master(procs);
  ASSERT_FALSE(master.empty()) << procs.log("master");
  const auto eps = procs.start_sim_and_node(take, "walker");
  ASSERT_FALSE(eps.sim.empty()) << procs.log("sim");
  ASSERT_FALSE(eps.node.empty()) << procs.log("node");
  const std::string& sim_ep = eps.sim;
  const std::string& node_ep = eps.node;
  // The windows as the node sends them, to compare with what ROS receives.
  tr::Context context;
  tr::Subscriber listener(context);
  listener.connect(node_ep);
  listener.subscribe_prefix("prediction/");

  ChildProcess* bridge = &procs.start("bridge", {(kBin / "stylecast-ros1").string(), "--sub", node_ep, sim_ep});
  const auto publishing_by = std::chrono::steady_clock::now() + 30s;
  while (procs.log("bridge").find("publishing /stylecast/prediction/walker") == std::string::npos &&
         std::chrono::steady_clock::now() < publishing_by) {
    ASSERT_FALSE(bridge->wait_for_exit(0ms).has_value()) << procs.log("bridge") << procs.log("master");
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_NE(procs.log("bridge").find("publishing /stylecast/prediction/walker"), std::string::npos)
      << procs.log("bridge");

  ChildProcess& echo = procs.start("echo", {"/usr/bin/rostopic", "echo", "-n", "1", "/stylecast/prediction/walker"});
  ASSERT_EQ(echo.wait_for_exit(40s), 0) << procs.log("echo") << procs.out("echo");
  std::map<std::int64_t, msgs::PredictedWindow> windows;
  while (auto received = listener.receive(200ms))
    if (*received)
      if (const auto* w = std::get_if<msgs::PredictedWindow>(&(**received).message)) windows[capture_ns(*w)] = *w;
  ASSERT_FALSE(windows.empty());

  // rostopic prints YAML documents ending with "---".
  const std::vector<YAML::Node> docs = YAML::LoadAll(procs.out("echo"));
  ASSERT_FALSE(docs.empty()) << procs.out("echo");
  const YAML::Node markers = docs.front()["markers"];
  ASSERT_TRUE(markers && markers.IsSequence()) << procs.out("echo");
  const YAML::Node first = markers[0];
  const std::int64_t stamp =
      first["header"]["stamp"]["secs"].as<std::int64_t>() * 1000000000 + first["header"]["stamp"]["nsecs"].as<std::int64_t>();
  ASSERT_TRUE(windows.count(stamp)) << "no window captured at " << stamp << " ns among " << windows.size();
  const msgs::PredictedWindow& w = windows.at(stamp);
  const int m = static_cast<int>(w.frames().frame_count());
  const int joints = static_cast<int>(w.frames().joint_count());
  ASSERT_EQ(markers.size(), static_cast<std::size_t>(2 * m));
  ASSERT_EQ(w.joint_positions_size(), 3 * m * joints);
  int checked = 0;
  for (const YAML::Node& marker : markers) {
    EXPECT_EQ(marker["header"]["frame_id"].as<std::string>(), "stylecast");
    if (marker["ns"].as<std::string>() != "joints") continue;
    EXPECT_EQ(marker["type"].as<int>(), 7);  // SPHERE_LIST
    const int k = marker["id"].as<int>();
    const YAML::Node points = marker["points"];
    ASSERT_EQ(points.size(), static_cast<std::size_t>(joints));
    for (int j = 0; j < joints; ++j) {
      // The window's positions are the skeleton's: cm, Y up. ROS: m, Z up (x, -z, y).
      const int at = 3 * (k * joints + j);
      EXPECT_NEAR(points[j]["x"].as<double>(), w.joint_positions(at) / 100.0, 1e-9);
      EXPECT_NEAR(points[j]["y"].as<double>(), -w.joint_positions(at + 2) / 100.0, 1e-9);
      EXPECT_NEAR(points[j]["z"].as<double>(), w.joint_positions(at + 1) / 100.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_EQ(checked, m * joints);

  bridge->send_signal(SIGINT);
  EXPECT_EQ(bridge->wait_for_exit(10s), 0) << procs.log("bridge");
  EXPECT_NE(procs.log("bridge").find("windows and"), std::string::npos) << procs.log("bridge");
}

// A take as a body tracker's ROS driver would publish it: one tf frame per joint from the hips
// down (the hips a child of "world"), metres, Z up (C: Y up -> Z up, (x, y, z) -> (x, -z, y)).
// Each message is one frame, stamped t0 + i / 30 s.
tf2_msgs::TFMessage tf_frame(const kinematics::Skeleton& s, const Eigen::VectorXd& pose, const ros::Time& stamp) {
  Eigen::Matrix3d C;
  C << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const kinematics::JointPositions p = kinematics::forward_kinematics(s, pose);
  std::vector<Eigen::Matrix3d> world(s.joint_count());
  tf2_msgs::TFMessage msg;
  for (int j = 0; j < s.joint_count(); ++j) {
    const Eigen::Matrix3d local = kinematics::expmap_to_quaternion(pose.segment<3>(kinematics::rotation_index(j))).toRotationMatrix();
    world[j] = s.parents[j] < 0 ? local : Eigen::Matrix3d(world[s.parents[j]] * local);
    if (j < s.translation_joint) continue;  // joint_Root: a fixed origin, not part of the body
    const bool hips = j == s.translation_joint;
    const Eigen::Matrix3d R = C * (hips ? world[j] : local) * C.transpose();
    const Eigen::Vector3d t = C * (hips ? Eigen::Vector3d(p.row(j).transpose()) : s.offsets[j]) / 100.0;
    const Eigen::Quaterniond q(R);
    geometry_msgs::TransformStamped x;
    x.header.stamp = stamp;
    x.header.frame_id = hips ? "world" : "body_" + s.joint_names[s.parents[j]];
    x.child_frame_id = "body_" + s.joint_names[j];
    x.transform.translation.x = t.x(), x.transform.translation.y = t.y(), x.transform.translation.z = t.z();
    x.transform.rotation.w = q.w(), x.transform.rotation.x = q.x(), x.transform.rotation.y = q.y(), x.transform.rotation.z = q.z();
    msg.transforms.push_back(x);
  }
  return msg;
}

TEST(Ros1Bridge, ATrackedBodyInTfDrivesTheNodeThroughTheBridge) {
  const fs::path take = test::take("walk_normal_001");
  if (!fs::exists(take)) GTEST_SKIP() << "absent: " << take;
  if (!fs::exists("/usr/bin/rosmaster")) GTEST_SKIP() << "rosmaster not installed (scripts/setup installs ROS 1's core)";
  const kinematics::PoseClip clip = bvh::to_pose_clip(bvh::read_file(take));
  const kinematics::Skeleton& s = clip.skeleton;
  TestProcesses procs("stylecast_ros1_tf_");
  const std::string master = start_master(procs);
  ASSERT_FALSE(master.empty()) << procs.log("master");
  const std::string bridge_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  ChildProcess& bridge = procs.start("bridge", {(kBin / "stylecast-ros1").string(), "--tf-in", "walker", "--tf-root",
                                                "body_Hips", "--tf-prefix", "body_", "--tf-pub", bridge_ep});
  procs.start_node("node", bridge_ep);
  const std::string node_ep = procs.endpoint("node");
  ASSERT_FALSE(node_ep.empty()) << procs.log("node");
  tr::Context context;
  tr::Subscriber listener(context);
  listener.connect(bridge_ep);
  listener.connect(node_ep);
  for (const char* prefix : {"skeleton/walker", "pose/walker", "prediction/walker"}) listener.subscribe_prefix(prefix);

  // The tracker's driver: this process, publishing /tf once the bridge has subscribed. roscpp
  // initialises once per process (after ros::shutdown it does not start again): ctest runs
  // each test in its own process; --gtest_repeat in one process would hang here.
  int argc = 1;
  char name[] = "tracker";
  char* argv[] = {name, nullptr};
  ros::init(argc, argv, "tracker", ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  ros::NodeHandle handle;
  ros::Publisher tf = handle.advertise<tf2_msgs::TFMessage>("/tf", 100);
  const auto subscribed_by = std::chrono::steady_clock::now() + 30s;
  while (tf.getNumSubscribers() == 0 && std::chrono::steady_clock::now() < subscribed_by) {
    ASSERT_FALSE(bridge.wait_for_exit(0ms).has_value()) << procs.log("bridge");
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GT(tf.getNumSubscribers(), 0u) << procs.log("bridge");

  const ros::Time t0 = ros::Time::now();
  std::optional<kinematics::Skeleton> bridged;
  std::map<int, kinematics::JointPositions> observed;  // by take frame, from the bridge's poses
  std::vector<msgs::PredictedWindow> windows;
  auto take_frame = [&](const google::protobuf::Timestamp& capture) {
    const double t = std::chrono::duration<double>(tr::to_system_time(capture).time_since_epoch()).count() - t0.toSec();
    return static_cast<int>(std::lround(t * 30.0));
  };
  auto drain = [&] {
    while (auto r = listener.receive(0ms)) {
      ASSERT_TRUE(r->has_value()) << r->error().message;
      const auto& m = (*r)->message;
      if (const auto* sk = std::get_if<msgs::Skeleton>(&m)) {
        auto decoded = tr::skeleton_from_msg(*sk);
        ASSERT_TRUE(decoded) << decoded.error().message;
        bridged = *decoded;
      } else if (const auto* pose = std::get_if<msgs::PoseFrame>(&m)) {
        if (!bridged) continue;
        auto values = tr::pose_from_msg(tr::PoseLayout::of(*bridged), *pose);
        ASSERT_TRUE(values) << values.error().message;
        observed[take_frame(pose->header().capture_time())] = kinematics::forward_kinematics(*bridged, *values);
      } else if (const auto* w = std::get_if<msgs::PredictedWindow>(&m)) {
        windows.push_back(*w);
      }
    }
  };
  // 4 s of the take at 30 Hz, on deadlines (a live tracker's pace), until a few windows came back.
  const auto start = std::chrono::steady_clock::now();
  const int first = 100;
  for (int i = 0; i < 120 && windows.size() < 5; ++i) {
    std::this_thread::sleep_until(start + std::chrono::microseconds(33333 * i));
    tf.publish(tf_frame(s, clip.poses.row(first + i).transpose(), t0 + ros::Duration(i / 30.0)));
    drain();
  }
  const auto settle_by = std::chrono::steady_clock::now() + 2s;
  while (windows.size() < 5 && std::chrono::steady_clock::now() < settle_by) drain();

  // The bridge's body: the take's joints from the hips down, in metres with Z up, whose forward
  // kinematics is the take's (converted) at every frame it sent.
  ASSERT_TRUE(bridged) << procs.log("bridge");
  ASSERT_EQ(bridged->joint_count(), s.joint_count() - s.translation_joint);
  EXPECT_EQ(bridged->joint_names[0], s.joint_names[s.translation_joint]);
  EXPECT_EQ(bridged->length_unit, "m");
  EXPECT_EQ(bridged->up_axis, 2);
  ASSERT_GE(observed.size(), 30u) << procs.log("bridge");
  Eigen::Matrix3d C;
  C << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  for (const auto& [i, p] : observed) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 120);
    const kinematics::JointPositions truth = kinematics::forward_kinematics(s, clip.poses.row(first + i).transpose());
    for (int j = 0; j < bridged->joint_count(); ++j) {
      const int tj = std::find(s.joint_names.begin(), s.joint_names.end(), bridged->joint_names[j]) - s.joint_names.begin();
      ASSERT_LT(tj, s.joint_count()) << bridged->joint_names[j];
      const Eigen::Vector3d expected = C * truth.row(tj).transpose() / 100.0;
      EXPECT_LE((p.row(j).transpose() - expected).norm(), 1e-6) << "frame " << i << " joint " << bridged->joint_names[j];
    }
  }
  // The node retargets the body onto its model and predicts on it: windows on the bridge's
  // skeleton, in metres, whose first frame's hips are near where the take's hips went.
  ASSERT_GE(windows.size(), 1u) << procs.log("node");
  double worst = 0;
  for (const auto& w : windows) {
    ASSERT_EQ(w.frames().joint_count(), static_cast<std::uint32_t>(bridged->joint_count()));
    const int next = take_frame(w.header().capture_time()) + 1;
    ASSERT_LT(first + next, clip.poses.rows());
    const Eigen::Vector3d truth =
        C * kinematics::forward_kinematics(s, clip.poses.row(first + next).transpose()).row(s.translation_joint).transpose() / 100.0;
    const Eigen::Vector3d hips(w.joint_positions(0), w.joint_positions(1), w.joint_positions(2));
    EXPECT_LE((hips - truth).norm(), 0.05) << "window after take frame " << first + next - 1;
    worst = std::max(worst, (hips - truth).norm());
  }
  std::cout << "tf body: " << observed.size() << " poses bridged, " << windows.size()
            << " windows, hips one frame ahead within " << worst << " m of the take's\n";
  EXPECT_NE(procs.log("node").find("retarget"), std::string::npos) << procs.log("node");
  bridge.send_signal(SIGINT);
  EXPECT_EQ(bridge.wait_for_exit(10s), 0) << procs.log("bridge");
  EXPECT_NE(procs.log("bridge").find("tf poses published"), std::string::npos) << procs.log("bridge");
  ros::shutdown();
}

}  // namespace
}  // namespace stylecast
