// stylecast view against live processes and a client no one here wrote: a simulator and a node
// on the bus, `stylecast view` in front of them, and npm's @foxglove/ws-protocol client
// (tests/judges/foxglove_client.mjs) subscribing and decoding the messages with protobufjs from
// the schemas the server advertised. The same port answers plain HTTP with its status page and
// refuses WebSocket clients that do not speak foxglove.websocket.v1. Bounded, free ports,
// processes reaped by ChildProcess.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_processes.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using namespace test;
using Json = nlohmann::json;

const fs::path kJudges = fs::path(STYLECAST_SOURCE_DIR) / "tests" / "judges";

/// Sends `request` to 127.0.0.1:port and returns everything the server sends before closing.
std::string http_exchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return {};
  timeval timeout{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string reply;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0 &&
      ::send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
    char buffer[4096];
    for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) reply.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return reply;
}

/// The simulator streaming `take` as subject "walker", a node on it, and `stylecast view` on both
/// on a free port: the view's process and port. Fails the test (fatally) when one does not start.
void start_view(TestProcesses& procs, const fs::path& take, ChildProcess*& view, std::string& port_text) {
  const auto eps = procs.start_sim_and_node(take, "walker");
  ASSERT_FALSE(eps.sim.empty()) << procs.log("sim");
  ASSERT_FALSE(eps.node.empty()) << procs.log("node");
  view = &procs.start("view", {(kBin / "stylecast").string(), "view", "--sub", eps.sim, eps.node, "--port", "0",
                               "--port-file", procs.file("view.port").string()});
  port_text = wait_endpoint(procs.file("view.port"), *view, 20s);
  ASSERT_FALSE(port_text.empty()) << procs.log("view");
}

