// stylecast proxy: one place where many publishers and many subscribers meet (libzmq's
// zmq_proxy, transport::Proxy), e.g. one simulator or rig in front of several sharded nodes.
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/transport/socket.hpp"

namespace stylecast::tools {
namespace {

namespace tr = stylecast::transport;

struct ProxyCommandOptions {
  tr::ProxyOptions proxy;
  std::string endpoint_file;
  std::optional<double> duration_s;
  int hwm = 1000;
  bool quiet = false;
};

void run_proxy(ProxyCommandOptions& opt) {
  if (opt.proxy.connect_publishers.empty() && opt.proxy.bind_publishers.empty())
    throw CLI::ValidationError("--sub", "no publishers: give --sub ENDPOINT (publishers that bind) or --bind-sub "
                                        "ENDPOINT (publishers that connect)");
  opt.proxy.socket.send_high_water_mark = opt.hwm;
  opt.proxy.socket.receive_high_water_mark = opt.hwm;
  install_stop_handlers();
  tr::Context context;
  tr::Proxy proxy(context, opt.proxy);
  if (!opt.endpoint_file.empty()) write_file_atomically(opt.endpoint_file, proxy.subscriber_endpoints().front() + "\n");
  if (!opt.quiet) {
    std::cerr << "stylecast proxy: subscribers connect to";
    for (const auto& e : proxy.subscriber_endpoints()) std::cerr << " " << e;
    if (!proxy.publisher_endpoints().empty()) {
      std::cerr << "; publishers connect to";
      for (const auto& e : proxy.publisher_endpoints()) std::cerr << " " << e;
    }
    if (!opt.proxy.connect_publishers.empty())
      std::cerr << "; connected to " << opt.proxy.connect_publishers.size() << " publisher endpoint(s)";
    if (!proxy.capture_endpoint().empty()) std::cerr << "; capture on " << proxy.capture_endpoint();
    std::cerr << std::endl;
  }
  const auto start = std::chrono::steady_clock::now();
  const auto end = opt.duration_s ? start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>(*opt.duration_s))
                                  : std::chrono::steady_clock::time_point::max();
  while (!stop_requested().load() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  proxy.stop();
  if (!opt.quiet) std::cerr << "stylecast proxy: stopped" << std::endl;
}

}  // namespace

void add_proxy_command(CLI::App& app) {
  auto opt = std::make_shared<ProxyCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "proxy", "Forward every stylecast message from many publishers to many subscribers (libzmq's zmq_proxy)");
  cmd->add_option("--sub", opt->proxy.connect_publishers,
                  "Publisher endpoints to connect to (stylecast-sim, stylecast-node: they bind)")
      ->type_name("ENDPOINT ...");
  cmd->add_option("--bind-sub", opt->proxy.bind_publishers, "Endpoints to bind for publishers that connect")
      ->type_name("ENDPOINT ...");
  cmd->add_option("--pub", opt->proxy.bind_subscribers,
                  "Endpoints to bind for subscribers (nodes, topic tools); tcp://127.0.0.1:* picks a free port")
      ->type_name("ENDPOINT ...")
      ->required();
  cmd->add_option("--capture", opt->proxy.capture,
                  "Also bind a PUB here that gets a copy of every message (for stylecast topic echo|hz|list)")
      ->type_name("ENDPOINT");
  cmd->add_option("--endpoint-file", opt->endpoint_file, "Write the first bound --pub endpoint to FILE")
      ->type_name("FILE");
  cmd->add_option("--hwm", opt->hwm, "Messages queued per peer before the slowest one loses them (default 1000)")
      ->check(cli::in_range(1, 1000000));
  cmd->add_option("--duration", opt->duration_s, "Stop after S seconds (default: until SIGINT/SIGTERM)")
      ->type_name("S")
      ->check(cli::positive());
  cmd->add_flag("-q,--quiet", opt->quiet, "No start and stop lines");
  cmd->footer(
      "Subscriptions travel up through the proxy, so publishers still send only what some subscriber asked\n"
      "for. Messages pass unchanged (not decoded); CURVE is not offered here: use it node to node.\n"
      "Example, two sharded nodes behind one proxy:\n"
      "  stylecast-sim --scenario crowd.yaml --pub tcp://127.0.0.1:5555\n"
      "  stylecast proxy --sub tcp://127.0.0.1:5555 --pub tcp://127.0.0.1:5560\n"
      "  stylecast-node --sub tcp://127.0.0.1:5560 --shard 0/2 --name node-0 --pub tcp://127.0.0.1:5561\n"
      "  stylecast-node --sub tcp://127.0.0.1:5560 --shard 1/2 --name node-1 --pub tcp://127.0.0.1:5562\n"
      "Exit codes: 0 stopped (SIGINT/SIGTERM, --duration); 1 an endpoint cannot be bound or connected; 2 bad\n"
      "command line.");
  cmd->callback([opt] { run_proxy(*opt); });
}

}  // namespace stylecast::tools
