// stylecast view: the stylecast bus for Foxglove and the browser. Subscribes like `stylecast
// topic` and serves every topic, and the 3-D scene built from them (view/scene.hpp), over the
// Foxglove WebSocket protocol (view/foxglove_server.hpp) on one port; plain HTTP on the same port
// serves the page (web/, from <bin>/../share/stylecast/web) and a status page.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/view/foxglove_server.hpp"
#include "subscription.hpp"

namespace stylecast::tools {
namespace {

struct ViewOptions {
  Subscription sub{"stylecast view", {}, {}, {}, {}};
  view::FoxgloveServerOptions server;
  std::string port_file;
  std::string web_root;
  bool no_scene = false;
  double duration_s = 0;
  bool quiet = false;
};

// The page beside the binaries: build/bin -> build/share/stylecast/web, PREFIX/bin -> PREFIX/share/...
std::filesystem::path default_web_root() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path root = exe.parent_path().parent_path() / "share" / "stylecast" / "web";
  return std::filesystem::exists(root / "index.html") ? root : std::filesystem::path();
}

void run_view(ViewOptions opt) {
  if (!opt.web_root.empty()) {
    if (!std::filesystem::exists(std::filesystem::path(opt.web_root) / "index.html"))
      fail(opt.sub.command, kExitBadArguments, "--web-root " + opt.web_root + ": no index.html there");
    opt.server.web_root = opt.web_root;
  } else {
    opt.server.web_root = default_web_root();
  }
  if (opt.no_scene) opt.server.scene.reset();
  Connection connection = open_subscriber(opt.sub);
  const std::vector<TopicFilter> filters = parse_filters(opt.sub.command, opt.sub.topics);
  std::unique_ptr<view::FoxgloveServer> server;
  try {
    server = std::make_unique<view::FoxgloveServer>(opt.server);
  } catch (const InputError& e) {
    fail(opt.sub.command, kExitBadEndpoint, e.what());
  }
  const std::string host = opt.server.address == "0.0.0.0" ? "HOST" : opt.server.address;
  if (!opt.port_file.empty()) write_file_atomically(opt.port_file, std::to_string(server->port()) + "\n");
  if (!opt.quiet)
    std::cerr << opt.sub.command << ": " << filters_text(opt.sub.topics) << " from " << endpoints_text(opt.sub.endpoints)
              << "; Foxglove: open ws://" << host << ":" << server->port() << " ; "
              << (opt.server.web_root.empty() ? "status" : "page") << ": http://" << host << ":" << server->port() << "/"
              << std::endl;
  ReceiveLoop loop(opt.sub, connection.subscriber, opt.duration_s, opt.quiet);
  while (!loop.done()) {
    std::optional<Received> r = loop.next();
    if (!r || r->frames.empty() || !matches(filters, r->frames[0])) continue;
    server->publish(r->frames, unix_ns(r->wall_time));
  }
  const view::FoxgloveServerCounts c = server->counts();
  server.reset();
  if (!opt.quiet)
    std::cerr << opt.sub.command << ": stopped: " << c.channels << " channels, " << c.messages_in << " messages in, "
              << c.scene_updates << " scene updates, " << c.messages_sent << " sent to " << c.clients_connected << " client(s), " << c.messages_dropped
              << " dropped for slow clients" << std::endl;
}

}  // namespace

void add_view_command(CLI::App& app) {
  auto opt = std::make_shared<ViewOptions>();
  CLI::App* cmd = app.add_subcommand(
      "view", "Serve the topics to Foxglove (WebSocket protocol foxglove.websocket.v1) and a status page over HTTP");
  cmd->add_option("--sub", opt->sub.endpoints, "Publisher endpoint(s), as they bind: tcp://HOST:PORT or ipc://PATH")
      ->required()
      ->type_name("ENDPOINT");
  cmd->add_option("--topics", opt->sub.topics,
                  "Topics: KIND/NAME (pose/S1), a prefix ending in '/' (pose/) or in '*' (pose/S1*). Default: all")
      ->type_name("PREFIX");
  cmd->add_option("--port", opt->server.port, "TCP port of the HTTP and WebSocket server (0: a free one)")
      ->capture_default_str()
      ->check(stylecast::cli::in_range(0, 65535));
  cmd->add_option("--address", opt->server.address, "Address to listen on (0.0.0.0: every interface)")
      ->capture_default_str();
  cmd->add_option("--port-file", opt->port_file, "Write the port to FILE once listening (for --port 0)");
  cmd->add_option("--duration", opt->duration_s, "Seconds to serve (default: until Ctrl-C)")->check(stylecast::cli::positive());
  cmd->add_option("--web-root", opt->web_root,
                  "Directory of the page served at / (default: share/stylecast/web beside the binaries)")
      ->type_name("DIR");
  cmd->add_flag("--no-scene", opt->no_scene, "Do not publish the 3-D scene (" + std::string(view::kSceneTopic) + ")");
  cmd->add_flag("-q,--quiet", opt->quiet, "No start and end lines on stderr");
  add_curve_client_options(cmd, opt->sub.curve_key, opt->sub.curve_server_key);
  cmd->footer(
      "Every topic becomes a Foxglove channel with its protobuf schema (the FileDescriptorSet of msgs/), advertised\n"
      "as it first appears; Foxglove decodes and plots any field. The 3-D scene (channel /stylecast/scene,\n"
      "foxglove.SceneUpdate: observed skeletons, predicted ghosts, style and live MPJPE per subject; metres, Z up)\n"
      "is what Foxglove's 3D panel and the page at http://HOST:PORT/ draw. The status page: /status.\n"
      "A client too slow for the stream loses messages, counted at the end; the others do not wait for it.\n"
      "Exit codes: 0 done (also after Ctrl-C), 1 bad endpoint or a port that does not listen, 2 bad command line");
  cmd->callback([opt] { run_view(*opt); });
}

}  // namespace stylecast::tools
