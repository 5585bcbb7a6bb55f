// stylecast-node: arguments in, exit codes out; the node itself is node.hpp's Node.
#include <iostream>

#include "config.hpp"
#include "node.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/runtime/resident_heap.hpp"
#include "stylecast/transport/socket.hpp"

int main(int argc, char** argv) {
  using namespace stylecast;
  node::NodeConfig cfg;
  try {
    auto parsed = node::parse_args(argc, argv);
    if (!parsed.config) return parsed.exit_code;
    cfg = *parsed.config;
  } catch (const InputError& e) {
    std::cerr << "stylecast-node: error: " << e.what() << "\n";
    return 2;
  }
  install_stop_handlers();
  runtime::keep_heap_resident();  // no page faults for the per-tick matrices in the steady state
  try {
    node::Node node(cfg);
    node.run(stop_requested());
  } catch (const transport::TransportError& e) {
    std::cerr << "stylecast-node: error: " << e.what() << "\n";
    return 1;
  } catch (const InputError& e) {
    std::cerr << "stylecast-node: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
