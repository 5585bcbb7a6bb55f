// stylecast-ros1 against ROS's own tools: a ROS master (Debian's rosmaster) on a free loopback
// port, a simulator and a node on the stylecast bus, the bridge between them, and `rostopic echo
// -n 1` (ROS's tool, Python, written by no one here) receiving a visualization_msgs/MarkerArray
// whose joint points are the window's joint positions in metres, Z up, stamped with the
// window's capture time. Bounded, free ports, every process reaped by ChildProcess.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <csignal>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "free_port.hpp"
#include "test_processes.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
namespace tr = transport;
using namespace std::chrono_literals;
using namespace test;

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
  // The ROS environment of every process started below (they inherit this one's).
  const std::string master = "http://127.0.0.1:" + std::to_string(free_tcp_port());
  ::setenv("ROS_MASTER_URI", master.c_str(), 1);
  ::setenv("ROS_IP", "127.0.0.1", 1);
  ::setenv("ROS_HOME", procs.file("ros").c_str(), 1);  // logs
  procs.start("master", {"/usr/bin/rosmaster", "--core", "-p", master.substr(master.rfind(':') + 1)});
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

  // The bridge refuses to start without a master (exit 1), and rosmaster takes a second or so
  // (more under ASan) to listen: wait until its port accepts, then start the bridge once.
  const int master_port = std::stoi(master.substr(master.rfind(':') + 1));
  const auto master_by = std::chrono::steady_clock::now() + 30s;
  while (!tcp_port_accepts(master_port) && std::chrono::steady_clock::now() < master_by) {
    ASSERT_FALSE(procs["master"].wait_for_exit(0ms).has_value()) << procs.log("master");
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(tcp_port_accepts(master_port)) << "rosmaster does not listen on " << master << "\n" << procs.log("master");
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

}  // namespace
}  // namespace stylecast