TEST(ViewIntegration, FoxglovesClientSubscribesAndDecodesEveryTopicFromTheAdvertisedSchemas) {
  const fs::path take = test::take("walk_normal_001");
  if (!fs::exists(take)) GTEST_SKIP() << "absent: " << take;
  if (!fs::exists(kJudges / "node_modules" / "@foxglove" / "ws-protocol")) GTEST_SKIP() << "npm judges not installed";
  TestProcesses procs("stylecast_view_");
  ChildProcess* started = nullptr;
  std::string port_text;
  ASSERT_NO_FATAL_FAILURE(start_view(procs, take, started, port_text));
  ChildProcess& view = *started;
  const int port = std::stoi(port_text);

  // The outside client: 5 messages of every pose/ and prediction/ topic, decoded.
  ChildProcess& judge = procs.start("judge", {"/usr/bin/env", "node", (kJudges / "foxglove_client.mjs").string(),
                               "ws://127.0.0.1:" + port_text, "5", "pose/", "prediction/"});
  const auto judge_code = judge.wait_for_exit(60s);
  ASSERT_EQ(judge_code, 0) << procs.log("judge") << procs.out("judge");
  const Json got = Json::parse(procs.out("judge"));
  EXPECT_EQ(got["serverInfo"]["name"], "stylecast");
  std::map<std::string, Json> channels;
  for (const Json& c : got["channels"]) channels[c["topic"].get<std::string>()] = c;
  ASSERT_TRUE(channels.count("pose/walker")) << got.dump();
  EXPECT_EQ(channels["pose/walker"]["schemaName"], "stylecast.msgs.PoseFrame");
  EXPECT_EQ(channels["pose/walker"]["encoding"], "protobuf");
  ASSERT_TRUE(channels.count("prediction/walker")) << got.dump();
  EXPECT_EQ(channels["prediction/walker"]["schemaName"], "stylecast.msgs.PredictedWindow");
  const Json& pose = got["topics"]["pose/walker"]["first"]["message"];
  EXPECT_EQ(pose["header"]["subject_id"], "walker");
  EXPECT_GT(pose["joint_count"].get<int>(), 10);
  EXPECT_EQ(pose["rotations_wxyz"].size(), 4 * pose["joint_count"].get<std::size_t>());
  const Json& window = got["topics"]["prediction/walker"]["first"]["message"];
  EXPECT_EQ(window["header"]["subject_id"], "walker");
  EXPECT_GT(window["frames"]["frame_count"].get<int>(), 0);

  // Plain HTTP on the same port: the status page lists the topics.
  const std::string page = http_exchange(port, "GET /status HTTP/1.1\r\nHost: localhost\r\n\r\n");
  EXPECT_EQ(page.rfind("HTTP/1.1 200", 0), 0u) << page;
  EXPECT_NE(page.find("pose/walker"), std::string::npos) << page;
  // A WebSocket client of another subprotocol is refused.
  const std::string refused = http_exchange(
      port, "GET / HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
            "Sec-WebSocket-Protocol: chat\r\n\r\n");
  EXPECT_EQ(refused.rfind("HTTP/1.1 400", 0), 0u) << refused;

  // Ctrl-C while a client is subscribed to everything and streaming: the view closes the
  // connection properly (WebSocket close 1001, going away) and exits 0.
  ChildProcess& hold = procs.start("hold", {"/usr/bin/env", "node", (kJudges / "foxglove_hold.mjs").string(), "ws://127.0.0.1:" + port_text});
  const auto streaming_by = std::chrono::steady_clock::now() + 30s;
  while (procs.out("hold").find("streaming") == std::string::npos && std::chrono::steady_clock::now() < streaming_by) {
    ASSERT_FALSE(hold.wait_for_exit(0ms).has_value()) << procs.log("hold") << procs.out("hold");
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_NE(procs.out("hold").find("streaming"), std::string::npos) << procs.log("hold");
  view.send_signal(SIGINT);
  EXPECT_EQ(view.wait_for_exit(10s), 0) << procs.log("view");
  EXPECT_EQ(hold.wait_for_exit(10s), 0) << procs.out("hold") << procs.log("hold");
  EXPECT_NE(procs.out("hold").find("closed 1001"), std::string::npos) << procs.out("hold");
  EXPECT_NE(procs.log("view").find("sent to 2 client(s)"), std::string::npos) << procs.log("view");
}

// The 3-D scene: npm's Foxglove client decodes /stylecast/scene with protobufjs from the schema
// the server advertised (foxglove.SceneUpdate), and Debian's chromium, headless (npm's
// playwright-core), loads the page at /, which draws the same scene: its screenshots are
// neither blank nor constant over a second.
TEST(ViewIntegration, TheSceneDecodesInFoxglovesClientAndThePageDrawsItInHeadlessChromium) {
  const fs::path take = test::take("walk_normal_001");
  if (!fs::exists(take)) GTEST_SKIP() << "absent: " << take;
  if (!fs::exists(kJudges / "node_modules" / "playwright-core")) GTEST_SKIP() << "npm judges not installed";
  if (!fs::exists("/usr/bin/chromium")) GTEST_SKIP() << "Debian's chromium not installed (scripts/setup)";
  ASSERT_TRUE(fs::exists(kBin / ".." / "share" / "stylecast" / "web" / "three.module.js"))
      << "three.js is not vendored into the build (npm ci --prefix web, then cmake)";
  TestProcesses procs("stylecast_view_page_");
  ChildProcess* started = nullptr;
  std::string port_text;
  ASSERT_NO_FATAL_FAILURE(start_view(procs, take, started, port_text));
  ChildProcess& view = *started;
  const int port = std::stoi(port_text);

  ChildProcess& judge = procs.start("judge", {"/usr/bin/env", "node", (kJudges / "foxglove_client.mjs").string(),
                               "ws://127.0.0.1:" + port_text, "20", "/stylecast/scene"});
  ASSERT_EQ(judge.wait_for_exit(60s), 0) << procs.log("judge") << procs.out("judge");
  const Json got = Json::parse(procs.out("judge"));
  Json scene_channel;
  for (const Json& c : got["channels"])
    if (c["topic"] == "/stylecast/scene") scene_channel = c;
  ASSERT_FALSE(scene_channel.is_null()) << got.dump();
  EXPECT_EQ(scene_channel["schemaName"], "foxglove.SceneUpdate");
  EXPECT_EQ(scene_channel["encoding"], "protobuf");
  const Json& update = got["topics"]["/stylecast/scene"]["first"]["message"];
  ASSERT_TRUE(update.contains("entities")) << update.dump();
  // The first update is the observed pose's or a window's, whichever the view sent first (under
  // AddressSanitizer a window was): both draw the skeleton's bones as line segments.
  bool bones = false;
  for (const Json& e : update["entities"]) {
    EXPECT_EQ(e["frame_id"], "stylecast");
    if (e["id"] == "walker/observed" || e["id"] == "walker/predicted") {
      const Json& points = e["lines"][0]["points"];
      bones = bones || (points.size() >= 2 * 10 && points.size() % 2 == 0);
      // Metres, Z up: a standing person's joints are between the floor and 2.5 m.
      for (const Json& p : points) {
        EXPECT_GT(p.value("z", 0.0), -0.1) << p.dump();
        EXPECT_LT(p.value("z", 0.0), 2.5) << p.dump();
      }
    }
  }
  EXPECT_TRUE(bones) << update.dump();

  // HTTP: the page and its vendored three.js, the status page at /status.
  const std::string index = http_exchange(port, "GET / HTTP/1.1\r\nHost: localhost\r\n\r\n");
  EXPECT_EQ(index.rfind("HTTP/1.1 200", 0), 0u) << index;
  EXPECT_NE(index.find("view.js"), std::string::npos) << index;
  const std::string three = http_exchange(port, "GET /three.module.js HTTP/1.1\r\nHost: localhost\r\n\r\n");
  EXPECT_EQ(three.rfind("HTTP/1.1 200", 0), 0u) << three.substr(0, 200);
  EXPECT_NE(three.find("text/javascript"), std::string::npos) << three.substr(0, 200);

  ChildProcess& browser = procs.start("browser", {"/usr/bin/env", "node", (kJudges / "page_check.mjs").string(),
                                   "http://127.0.0.1:" + port_text + "/", procs.dir.path().string(), "walker"});
  ASSERT_EQ(browser.wait_for_exit(60s), 0) << procs.out("browser") << procs.log("browser");
  const Json page = Json::parse(procs.out("browser"));
  EXPECT_TRUE(page["errors"].empty()) << page.dump();
  EXPECT_NE(page["view"]["subjects"]["walker"]["label"].get<std::string>().find("walker"), std::string::npos) << page.dump();
  // Not blank: the skeletons, the grid and the labels; not constant: the person walks.
  EXPECT_GT(page["pixels"]["unlike_background"].get<double>(), 0.01) << page.dump();
  EXPECT_GT(page["pixels"]["distinct_colours"].get<int>(), 20) << page.dump();
  EXPECT_GT(page["pixels"]["changed"].get<double>(), 0.001) << page.dump();
  view.send_signal(SIGINT);
  EXPECT_EQ(view.wait_for_exit(10s), 0) << procs.log("view");
}

}  // namespace
}  // namespace stylecast
